"""The closed loop of `irf-gait sim`: controller -> PyBullet -> sensors -> controller, every 4 ms.

The controller is the robot's own (``control.GaitController``, the same object the planner node
runs): each cycle it plans (the walk session's MPC), solves the IK and feedforward, and adds the
pelvis wrench from the newest measurement. The simulator (``sim_bridge``) stands in for the
hardware: it is placed in the controller's standing posture and settles, then steps one control
period per command, and its force/torque sensors give the measured ZMP.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.control.gait_controller import ControlCycle, GaitController, Measurement, PreparedCycle
from irf_gait_ros.control.on_plan import zmp_on_plan
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.estimation.kinematic_inertial import Estimate, KinematicInertialEstimator
from irf_gait_ros.planning.footsteps import SUPPORT_NAMES, FootstepPlan
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.robot.interface import CONTACT_FZ_N, CommandPreview
from irf_gait_ros.tools.disturbances import CommandHold, Push
from irf_gait_ros.tools.metrics import fall_reason, to_irf_batch, zmp_errors
from irf_gait_ros.tools.twist_walk import TwistCommands, WalkRun
from sim_bridge.engines import make_simulator
from sim_bridge.hardware import RobotSimulator, SimSample
from sim_bridge.physics_process import PhysicsProcess

FloatArray = NDArray[np.float64]


@dataclass
class SimLog:
    t: list[float] = field(default_factory=list)
    zmp_ref: list[FloatArray] = field(default_factory=list)
    zmp_ref_irf: list[FloatArray] = field(default_factory=list)
    zmp_meas: list[FloatArray] = field(default_factory=list)
    zmp_meas_irf: list[FloatArray] = field(default_factory=list)  # filled after the walk
    zmp_meas_on_plan: list[FloatArray] = field(default_factory=list)  # world, placed on the plan
    cop_contact: list[FloatArray] = field(default_factory=list)
    com: list[FloatArray] = field(default_factory=list)
    com_ref: list[FloatArray] = field(default_factory=list)
    base_pos: list[FloatArray] = field(default_factory=list)
    wrench_left: list[FloatArray] = field(default_factory=list)
    wrench_right: list[FloatArray] = field(default_factory=list)
    sole_left: list[FloatArray] = field(default_factory=list)
    sole_right: list[FloatArray] = field(default_factory=list)
    support: list[str] = field(default_factory=list)
    ik_position_error_m: list[float] = field(default_factory=list)
    ik_orientation_error_rad: list[float] = field(default_factory=list)
    joint_torque: list[FloatArray] = field(default_factory=list)
    pelvis_tilt: list[float] = field(default_factory=list)
    com_est: list[FloatArray] = field(default_factory=list)  # world (odometry), the estimator's
    com_vel_est: list[FloatArray] = field(default_factory=list)
    com_vel: list[FloatArray] = field(default_factory=list)  # world, ground truth
    zmp_cmd: list[FloatArray] = field(default_factory=list)  # world, the stabilizer's commanded ZMP
    dcm_error: list[FloatArray] = field(default_factory=list)  # measured (on plan) minus planned, m
    # Step adjustment: the swing foot's foothold offset from the plan (IRF x right, y along; NaN in
    # double support) and where it lands (world x, y).
    step_offset_irf: list[FloatArray] = field(default_factory=list)
    step_foothold: list[FloatArray] = field(default_factory=list)
    # The setpoint as the planner node publishes it (gait_setpoint), for the --bag recording.
    soles_plan: list[dict] = field(default_factory=list)  # side -> (sole centre xyz, yaw), world
    alpha: list[float] = field(default_factory=list)
    dzmp: list[float] = field(default_factory=list)
    support_code: list[int] = field(default_factory=list)
    com_vel_ref: list[FloatArray] = field(default_factory=list)
    sole_yaw_left: list[float] = field(default_factory=list)  # ground truth, rad (slip, envelope)
    sole_yaw_right: list[float] = field(default_factory=list)
    base_yaw: list[float] = field(default_factory=list)  # ground truth pelvis yaw, rad
    twist_cmd: list[list[float]] = field(default_factory=list)  # the velocity command in force
    plan_index: list[int] = field(default_factory=list)  # which of SimResult.plans the sample walked


@dataclass
class SimResult:
    config: Config
    request: WalkRequest
    footsteps: FootstepPlan
    log: SimLog
    fell: bool
    fall_reason: str
    steps_completed: int
    wall_s: float
    sim_s: float
    planner_error: str = ""  # why the walk stopped early without a fall (the MPC had no solution)
    push: dict[str, float | int | str] | None = None  # the push given (Push.as_dict), if any
    estimator: bool = True  # the controller saw the estimator's state (False: the ground truth)
    command_hold: CommandHold | None = None
    commands: TwistCommands | None = None  # the velocity commands it walked (--twist, --twist-schedule)
    plans: list[FootstepPlan] = field(default_factory=list)  # every plan walked (changes, restarts)

    @property
    def model(self) -> str:
        return self.request.model

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf


def measurement_of_estimate(estimate: Estimate, wrenches: dict[str, FloatArray]) -> Measurement:
    """What the controller reads of the robot: the estimator's state (IMU attitude and rate) and
    the F/T wrenches."""
    return Measurement(
        pelvis=estimate.pelvis,
        com=estimate.com,
        com_velocity=estimate.com_velocity,
        soles=estimate.soles,
        sole_forces=estimate.contact_weights,
        sole_wrenches=wrenches,
    )


def measurement_of(sample: SimSample) -> Measurement:
    """The simulator's ground truth as a measurement (``--estimator off``: the paper's open loop)."""
    return Measurement(
        pelvis=sample.pelvis,
        com=sample.com,
        com_velocity=sample.com_vel,
        soles={s: (sample.sole[s], sample.sole_rotation[s]) for s in sample.sole},
        sole_forces={s: float(w[2]) if w[2] > CONTACT_FZ_N else 0.0 for s, w in sample.wrench.items()},
        sole_wrenches=sample.wrench_sole,
    )


class ClosedLoop:
    """The robot's controller and the simulated robot wired together for one walk."""

    def __init__(
        self,
        config: Config,
        request: WalkRequest,
        gui: bool = False,
        push: Push | None = None,
        estimator: bool = True,
        hold: CommandHold | None = None,
        commands: TwistCommands | None = None,
    ) -> None:
        self.config, self.request, self.push, self.hold = config, request, push, hold
        self.commands = commands
        self.push_start_s = math.nan
        self.estimator = KinematicInertialEstimator(config) if estimator else None
        self.estimate: Estimate | None = None
        self._estimated: SimSample | None = None
        self.controller = GaitController(config)
        self._preview: CommandPreview | None = None  # the last command's (with a hold to play it in)
        # Physics beside the controller (physics_process.py) unless the MPC needs each new state first.
        parallel = config.sim.parallel_physics and not self.controller.needs_state_before_planning
        self.sim: RobotSimulator | PhysicsProcess = (
            PhysicsProcess(config, gui) if parallel else make_simulator(config, gui=gui)
        )

    def _next(self, sample: SimSample | None, periods: int = 1) -> PreparedCycle | str | None:
        """The next cycle planned up to its feedback; None at the end of the walk, or the reason the
        planner failed. ``sample`` is the state the MPC may start from; ``periods`` the control
        periods the plan advances."""
        if not self.controller.session.walking:
            return None
        try:
            measurement = self._measure(sample) if sample is not None else None
            return self.controller.prepare(measurement, periods)
        except IrfGaitError as exc:  # the walk stops here; the log up to now stays valid
            return str(exc)

    def _measure(self, sample: SimSample) -> Measurement:
        """The controller's view of this sample: the estimate of its sensor readings (the estimate is
        made once per sample), or the ground truth with the estimator off."""
        if self.estimator is None:
            return measurement_of(sample)
        if self._estimated is not sample:
            self.estimate, self._estimated = self.estimator.update(sample.sensors), sample
        return measurement_of_estimate(self.estimate, sample.sensors.foot_wrenches)

    def close(self) -> None:
        self.sim.close()

    def run(self) -> SimResult:
        """The walk, one control cycle after the other.

        Cycle k+1 is prepared (MPC, IK, feedforward) while the physics of cycle k runs, and finished
        (pelvis wrench) with the state cycle k returns. With the MPC fed back on the measured COM,
        it waits for that state first.
        """
        config, sim, controller = self.config, self.sim, self.controller
        log = SimLog()
        start = time.perf_counter()
        stand = controller.standing_command()
        if stand.ik.position_error_m > 1e-3:
            raise IrfGaitError("the standing posture is out of reach of the IK")
        sample = sim.place_and_settle(stand.joints)
        controller.request(self.request, self._measure(sample))
        footsteps = controller.session.planner.footsteps
        if self.push is not None:
            force, self.push_start_s = self.push.timing(footsteps)
            sim.push(force, self.push_start_s, self.push.duration_s)
        fall, planner_error = "", ""
        sim_s = 0.0
        # One clock, the landings and the plans over the walks a schedule of commands runs.
        run = WalkRun(sim.dt, [footsteps])
        feedback = controller.needs_state_before_planning
        upcoming = self._next(sample)
        hold, cycle = self.hold, None
        while isinstance(upcoming, PreparedCycle):
            if hold is not None and cycle is not None and upcoming.planned.output.t >= hold.at_s - 1e-9:
                sample, fall = self._held(cycle, hold)
                held = round(hold.duration_s / sim.dt)
                hold = None
                sim_s += sim.dt * held
                if fall:
                    break
                # ``upcoming`` was planned, not sent; the plan moves on from it over the periods
                # the robot went on without a command, in one cycle.
                upcoming = self._next(sample, periods=held)
                if not isinstance(upcoming, PreparedCycle):
                    break
            cycle = controller.finish(upcoming, self._measure(sample))
            if hold is not None and hold.preview:
                # Every cycle up to the hold, not only the last: the preview's IK is warm-started
                # from its previous solve (from cold, a 0.52 s hold at 3.64 s was a fall).
                self._preview = controller.preview(cycle)
            sim.start(cycle.command.joints)
            t = run.clock(cycle.setpoint.t)
            if feedback:
                sample = sim.wait()
                self._command(t, run.landings)
                upcoming = self._next(sample)
            else:
                self._command(t, run.landings)
                upcoming = self._next(None)
                sample = sim.wait()
            sim_s += sim.dt
            self._record(log, cycle, sample, t)
            run.count(cycle.setpoint.support)
            planner = controller.session.planner
            log.plan_index.append(run.walking(planner.footsteps if planner is not None else run.plans[-1]))
            fall = fall_reason(float(sample.base_pos[2]), sample.pelvis.tilt_rad, config)
            if fall:
                break
        if isinstance(upcoming, str) and not fall:
            planner_error = upcoming
        wall = time.perf_counter() - start  # the control loop only: the IRF log is made after it
        log.zmp_meas_irf = measured_zmp_irf(log, run.plans)
        return SimResult(
            config, self.request, footsteps, log, bool(fall), fall, controller.session.steps_done, wall,
            sim_s + config.sim.settle_s, planner_error,
            self.push.as_dict(self.push_start_s) if self.push is not None else None,
            self.estimator is not None, self.hold, self.commands, run.plans,
        )  # fmt: skip

    def _command(self, t: float, landings: int) -> None:
        """Hand the velocity command due at ``t`` (s of the walk), if any, to the controller."""
        if self.commands is not None and self.commands.due(t):
            self.commands.apply(t, self.controller.session, landings)

    def _held(self, last: ControlCycle, hold: CommandHold) -> tuple[SimSample, str]:
        """The periods of ``hold``: the robot plays the preview of the ``last`` command sent (or
        holds it); its estimator takes each reading. The last sample, and the fall if one came."""
        sim, dt = self.sim, self.sim.dt
        preview = self._preview if hold.preview else None
        sample = None
        for j in range(1, round(hold.duration_s / dt) + 1):
            joints = preview.command_at(j * dt) if preview is not None else last.command.joints
            sim.start(joints)
            sample = sim.wait()
            self._measure(sample)  # the estimator runs on
            fall = fall_reason(float(sample.base_pos[2]), sample.pelvis.tilt_rad, self.config)
            if fall:
                return sample, fall
        return sample, ""

    def _record(self, log: SimLog, cycle: ControlCycle, sample: SimSample, t: float) -> None:
        out, ik = cycle.setpoint, cycle.command.ik
        nan2 = np.full(2, np.nan)
        zmp = zmp_on_plan(sample.sensors.foot_wrenches, cycle.planned.soles)  # the robot's F/T sensors
        log.t.append(t)
        log.zmp_ref.append(out.zmp)
        log.zmp_ref_irf.append(out.zmp_irf)
        log.zmp_meas.append(sample.zmp if sample.zmp is not None else nan2)
        log.zmp_meas_on_plan.append(zmp if zmp is not None else nan2)
        log.cop_contact.append(sample.cop_contact if sample.cop_contact is not None else nan2)
        log.com.append(sample.com)
        log.com_ref.append(out.com)
        log.base_pos.append(sample.base_pos)
        log.wrench_left.append(sample.wrench["left"])
        log.wrench_right.append(sample.wrench["right"])
        log.sole_left.append(sample.sole["left"])
        log.sole_right.append(sample.sole["right"])
        log.support.append(SUPPORT_NAMES[out.support])
        log.ik_position_error_m.append(ik.position_error_m)
        log.ik_orientation_error_rad.append(ik.orientation_error_rad)
        log.joint_torque.append(sample.joint_torque)
        log.pelvis_tilt.append(sample.pelvis.tilt_rad)
        stabilized = cycle.stabilizer
        log.zmp_cmd.append(stabilized.zmp_cmd if stabilized is not None else nan2)
        nan3 = np.full(3, np.nan)
        log.com_est.append(self.estimate.com if self.estimate is not None else nan3)
        log.com_vel_est.append(self.estimate.com_velocity if self.estimate is not None else nan3)
        log.com_vel.append(sample.com_vel)
        log.dcm_error.append(stabilized.dcm_error if stabilized is not None else nan2)
        log.step_offset_irf.append(cycle.step.offset_irf if cycle.step is not None else nan2)
        log.step_foothold.append(cycle.step.position if cycle.step is not None else nan2)
        log.soles_plan.append(cycle.planned.soles)
        log.alpha.append(float(out.alpha))
        log.dzmp.append(float(out.dzmp))
        log.support_code.append(int(out.support))
        log.com_vel_ref.append(out.com_vel)
        log.base_yaw.append(float(sample.base_yaw))
        log.twist_cmd.append(self.commands.command_at(t) if self.commands is not None else [])
        for side, yaws in (("left", log.sole_yaw_left), ("right", log.sole_yaw_right)):
            rotation = sample.sole_rotation[side]
            yaws.append(float(np.arctan2(rotation[1, 0], rotation[0, 0])))


