"""The `walk` action's goals on the planner's walk session: which goal the walk in progress answers,
its feedback at every landing, and how it ends (succeeded, canceled or aborted).

A goal is accepted when its walk starts (``PlannerNode.on_walk_goal``) or is held until the robot
takes commands, and executed when the walk ends (``end``), answering at once. Not a coroutine
awaiting the walk's end, as rclpy's examples have it: in Jazzy an awaiting task is polled on every
spin (ros2/rclpy#1405), 12,700 times a second, which cost the planner node a third of a core.
"""

from __future__ import annotations

import numpy as np
from irf_gait_msgs.action import Walk
from rclpy.action.server import ServerGoalHandle

from irf_gait_ros.planning.session import DONE, WALKING, WalkSession


class WalkGoals:
    """The goal in progress (at most one), the outcomes of ended goals until they are executed,
    and the ZMP errors of the step in progress."""

    def __init__(self, session: WalkSession) -> None:
        self.session = session
        self.goal: ServerGoalHandle | None = None
        self.outcomes: dict[int, tuple[str, str]] = {}  # ended goals (by id) until executed
        self.step_zmp_errors: list[float] = []  # m, measured minus planned ZMP, this step
        self.feedback_steps = 0

    def started(self) -> None:
        """A goal's walk has just started: its feedback counts from here."""
        self.feedback_steps = 0
        self.step_zmp_errors.clear()

    def accepted(self, goal_handle: ServerGoalHandle, waiting: bool = False) -> None:
        """``waiting``: its walk is held until the robot takes commands (``PlannerNode._apply``)."""
        self.goal = goal_handle
        if self.session.state != WALKING and not waiting:  # it ended (or faulted) before it was accepted
            self.end(*self.outcome())

    def outcome(self) -> tuple[str, str]:
        """How the walk that just ended ends its goal: succeeded, canceled (halted) or aborted."""
        if self.session.state == DONE:
            if self.goal is not None and self.goal.is_cancel_requested:
                return "canceled", self.session.message
            if self.session.message.startswith("stopped"):  # the stop service ended it early
                return "aborted", f"{self.session.message}, by the stop service"
            return "succeeded", self.session.message
        return "aborted", self.session.message

    def end(self, outcome: str, message: str) -> None:
        """The goal in progress (if any) ends so; the executor runs ``execute`` next."""
        if self.goal is None:
            return
        goal, self.goal = self.goal, None
        self.outcomes[id(goal)] = (outcome, message)
        goal.execute()

    def execute(self, goal_handle: ServerGoalHandle) -> Walk.Result:
        """The walk's end, as ``end`` settled it."""
        outcome, message = self.outcomes.pop(id(goal_handle), ("aborted", "the walk ended unseen"))
        if outcome == "succeeded":
            goal_handle.succeed()
        elif outcome == "canceled":
            goal_handle.canceled()
        else:
            goal_handle.abort()
        steps = int(self.session.steps_done)
        return Walk.Result(success=outcome == "succeeded", steps_done=steps, message=message)

    def feedback(self, support: int) -> None:
        """Once per landing: the steps done, the support, and this step's ZMP error (RMS, m)."""
        if self.goal is None or self.session.steps_done == self.feedback_steps:
            return
        self.feedback_steps = self.session.steps_done
        errors = np.asarray(self.step_zmp_errors)
        self.step_zmp_errors.clear()
        self.goal.publish_feedback(
            Walk.Feedback(
                steps_done=int(self.session.steps_done),
                support=support,
                zmp_error=float(np.sqrt(np.mean(errors**2))) if errors.size else float("nan"),
            )
        )
