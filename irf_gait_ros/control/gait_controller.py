"""The robot's gait controller: each 4 ms cycle, a measurement in and a joint command out.

One object serves the CLI's closed loop (``irf-gait sim``) and the planner node alike, so a walk is
driven the same way wherever it runs. A cycle is:

1. plan: the walk session's next setpoint (the MPC; ``planning/``), or the standing pose;
2. IK and inverse-dynamics feedforward of that setpoint (``whole_body``);
3. feedback: the stabilizer's DCM feedback (``stabilizer.py``) and the pelvis wrench from the
   newest IMU reading and COM velocity.

Steps 1-2 do not need the robot's newest state, so they run in :meth:`GaitController.prepare`, and
3 in :meth:`GaitController.finish`: a caller may let the physics (or the hardware) run between the
two. While standing (before, between and after walks) the controller holds the standing pose: the
converged IK of the COM over the middle of the feet, with its static feedforward. Holding it for
``sim.settle_s`` is how a walk starts from rest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.control.foot_force import FootForceControl
from irf_gait_ros.control.on_plan import point_on_plan, zmp_on_plan
from irf_gait_ros.control.preview import PreviewMaker
from irf_gait_ros.control.stabilizer import DcmStabilizer, StabilizerOutput, dcm
from irf_gait_ros.control.step_adjuster import FeetReading, StepAdjuster, StepDecision
from irf_gait_ros.control.touchdown import TouchdownTiming
from irf_gait_ros.control.whole_body import PendingCommand, WholeBodyCommand, WholeBodyController
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.planning.footsteps import stance_side
from irf_gait_ros.planning.planner import CycleOutput
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import WALKING, SessionCycle, WalkSession
from irf_gait_ros.robot.interface import CommandPreview, PelvisState

FloatArray = NDArray[np.float64]
# A walk starts from the measured pose when the robot stands measurably away from the plan's: more
# than the estimator's own error (~2 mm RMS, README) and the IMU's heading noise.
REANCHOR_M = 0.005
FOOT_DAMPING_MIN_FZ_N = 50.0  # a foot carrying less has no centre of pressure worth following
REANCHOR_RAD = 0.01


@dataclass(frozen=True)
class Measurement:
    """What the controller reads of the robot each cycle (world axes); None: not measured."""

    pelvis: PelvisState | None = None  # IMU
    com: FloatArray | None = None  # (3,) m
    com_velocity: FloatArray | None = None  # (3,) m/s
    # Each sole's (centre, rotation) and its weight in the contact (0: in the air; N or a 0..1
    # weight): they place the COM on the planned footholds (the stabilizer, the MPC's COM feedback).
    soles: dict[str, tuple[FloatArray, FloatArray]] | None = None
    sole_forces: dict[str, float] | None = None
    # Each ankle F/T sensor's wrench [f, m] in its sole frame, about the sole centre (N, N m).
    sole_wrenches: dict[str, FloatArray] | None = None


class CycleSplit(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """What one cycle cost, by part (s): the plan (MPC), the IK, the feedforward, the feedback."""

    plan_s: float = 0.0
    ik_s: float = 0.0
    feedforward_s: float = 0.0
    feedback_s: float = 0.0

    @property
    def total_s(self) -> float:
        return self.plan_s + self.ik_s + self.feedforward_s + self.feedback_s


class PreparedCycle(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """A cycle planned and solved up to the feedback that needs the newest measurement."""

    planned: SessionCycle
    pending: PendingCommand | None  # None while standing (the standing command is held)
    split: CycleSplit = CycleSplit()  # what preparing it cost (plan, IK, feedforward)


class ControlCycle(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    """One cycle's result: the command to send and the setpoint it realizes."""

    command: WholeBodyCommand
    planned: SessionCycle
    stabilizer: StabilizerOutput | None = None  # None while standing
    split: CycleSplit = CycleSplit()  # what the cycle cost, by part
    step: StepDecision | None = None  # the swing foot's foothold moved (step adjustment), if any

    @property
    def walking(self) -> bool:
        return self.planned.walking

    @property
    def setpoint(self) -> CycleOutput | None:
        return self.planned.output


def stance_pose(soles: dict[str, tuple[FloatArray, FloatArray]]) -> tuple[FloatArray, float]:
    """The soles' midpoint (x, y) and mean heading (rad) from their measured poses."""
    centre = 0.5 * (np.asarray(soles["left"][0], float)[:2] + np.asarray(soles["right"][0], float)[:2])
    yaws = [float(np.arctan2(rot[1, 0], rot[0, 0])) for _, rot in (soles["left"], soles["right"])]
    mean = yaws[0] + 0.5 * float(np.angle(np.exp(1j * (yaws[1] - yaws[0]))))
    return centre, mean


