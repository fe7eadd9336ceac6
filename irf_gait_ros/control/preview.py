"""The command preview: the plan's next joint commands, for a robot whose controller is late.

Each cycle the MPC has planned the COM and the ZMP over its whole horizon, and the footsteps fix
the feet: the commands of the next tens of milliseconds are known now. The preview turns the plan
at the first horizon samples ahead (40 ms apart) into joint commands, as the cycle does for its
own: the legs' IK (``leg_ik``, one warm-started solver per sample, whose target moves a few mm a
cycle) and the inverse-dynamics feedforward of the planned motion (``dynamics``), saturated at the
joints' limits. The feedback of the cycle (pelvis attitude, COM damping, the stabilizer's force)
needs measurements that have not come yet: it is in the first point (the cycle's own command) and
fades out linearly towards the second. The hardware interface plays the newest preview by its own
clock while no newer command comes (``CommandPreview.command_at``), and holds its last point past
its end: a controller late by tens of milliseconds no longer leaves the robot on a stale command.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from irf_gait_ros.config import Config
from irf_gait_ros.control.leg_ik import AnalyticIk
from irf_gait_ros.control.whole_body import WholeBodyCommand, WholeBodyController
from irf_gait_ros.planning.footsteps import stance_side
from irf_gait_ros.planning.session import WalkSession
from irf_gait_ros.robot.dynamics import InverseDynamics, SoleTargets
from irf_gait_ros.robot.interface import CommandPreview, JointCommand

# The preview's IK stops at 0.1 mm of COM error (one quasi-Newton step, mostly, from the last
# cycle's solution of the same sample): a hundred times below the preview's own error between its
# points 40 ms apart (up to 0.02 rad at the swing knee), at a third of the cycle IK's cost.
PREVIEW_COM_TOL_M = 1e-4


class PreviewMaker:
    """The preview of each cycle's command, ``control.preview_horizon_s`` ahead."""

    def __init__(self, config: Config, whole_body: WholeBodyController) -> None:
        self.config = config
        self.horizon_s = config.control.preview_horizon_s
        self.dt = config.mpc.control_period_s
        self.whole_body = whole_body
        model = whole_body.ik.model
        self.model = model
        # Its own scratch data: the cycle's command may still refer to the controller's.
        self.dynamics = InverseDynamics(model, whole_body.ik.sole_ids, whole_body.joint_names)
        samples = int(np.ceil(self.horizon_s / config.mpc.horizon_sample_s)) + 1
        self.solvers = [AnalyticIk(whole_body.ik, PREVIEW_COM_TOL_M) for _ in range(samples)]

    def restart(self) -> None:
        for solver in self.solvers:
            solver.restart()

    def preview(
        self,
        session: WalkSession,
        command: WholeBodyCommand,
        moved: Callable[[SoleTargets], SoleTargets] | None = None,
    ) -> CommandPreview:
        """``command`` (this cycle's, at offset 0) followed by the plan's commands ahead (offsets
        from it, s); the command alone while standing or before the first MPC solution. ``moved``:
        the sole targets as the command's were (the contact-aware feet's offsets, held over the
        preview: no newer force reading will come while it plays)."""
        planner = session.planner
        ahead = planner.plan_ahead(self.horizon_s) if planner is not None and session.walking else None
        if ahead is None or ahead[4].size == 0:
            return CommandPreview((0.0,), (command.joints,))
        com, _, zmp, heading, index = ahead
        fs, robot, k = planner.footsteps, self.config.robot, planner.k
        times, commands = [0.0], [command.joints]
        q_last, v_last, t_last = command.ik.q, self.whole_body.last_velocity, 0.0
        limits, v_index = self.whole_body.limits, self.dynamics.v_index
        for j in range(index.size):
            i = int(index[j])
            soles = planner.soles_at(i) if moved is None else moved(planner.soles_at(i))
            target = np.array([com[j, 0], com[j, 1], robot.com_height_m])
            result = self.solvers[min(j, len(self.solvers) - 1)].solve(target, float(heading[j]), soles)
            t = (i - k) * self.dt
            v = pin.difference(self.model, q_last, result.q) / (t - t_last)
            a = (v - v_last) / (t - t_last)
            stance = stance_side(int(fs.support[min(i, fs.support.size - 1)]))
            com_acc = robot.omega**2 * (com[j] - zmp[j])  # Eq 5 (LIP, world), m/s^2
            _, ff = self.whole_body.planned_feedforward(
                result.q, v, a, zmp[j], com_acc, soles, stance, self.dynamics
            )
            commands.append(limits.clamp(JointCommand(result.joints, v[v_index], ff.torques)))
            times.append(t)
            q_last, v_last, t_last = result.q, v, t
        return CommandPreview(tuple(times), tuple(commands))
