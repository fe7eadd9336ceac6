"""The closed loop of `irf-gait sim`: planner -> IK -> PyBullet -> sensors -> planner, every 4 ms.

Each control cycle the MPC gives the COM and ZMP setpoints (starting from the measured COM state as
far as ``sim.com_feedback_gain`` says), the commander turns them with the torso yaw and the sole
setpoints into a joint-impedance command (IK, inverse-dynamics feedforward, pelvis attitude from
the measured IMU state), the simulator steps one control period, and its force/torque sensors give
the measured ZMP.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.dynamics import SoleTargets
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.footsteps import SUPPORT_NAMES, FootstepPlan
from irf_gait_ros.planner import CycleOutput, TurningWalkPlanner
from sim_bridge.commander import JointCommand, JointCommander, PendingCommand, stance_side
from sim_bridge.physics_process import PhysicsProcess
from sim_bridge.robot_model import SIDES
from sim_bridge.simulation import SimSample, SimulatedRobot

FloatArray = NDArray[np.float64]


def gait_targets(footsteps: FootstepPlan, out: CycleOutput, com_height: float) -> dict[str, Any]:
    """COM (3), ZMP, torso yaw, sole poses and the stance side for the commander at ``out``."""
    soles = {side: footsteps.foot_state(side, out.t) for side in SIDES}
    return {
        "com": np.array([out.com[0], out.com[1], com_height]),
        "zmp": out.zmp,
        "yaw": out.alpha,
        "soles": soles,
        "stance": stance_side(out.support),
    }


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


@dataclass
class SimResult:
    config: Config
    model: str
    footsteps: FootstepPlan
    log: SimLog
    fell: bool
    fall_reason: str
    steps_completed: int
    wall_s: float
    sim_s: float
    planner_error: str = ""  # why the walk stopped early without a fall (the MPC had no solution)

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf


def on_plan(
    sample: SimSample,
    soles_planned: SoleTargets,
    point: FloatArray,
    velocity: FloatArray,
) -> tuple[FloatArray, FloatArray] | None:
    """A measured point and velocity (world xy) placed on the planned footholds, as the robot sees it.

    The robot knows where its soles are only from its plan (it has no absolute position), and it
    senses the ZMP and its COM relative to the soles. So the point's offset from each loaded sole is
    carried from the measured sole pose to the planned one, weighted by the sole's vertical force.
    A drift of the whole robot over the floor (its feet land a few mm short of the plan each step)
    then counts neither as ZMP error nor as COM error; the world values are logged too.
    """
    total, placed, turned = 0.0, np.zeros(2), np.zeros(2)
    for side in SIDES:
        fz = float(sample.wrench[side][2])
        if fz <= 0.0:
            continue
        planned, yaw = soles_planned[side]
        rot = sample.sole_rotation[side]
        turn = yaw - float(np.arctan2(rot[1, 0], rot[0, 0]))
        c, s = np.cos(turn), np.sin(turn)
        rz = np.array([[c, -s], [s, c]])
        placed += fz * (planned[:2] + rz @ (np.asarray(point)[:2] - sample.sole[side][:2]))
        turned += fz * (rz @ np.asarray(velocity)[:2])
        total += fz
    return (placed / total, turned / total) if total > 0.0 else None


def pelvis_tilt(sample: SimSample) -> float:
    """Angle (rad) between the pelvis's z axis and the vertical."""
    return float(np.arccos(np.clip(sample.pelvis.rotation[2, 2], -1.0, 1.0)))


def _fell(sample: SimSample, config: Config) -> str:
    if sample.base_pos[2] < config.sim.fall_height_m:
        return f"the pelvis dropped to {sample.base_pos[2]:.2f} m"
    if pelvis_tilt(sample) > config.sim.fall_tilt_rad:
        return f"the pelvis tilted {pelvis_tilt(sample):.2f} rad"
    return ""