class GaitController:
    """Walk session (plan) + whole-body controller (IK, feedforward, feedback), cycle by cycle."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.session = WalkSession(config)
        self.whole_body = WholeBodyController(config)
        self.joint_names = self.whole_body.joint_names
        self.com_feedback_gain = config.control.com_feedback_gain
        self.stabilizer = DcmStabilizer(config)
        self.step_adjuster = StepAdjuster(config)
        self.foot_force = FootForceControl(config)
        self.touchdown = TouchdownTiming(config)
        self._standing: tuple[tuple, WholeBodyCommand] | None = None
        self.previews = PreviewMaker(config, self.whole_body)

    @property
    def needs_state_before_planning(self) -> bool:
        """With COM feedback the MPC starts from the newest measurement, so prepare() must wait."""
        return self.com_feedback_gain > 0.0

    def request(self, request: WalkRequest, measurement: Measurement | None = None) -> str:
        """Start (or change) a walk; RequestError with the reason when refused. A walk that starts
        from standing starts where ``measurement`` puts the soles (re-anchoring), when given."""
        note = self.reanchor(measurement)
        message = self.session.request(request)
        if note:
            self.session.message = message = f"{message} ({note})"
        return message

    def reanchor(self, measurement: Measurement | None) -> str:
        """Before a walk from standing: the standstill moved to where ``measurement`` puts the soles
        when the robot stands measurably away from the plan's, and what that moved, in words ("":
        nothing moved; walking, or with the feet apart, nothing is)."""
        standing = not self.session.walking and not self.session.feet_apart
        if not standing or measurement is None or measurement.soles is None:
            return ""
        origin, heading = stance_pose(measurement.soles)
        planned = self.session.standing()
        moved = np.linalg.norm(origin - planned.com[:2])
        turned = abs(float(np.angle(np.exp(1j * (heading - planned.yaw)))))
        if moved <= REANCHOR_M and turned <= REANCHOR_RAD:
            return ""
        self.session.anchor(origin, heading)
        self.previews.restart()
        # The whole-body controller's IK and its finite differences start over in the new frame (a
        # warm start 3 cm away would read as a 7 m/s jump of the base).
        self.standing_command()
        return f"from the measured pose, {moved * 100:.1f} cm and {turned:.3f} rad off the plan"

    def standing_command(self) -> WholeBodyCommand:
        """The standing pose of the session's current standstill (solved once per pose)."""
        planned = self.session.standing()
        key = (tuple(planned.com), planned.yaw, *((tuple(p), y) for p, y in planned.soles.values()))
        if self._standing is None or self._standing[0] != key:
            self._standing = (key, self.whole_body.stand(planned.com, planned.yaw, planned.soles))
        return self._standing[1]

    def prepare(self, measurement: Measurement | None = None, periods: int = 1) -> PreparedCycle:
        """Plan the next cycle and solve its IK and feedforward (needs no measurement unless the
        MPC is fed back on the measured COM, ``control.com_feedback_gain``). ``periods`` > 1: the
        robot's time moved on that many control periods since the last command (states were
        missed); the plan advances as many cycles on one MPC solve, and the IK is solved once,
        for the last: catching up costs what one cycle costs."""
        start = time.perf_counter()
        if self.needs_state_before_planning and measurement is not None:
            self._feed_back(measurement)
        planned = self.session.cycle(periods)
        out = planned.output
        if out is None:
            return PreparedCycle(planned, None, CycleSplit(plan_s=time.perf_counter() - start))
        plan_s = time.perf_counter() - start
        wb = self.whole_body
        pending = wb.prepare(
            planned.com,
            out.zmp,
            planned.yaw,
            self.foot_force.soles(planned.soles),
            stance_side(out.support),
            out.com_vel,
            elapsed_s=periods * self.config.mpc.control_period_s,
        )
        return PreparedCycle(planned, pending, CycleSplit(plan_s, wb.last_ik_s, wb.last_feedforward_s))

    def finish(self, prepared: PreparedCycle, measurement: Measurement | None = None) -> ControlCycle:
        """Add the feedback of the newest measurement (pelvis wrench) to a prepared cycle."""
        start = time.perf_counter()
        if prepared.pending is None:
            self.stabilizer.reset()
            self.foot_force.reset()
            # The foot damping's ankle offsets of the walk fade out (foot_damping_leak_s).
            command = self.whole_body.release(self.standing_command())
            split = prepared.split._replace(feedback_s=time.perf_counter() - start)
            return ControlCycle(command, prepared.planned, None, split)
        m = measurement if measurement is not None else Measurement()
        planned, out = prepared.planned, prepared.planned.output
        placed = self._on_plan(m, planned)
        omega = self.config.robot.omega
        stabilized = self.stabilizer.update(
            out.zmp,
            dcm(out.com, out.com_vel, omega),
            dcm(*placed, omega) if placed is not None else None,
            planned.soles,
            stance_side(out.support),
        )
        force = stabilized.force if self.stabilizer.enabled and placed is not None else None
        damping = self.stabilizer.enabled and self.config.control.foot_damping_rad_per_nms > 0.0
        cop_errors = self._cop_errors(m, planned, stabilized) if damping else None
        command = self.whole_body.finish(prepared.pending, m.pelvis, m.com_velocity, force, cop_errors)
        # The soles' normal forces (N), read once for the parts that use them (none: not read).
        wrenches = m.sole_wrenches
        used = self.foot_force.enabled or self.step_adjuster.enabled or self.touchdown.enabled
        fz = {side: float(w[2]) for side, w in wrenches.items()} if used and wrenches is not None else None
        if self.foot_force.enabled and fz is not None:
            # The next cycle's sole targets (this one's IK is solved): one cycle behind the sensors.
            self.foot_force.update(stabilized.shares, fz)
        step = None
        if placed is not None and self.session.planner is not None and self.step_adjuster.enabled:
            # The next cycle's MPC and swing plan on the foothold chosen here (off: no feet read).
            step = self.step_adjuster.update(
                self.session.planner,
                placed,
                (out.com, out.com_vel),
                out.alpha,
                self._feet(m, planned, stabilized, fz),
            )
        planner = self.session.planner
        if self.touchdown.enabled and fz is not None and planner is not None and not planner.done:
            # An early contact ends the swing where the foot is: the next cycle plans from there.
            landed = self.touchdown.update(planner, fz, planned.soles)
            if landed is not None and self.foot_force.enabled:
                # The landed sole's target stays at its height; the plan's comes in with the leak.
                height = planner.soles_at(planner.k)[landed.side][0][2]
                self.foot_force.carry(landed.side, float(planned.soles[landed.side][0][2] - height))
        ready = prepared.split
        split = CycleSplit(ready.plan_s, ready.ik_s, ready.feedforward_s, time.perf_counter() - start)
        return ControlCycle(command, planned, stabilized, split, step)

    @staticmethod
    def _feet(
        m: Measurement, planned: SessionCycle, stabilized: StabilizerOutput, fz: dict[str, float] | None
    ) -> FeetReading:
        """What the soles say to the step adjuster: the ZMP measured and commanded, off the plan's,
        and their normal forces ``fz`` (N)."""
        zmp_plan = np.asarray(planned.output.zmp, float)[:2]
        wrenches = m.sole_wrenches
        measured = zmp_on_plan(wrenches, planned.soles) if wrenches is not None else None
        return FeetReading(
            measured - zmp_plan if measured is not None else None,
            np.asarray(stabilized.zmp_cmd, float)[:2] - zmp_plan,
            fz,
        )

    @staticmethod
    def _cop_errors(
        m: Measurement, planned: SessionCycle, stabilized: StabilizerOutput
    ) -> dict[str, tuple[FloatArray, float]] | None:
        """The stance foot's commanded minus measured centre of pressure in its sole frame (m, x
        forward, y left) and its normal force (N), for the foot damping; in single support only
        (in double support the CoP of each foot depends on how the weight splits, which the ZMP
        does not fix)."""
        if m.sole_wrenches is None:
            return None
        errors = {}
        for side, cop in stabilized.cops.items():
            if stabilized.shares[side] < 1.0:  # double support: the normal forces split as they may
                continue
            w = np.asarray(m.sole_wrenches[side], float)
            if w[2] <= FOOT_DAMPING_MIN_FZ_N:
                continue
            centre, yaw = planned.soles[side]
            c, s = np.cos(yaw), np.sin(yaw)
            wanted = np.array([[c, s], [-s, c]]) @ (np.asarray(cop, float) - np.asarray(centre, float)[:2])
            errors[side] = (wanted - np.array([-w[4], w[3]]) / w[2], float(w[2]))
        return errors

    def _on_plan(self, m: Measurement, planned: SessionCycle) -> tuple[FloatArray, FloatArray] | None:
        """The measured COM and its velocity placed on the planned footholds (None: not measured)."""
        if m.com is None or m.com_velocity is None or m.soles is None or m.sole_forces is None:
            return None
        return point_on_plan(m.com, m.com_velocity, m.soles, m.sole_forces, planned.soles)

    def cycle(self, measurement: Measurement | None = None, periods: int = 1) -> ControlCycle:
        """One whole cycle, for callers that have the measurement before planning (the nodes);
        ``periods``: control periods since the last command (``prepare``)."""
        return self.finish(self.prepare(measurement, periods), measurement)

    def preview(self, cycle: ControlCycle) -> CommandPreview:
        """The cycle's command and the plan's commands ahead (``control/preview.py``), for the
        hardware to play while no newer command comes. Made after the command is sent: it is not
        on the path from a state to its command."""
        return self.previews.preview(self.session, cycle.command, self.foot_force.soles)

    def _feed_back(self, measurement: Measurement) -> None:
        """Start the MPC from the measured COM state placed on the planned footholds."""
        planner = self.session.planner
        if planner is None or self.session.state != WALKING:
            return
        if measurement.soles is None or measurement.sole_forces is None or measurement.com is None:
            raise ConfigError("control.com_feedback_gain > 0 needs the sole poses and forces measured")
        planned = planner.soles_at(planner.k)
        placed = point_on_plan(
            measurement.com, measurement.com_velocity, measurement.soles, measurement.sole_forces, planned
        )
        if placed is not None:
            planner.measure_com(*placed, self.com_feedback_gain)