def measured_zmp_irf(log: SimLog, plans: list[FootstepPlan]) -> list[FloatArray]:
    """The measured ZMP (placed on the plan) in the IRF of the plan each sample walked: a change
    extends its walk's path (the past keeps its coordinates), a walk started afresh has its own."""
    if not log.t:
        return []
    measured, along = np.array(log.zmp_meas_on_plan), np.array(log.zmp_ref_irf)[:, 1]
    index = np.array(log.plan_index) if log.plan_index else np.zeros(len(log.t), int)
    out = np.full_like(measured, np.nan)
    for i in np.unique(index):
        rows = index == i
        out[rows] = to_irf_batch(plans[i].path, measured[rows], along[rows])
    return list(out)


def run_sim(
    config: Config,
    request: WalkRequest,
    gui: bool = False,
    push: Push | None = None,
    estimator: bool = True,
    hold: CommandHold | None = None,
    commands: TwistCommands | None = None,
) -> SimResult:
    loop = ClosedLoop(config, request, gui, push, estimator, hold, commands)
    try:
        return loop.run()
    finally:
        loop.close()


def walk_zmp_errors(result: SimResult, t_end: float = math.inf) -> dict[str, float]:
    """Measured minus planned ZMP in the IRF (``metrics.zmp_errors``) up to ``t_end`` (s)."""
    mask = np.array(result.log.t) <= t_end
    return zmp_errors(np.array(result.log.zmp_ref_irf), np.array(result.log.zmp_meas_irf), mask)


