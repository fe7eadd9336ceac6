"""A change of the walk in progress, or a walk from a standstill, planned beside the control cycle,
for a robot that does not wait for its commands (real time).

Planned in the cycle, a change held the robot's last command for 0.1-0.3 s and the robot fell;
planned in a thread of the cycle's process, it slowed the cycle down (``planning/worker.py``). So it
is asked for here, planned in the worker's process from a snapshot of the walk, and taken over at a
cycle once it is ready (``take``). One change at a time. A change with no answer after
``timeout_s`` of wall time, or still pending when its walk ends, is given up (``overdue``). A change
that came too late for its step, or was given up at its first cycle, may be planned again from now,
``retries`` times at most (``retry``). What to tell the robot's user (a status, a log line) is the
caller's.

A walk from a standstill is planned here too: in the cycle's thread, a 104-step walk's plan and its
check ahead took 0.5 s of a SCHED_FIFO core, in which the robot had no new command and, beside a busy
process, the estimator no core (a real-time walk was lost when its ``com_state`` went silent). It
is given up only after ``start_timeout_s``, or when another walk started meanwhile.
"""

from __future__ import annotations

import math
from concurrent.futures import Future
from dataclasses import dataclass

from irf_gait_ros.errors import RequestError, StalePlanError
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import CloseFeet, Halt, PlannedWalk, WalkSession
from irf_gait_ros.planning.worker import PlanningWorker

# A change planned beside the cycle that has no answer this long after it was asked for (wall) is
# given up: the worker runs on the time the robot's processes leave, and on a machine with none to
# spare it may not run at all (a full core's load beside them, measured).
CHANGE_PLAN_TIMEOUT_S = 2.0
# A walk from the standstill waits longer: the robot stands meanwhile, and the worker, at nice 19
# beside the robot's real-time processes, has a fraction of a core. Measured: a 21-step walk took
# 1.2 s beside three real-time processes (0.21 s in one quiet process); a 1,004-step walk takes
# 2.6 s in one quiet process, so some 15 s beside them.
START_PLAN_TIMEOUT_S = 60.0
CHANGE_RETRIES = 2  # a change too late for its step is planned again this often before it is refused


@dataclass(frozen=True)
class Taken:
    """What ``take`` did with the answer: the session's message when it took the change over, or
    the reason it did not (``retriable``: it came too late for its step, and may be planned again)."""

    message: str = ""
    refusal: str = ""
    retriable: bool = False


class ChangeBeside:
    """The change of ``session``'s walk being planned beside its control cycle (``lead_s``: it starts
    at the first lift-off at least this long after it was asked for)."""

    def __init__(
        self,
        session: WalkSession,
        lead_s: float,
        timeout_s: float = CHANGE_PLAN_TIMEOUT_S,
        retries: int = CHANGE_RETRIES,
        start_timeout_s: float = START_PLAN_TIMEOUT_S,
    ) -> None:
        self.session, self.lead_s, self.timeout_s, self.retries = session, lead_s, timeout_s, retries
        self.start_timeout_s = start_timeout_s
        # Started now, its imports done before any walk: started with the first walk in real time,
        # it slowed that walk's first cycles down (9 ms for 3 s).
        self.worker = PlanningWorker()
        self.worker.start()
        self.request: WalkRequest | CloseFeet | Halt | None = None
        self.quiet = False  # the change is a stream's repeat: its taking is not logged
        self._future: Future | None = None
        self.asked_s = -math.inf  # when the change in progress was asked for (the caller's now_s)
        self._outcome: PlannedWalk | RequestError | None = None
        self._retried = 0
        self.starting = False  # the request is a walk from a standstill (``ask``)

    @property
    def pending(self) -> bool:
        """A change is being planned (its answer has not come)."""
        return self._future is not None and not self._future.done()

    @property
    def ready(self) -> bool:
        """An answer waits to be taken at the next cycle."""
        return self._outcome is not None

    def ask(self, request: WalkRequest | CloseFeet | Halt, quiet: bool, now_s: float) -> bool:
        """Plan ``request`` (a walk, or the walk's feet closing) from the walk in progress as it is
        now, or from the standstill (call it in the cycle's thread: the snapshot is taken here);
        False, and nothing asked, while another change is pending."""
        if self.pending:
            return False
        walking = self.session.walking
        base = self.session.planner.snapshot() if walking and self.session.planner is not None else None
        self.request, self.quiet, self._outcome = request, quiet, None
        self.starting = not walking  # a walk from a standstill: no walk of its own to end
        future = self.worker.plan(self.session, base, request, self.lead_s)
        self._future, self.asked_s = future, now_s

        def planned(done: Future) -> None:
            if done is not self._future:
                return  # given up (``overdue``)
            exc = done.exception()
            if exc is not None and not isinstance(exc, RequestError):
                exc = RequestError(f"the change could not be planned: {exc}")
            self._outcome = exc if exc is not None else done.result()

        future.add_done_callback(planned)
        return True

    def overdue(self, now_s: float) -> str:
        """Give up a change pending past ``timeout_s``, or when its walk ended: the reason ("" while
        it may still come). Its answer, when it comes, is dropped."""
        if not self.pending:
            return ""
        goes_on = self.session.walking != self.starting  # the walk it changes, or the standstill
        timeout_s = self.start_timeout_s if self.starting else self.timeout_s
        if goes_on and now_s - self.asked_s <= timeout_s:
            return ""
        self._future = None
        if goes_on:
            what = "walk" if self.starting else "change"
            return f"the {what} could not be planned within {timeout_s:.1f} s (no CPU to spare)"
        if self.starting:
            return "another walk started before this one was planned"
        return "the walk ended before the change was planned"

    def drop(self) -> None:
        """Forget the change pending or waiting to be taken (a stop supersedes it): its answer, when
        it comes, is dropped."""
        self._future, self._outcome, self._retried = None, None, 0

    def take(self) -> Taken | None:
        """At a cycle: take the answer over into the session, once it came (None before)."""
        outcome, self._outcome = self._outcome, None
        if outcome is None:
            return None
        try:
            if isinstance(outcome, RequestError):
                raise outcome
            message = self.session.adopt(outcome)
        except RequestError as exc:  # a stale one came too late for its step: it may be planned again
            return Taken(refusal=str(exc), retriable=isinstance(exc, StalePlanError))
        self._retried = 0
        return Taken(message=message)

    def retry(self, now_s: float) -> bool:
        """Plan the last change again from now (it came too late for its step, or was given up at
        its first cycle), ``retries`` times at most and only while its walk goes on; False (and the
        count starts again) when it is not."""
        if self._retried < self.retries and self.session.walking and self.request is not None:
            self._retried += 1
            return self.ask(self.request, self.quiet, now_s)
        self._retried = 0
        return False

    def close(self) -> None:
        self.worker.close()