class ClosedLoop:
    """Planner, IK and simulated robot wired together for one walk."""

    def __init__(self, config: Config, model: str | None = None, gui: bool = False) -> None:
        self.config = config
        self.planner = TurningWalkPlanner(config, model)
        self.footsteps = self.planner.footsteps
        self.commander = JointCommander(config)
        self.ik = self.commander.ik
        # Physics beside the controller (physics_process.py) unless the MPC needs each new state first.
        parallel = config.sim.parallel_physics and config.sim.com_feedback_gain <= 0.0
        self.sim: SimulatedRobot | PhysicsProcess = (
            PhysicsProcess(config, gui) if parallel else SimulatedRobot(config, gui=gui)
        )
        self.com_height = config.robot.com_height_m
        first = self.planner._output(0.0, time.perf_counter(), "")  # the standstill setpoint
        targets = gait_targets(self.footsteps, first, self.com_height)
        self.stand = self.commander.stand(targets["com"], targets["yaw"], targets["soles"])
        if self.stand.ik.position_error_m > 1e-3:
            raise IrfGaitError("the standing posture is out of reach of the IK")
        self.sim.reset(self.stand.ik.q[:3], self.stand.ik.q[3:7], self.stand)

    def _next(self, sample: SimSample | None) -> tuple[CycleOutput, PendingCommand, SoleTargets] | str | None:
        """The next cycle's setpoint, its command (without the torques that need the robot's state)
        and its sole targets; None at the end of the walk, or the reason the planner failed.
        ``sample`` is the state the MPC may start from."""
        if self.planner.done:
            return None
        try:
            if sample is not None:
                self._feed_back(sample)
            out = self.planner.cycle()
            t = gait_targets(self.footsteps, out, self.com_height)
            pending = self.commander.prepare(
                t["com"], t["zmp"], t["yaw"], t["soles"], t["stance"], out.com_vel
            )
            return out, pending, t["soles"]
        except IrfGaitError as exc:  # the walk stops here; the log up to now stays valid
            return str(exc)

    def _feed_back(self, sample: SimSample) -> None:
        """Start the MPC from the measured COM state (blended with the model by com_feedback_gain),
        placed on the planned footholds."""
        gain = self.config.sim.com_feedback_gain
        if gain <= 0.0:
            return
        t = self.planner.t
        measured = on_plan(
            sample, {s: self.footsteps.foot_state(s, t) for s in SIDES}, sample.com, sample.com_vel
        )
        if measured is not None:
            self.planner.measure_com(*measured, gain)

    def close(self) -> None:
        self.sim.close()

    def run(self) -> SimResult:
        """The walk, one control cycle after the other.

        Cycle k+1 is prepared (MPC, IK, feedforward) while the physics of cycle k runs, and finished
        (attitude torque) with the state cycle k returns. With the MPC fed back on the measured COM,
        it waits for that state first.
        """
        config, sim = self.config, self.sim
        log = SimLog()
        start = time.perf_counter()
        sample = sim.read()
        for _ in range(round(config.sim.settle_s / sim.dt)):
            sim.start(self.stand)
            sample = sim.wait()
        fall_reason, planner_error = "", ""
        steps_done = 0
        sim_s = 0.0
        feedback = config.sim.com_feedback_gain > 0.0
        upcoming = self._next(sample)
        while isinstance(upcoming, tuple):
            out, pending, soles = upcoming
            command = self.commander.finish(pending, sample.pelvis, sample.com_vel)
            sim.start(command)
            if feedback:
                sample = sim.wait()
                upcoming = self._next(sample)
            else:
                upcoming = self._next(None)
                sample = sim.wait()
            sim_s += sim.dt
            self._record(log, out, sample, command, soles)
            steps_done = sum(1 for s in self.footsteps.swings if s.t_end <= out.t + 1e-9)
            fall_reason = _fell(sample, config)
            if fall_reason:
                break
        if isinstance(upcoming, str) and not fall_reason:
            planner_error = upcoming
        wall = time.perf_counter() - start  # the control loop only: the IRF log is made after it
        log.zmp_meas_irf = self._measured_zmp_irf(log)
        return SimResult(
            config, self.planner.model, self.footsteps, log, bool(fall_reason), fall_reason, steps_done, wall,
            sim_s + config.sim.settle_s, planner_error,
        )  # fmt: skip

    def _measured_zmp_irf(self, log: SimLog) -> list[FloatArray]:
        """The measured ZMP (on the plan) in the IRF, all samples at once, from the planned ones' y."""
        if not log.t:
            return []
        path = self.footsteps.path
        points, hints = np.array(log.zmp_meas_on_plan), np.array(log.zmp_ref_irf)[:, 1]
        irf = np.full_like(points, np.nan)
        ok = np.all(np.isfinite(points), axis=1)
        try:
            irf[ok] = path.to_irf(points[ok], hints[ok])
        except IrfGaitError:  # some ZMP past the turn centre (a falling robot): point by point
            for i in np.flatnonzero(ok):
                with contextlib.suppress(IrfGaitError):
                    irf[i] = path.to_irf(points[i], hints[i])
        return list(irf)

    def _record(
        self, log: SimLog, out: CycleOutput, sample: SimSample, command: JointCommand, soles: SoleTargets
    ) -> None:
        ik = command.ik
        meas = sample.zmp if sample.zmp is not None else np.array([np.nan, np.nan])
        zmp = on_plan(sample, soles, sample.zmp, np.zeros(2)) if sample.zmp is not None else None
        log.t.append(out.t)
        log.zmp_ref.append(out.zmp)
        log.zmp_ref_irf.append(out.zmp_irf)
        log.zmp_meas.append(meas)
        log.zmp_meas_on_plan.append(zmp[0] if zmp is not None else np.full(2, np.nan))
        log.cop_contact.append(
            sample.cop_contact if sample.cop_contact is not None else np.array([np.nan] * 2)
        )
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
        log.pelvis_tilt.append(pelvis_tilt(sample))


def run_sim(config: Config, model: str | None = None, gui: bool = False) -> SimResult:
    loop = ClosedLoop(config, model, gui)
    try:
        return loop.run()
    finally:
        loop.close()


def zmp_errors(result: SimResult, t_end: float = math.inf) -> dict[str, float]:
    """RMS of measured minus planned ZMP in the IRF (lateral x, forward y), over valid samples up to
    ``t_end`` (s)."""
    ref = np.array(result.log.zmp_ref_irf)
    meas = np.array(result.log.zmp_meas_irf)
    ok = np.all(np.isfinite(meas), axis=1) & (np.array(result.log.t) <= t_end)
    if not np.any(ok):
        return {"zmp_err_lateral_rms_m": math.nan, "zmp_err_forward_rms_m": math.nan}
    err = meas[ok] - ref[ok]
    return {
        "zmp_err_lateral_rms_m": float(np.sqrt(np.mean(err[:, 0] ** 2))),
        "zmp_err_forward_rms_m": float(np.sqrt(np.mean(err[:, 1] ** 2))),
        "zmp_err_lateral_mean_m": float(np.mean(err[:, 0])),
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
    mine = zmp_errors(result, t_end)["zmp_err_lateral_rms_m"]
    theirs = zmp_errors(baseline, t_end)["zmp_err_lateral_rms_m"]
    return {
        "window_end_s": t_end,
        f"{result.model}_lateral_rms_m": mine,
        f"{baseline.model}_lateral_rms_m": theirs,
        "ratio": theirs / mine if mine > 0 else math.nan,
    }