def _rms(vectors: FloatArray) -> float:
    """RMS length of the finite rows of ``vectors`` (NaN when none is)."""
    v = np.asarray(vectors, float)
    ok = np.all(np.isfinite(v), axis=1) if v.size else np.zeros(0, bool)
    return float(np.sqrt(np.mean(np.sum(v[ok] ** 2, axis=1)))) if np.any(ok) else math.nan


def closed_loop_errors(result: SimResult) -> dict[str, float]:
    """The closed loop's figures (m, m/s; horizontal unless named): the DCM error (estimate placed
    on the plan minus planned), measured minus commanded ZMP in single support, the stabilizer's
    effort (commanded minus planned ZMP) and the estimator's error against the ground truth."""
    log = result.log
    if not log.t:
        nan = math.nan
        names = ("dcm_err_rms_m", "zmp_cmd_err_rms_m", "stabilizer_effort_rms_m")
        return {
            **dict.fromkeys(names, nan),
            "estimator_com_err_rms_m": nan,
            "estimator_com_vel_err_rms_mps": nan,
        }
    single = np.array(log.support) != "double"
    cmd, meas, ref = np.array(log.zmp_cmd), np.array(log.zmp_meas_on_plan), np.array(log.zmp_ref)
    com_est, com = np.array(log.com_est), np.array(log.com)
    return {
        "dcm_err_rms_m": _rms(np.array(log.dcm_error)),
        "zmp_cmd_err_rms_m": _rms((meas - cmd)[single]),
        "stabilizer_effort_rms_m": _rms(cmd - ref),
        "estimator_com_err_rms_m": _rms(com_est - com),
        "estimator_com_vel_err_rms_mps": _rms(np.array(log.com_vel_est) - np.array(log.com_vel)),
    }


def upright_until(result: SimResult) -> float:
    """Time (s) of the last sample before the pelvis first tilted past ``sim.upright_tilt_rad``."""
    limit = result.config.sim.upright_tilt_rad
    t = result.log.t
    for i, tilt in enumerate(result.log.pelvis_tilt):
        if tilt > limit:
            return t[i - 1] if i > 0 else 0.0
    return t[-1] if t else 0.0


def compare_lateral(result: SimResult, baseline: SimResult) -> dict[str, float]:
    """Lateral ZMP error RMS of two walks over the time both were upright (a robot that tips over has
    its ZMP at a sole edge whatever was planned, and a walk that falls ends early)."""
    t_end = min(upright_until(result), upright_until(baseline))
    mine = walk_zmp_errors(result, t_end)["zmp_err_lateral_rms_m"]
    theirs = walk_zmp_errors(baseline, t_end)["zmp_err_lateral_rms_m"]

    def effort(r: SimResult) -> float:  # commanded minus planned ZMP over the shared window
        mask = np.array(r.log.t) <= t_end
        return _rms((np.array(r.log.zmp_cmd) - np.array(r.log.zmp_ref))[mask])

    return {
        "window_end_s": t_end,
        f"{result.model}_lateral_rms_m": mine,
        f"{baseline.model}_lateral_rms_m": theirs,
        "ratio": theirs / mine if mine > 0 else math.nan,
        f"{result.model}_stabilizer_effort_rms_m": effort(result),
        f"{baseline.model}_stabilizer_effort_rms_m": effort(baseline),
    }
