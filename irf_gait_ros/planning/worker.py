"""A change of the walk planned in a process of its own, beside a real-time control cycle.

A robot that does not wait for its commands (real time) walks on while a change of its walk is
planned (``WalkSession.plan``: 0.1-0.6 s of CPU). Planned in a thread of the controller's process,
it shared the interpreter lock with the control cycle: each time the cycle let the lock go the
planner kept it for the switch interval or for one of its longer numpy calls (up to 14 ms,
measured), the cycle took 8-17 ms instead of 1-2 on a loaded 2-core machine, the commands came
50-200 ms late for seconds and the robot fell (3 of 7 CI runs). Here it is planned in a process at
the lowest CPU priority (nice 19, from its first instruction): the cycle never waits for it, and it
runs on the time the robot's own processes leave. On a machine too busy to plan it in time, it
comes too late for its step and the caller plans it again or rejects it (``ros/planner_node.py``).

The worker gets a copy of the session as it is (the walk in progress replaced by the caller's
snapshot of it, taken in the cycle's thread) and plans from it; the walk it changes and the halted
walk it resumes are sent back as marks, not copies, and mapped back to the caller's own objects,
so that ``WalkSession.adopt`` still finds out whether the walk changed meanwhile. The walks go
both ways as ``PlannerInTransit``: the plan from what planning from its present reads on (a
minute's walk sent whole was 5.5 MB, 6-10 ms of pickling in the caller's process each way), the
cycle count and the state; their models are made again on arrival. The worker keeps the plans
it answered: a walk in progress that came from it is named (``_Kept``), not sent, and made there
from its own copy as it would have arrived (its pickle's 0.5-1 ms in the caller's process, each
change); the caller tells it, with each request, which it may let go. Requests and
answers are pickles on the worker's stdin and stdout, written and read by threads of the caller's
(a pipe holds 64 kB: the caller's thread must not wait for a worker that runs last). The worker
exits when its stdin closes: when the caller closes it, or dies.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import pickle
import queue
import subprocess
import sys
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future
from typing import BinaryIO

from irf_gait_ros.errors import StalePlanError
from irf_gait_ros.planning.footsteps import FootstepPlan, rows_read_from
from irf_gait_ros.planning.planner import PlannerInTransit, TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import CloseFeet, Halt, PlannedWalk, WalkSession

# Its start: no Ctrl-C (the terminal's goes to the caller too, which ends it) and the lowest
# priority (nice 19: a sixtieth of a core beside a busy process, and never none, as SCHED_IDLE would
# give it) before anything else, the imports (1-2 s of CPU) included. It stays in the caller's
# session: with the kernel's autogroup (on here) a session of its own would have its own fair share
# of the CPU, whatever its niceness, and it slowed the control cycle down (cycles of 9 ms for 3 s).
WORKER_COMMAND = (
    "import os, signal; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0)); os.nice(19); "
    "from irf_gait_ros.planning.worker import serve; serve()"
)


@dataclasses.dataclass(frozen=True)
class _Kept:
    """A walk's plan that the worker answered (request ``ident``), named instead of sent: the
    worker makes of its own copy what ``FootstepPlan.in_transit(rows_from, present)`` would have
    carried (``_resolved``)."""

    ident: int
    rows_from: int
    present: int


_INSTANCES = itertools.count(1)


@dataclasses.dataclass(frozen=True)
class _Planned:
    """A worker's answer: the planned walk without the walks it refers to, and which they were."""

    planned: PlannedWalk
    changes_walk_in_progress: bool
    resumes_halted_walk: bool


def _plan(
    session: WalkSession, request: WalkRequest | CloseFeet | Halt, lead_s: float
) -> tuple[_Planned, FootstepPlan]:
    """In the worker: ``session.plan`` (``plan_close``, ``plan_halt``) from the session's walk in
    progress (the caller's snapshot); the answer, and the plan of the walk it sends back (to keep)."""
    base = session.planner if session.walking else None
    if isinstance(request, CloseFeet | Halt):
        plan = session.plan_close if isinstance(request, CloseFeet) else session.plan_halt
        planned = plan(request, base, lead_s)
        if planned is None:
            raise StalePlanError("the walk ends as planned first")
    else:
        planned = session.plan(request, base, lead_s)
    changes = planned.changes is not None and planned.changes is session.planner
    resumes = planned.resume is not None and planned.resume is session.halted_walk
    # Sent back without what the caller has of the walk it changes or resumes (``shares``).
    origin = session.planner if changes else session.halted_walk if resumes else None

    def in_transit(fs: FootstepPlan) -> FootstepPlan:
        # Its caches stay here: this worker plans the walk's next change from its own copy.
        twin = fs.in_transit(fs._rows_from, caches=False)
        return twin.shares(origin.footsteps) if origin is not None else twin

    footsteps = in_transit(planned.footsteps)
    walk = planned.planner
    own = footsteps if walk.footsteps is planned.footsteps else in_transit(walk.footsteps)
    sent = dataclasses.replace(
        planned, footsteps=footsteps, planner=PlannerInTransit.of(walk, own), changes=None, resume=None
    )
    return _Planned(sent, changes, resumes), walk.footsteps


def _received(
    answer: _Planned,
    live: TurningWalkPlanner | None,
    resume: TurningWalkPlanner | None,
    kept_as: tuple[int, int] | None = None,
) -> PlannedWalk:
    """In the caller: the worker's answer as a PlannedWalk of the caller's own walks (``live``, the
    walk in progress it was planned from, ``resume``, the halted walk), its plan whole again
    (``FootstepPlan.join``) and its planner made (``PlannerInTransit.restore``), whose plan is the
    one the worker keeps as ``kept_as`` (its name there, for the next change)."""
    planned = answer.planned
    origin = live if answer.changes_walk_in_progress else resume if answer.resumes_halted_walk else None
    for footsteps in {id(fs): fs for fs in (planned.footsteps, planned.planner.footsteps)}.values():
        if footsteps._shared is not None:
            footsteps.join(origin.footsteps)
    walk = planned.planner.restore()
    walk.footsteps.kept_as = kept_as
    same = planned.footsteps is planned.planner.footsteps
    return dataclasses.replace(
        planned,
        planner=walk,
        footsteps=walk.footsteps if same else planned.footsteps,
        changes=live if answer.changes_walk_in_progress else None,
        resume=resume if answer.resumes_halted_walk else None,
    )


def _in_transit(
    planner: TurningWalkPlanner | None, kept: Callable[[FootstepPlan], int | None] | None = None
) -> PlannerInTransit | None:
    """A walk to plan from: its footholds and state, and the boxes and splines of the footholds
    on the ground from what planning from its present reads, without its timeline (a change makes
    its own from there: ``FootstepPlan.in_transit``); its plan named (``_Kept``) when ``kept``
    gives the worker's answer that holds it."""
    if planner is None:
        return None
    fs = planner.footsteps
    rows, present = fs.support.size, rows_read_from(planner.config, planner.k)
    ident = kept(fs) if kept is not None else None
    sent = fs.in_transit(rows, present) if ident is None else _Kept(ident, rows, present)
    return PlannerInTransit.of(planner, sent)


def _resolved(walk: PlannerInTransit, kept: dict[int, FootstepPlan]) -> PlannerInTransit:
    """In the worker: a walk whose plan was named (``_Kept``) with the plan the caller would have
    sent, made from the worker's own through a pickle, as it would have arrived."""
    name = walk.footsteps
    if not isinstance(name, _Kept):
        return walk
    if name.ident not in kept:
        raise RuntimeError(f"the planning worker no longer holds the plan of its answer {name.ident}")
    twin = kept[name.ident].in_transit(name.rows_from, name.present)
    return dataclasses.replace(walk, footsteps=pickle.loads(pickle.dumps(twin)))


def _arrived(session: WalkSession, kept: dict[int, FootstepPlan] | None = None) -> WalkSession:
    """The caller's session in the worker: its walks made planners again (planned from, not
    walked: their first cycle's caches are not made), their plans named taken from ``kept``."""
    for name in ("planner", "_resume"):
        walk = getattr(session, name)
        if isinstance(walk, PlannerInTransit):
            setattr(session, name, _resolved(walk, kept or {}).restore(walked=False))
    return session


def _let_go(held: Iterable[int], seen: int, keep: frozenset[int]) -> list[int]:
    """Of the answers ``held``, those up to ``seen`` (the caller had read them) but ``keep``: the
    plans the worker lets go at a request, and by the same rule the names the caller then no
    longer uses (``PlanningWorker``)."""
    return [i for i in held if i <= seen and i not in keep]


def serve(requests: BinaryIO | None = None, answers: BinaryIO | None = None) -> None:
    """The worker's loop: ``(id, session, request, lead_s, seen, keep)`` in, ``(id, answer,
    error)`` out (the answer a ``_Planned``, or None with the exception that refused it);
    ``(0, None, None)`` first, once it is ready. The plan of each answer is kept under its id until
    a request lets it go (``_let_go``). Ends at the end of its input."""
    requests = requests or sys.stdin.buffer
    answers = answers or sys.stdout.buffer
    sys.stdout = sys.stderr  # the answers' stream is the protocol's alone
    pickle.dump((0, None, None), answers)
    answers.flush()
    kept: dict[int, FootstepPlan] = {}
    while True:
        try:
            ident, session, request, lead_s, seen, keep = pickle.load(requests)
        except EOFError:
            return
        for gone in _let_go(kept, seen, keep):
            del kept[gone]
        try:
            answer, plan = _plan(_arrived(session, kept), request, lead_s)
            kept[ident], error = plan, None
        except Exception as exc:  # the caller's to handle: a refusal, or a failure
            answer, error = None, exc
        pickle.dump((ident, answer, error), answers)
        answers.flush()


class PlanningWorker:
    """One worker process, started at the first ``start`` and kept for the node's life (a new one
    when it died)."""

    def __init__(self, name_kept: bool = True) -> None:
        self._proc: subprocess.Popen | None = None
        # The worker's answers whose plans it holds (``serve``), as this side knows it: the walks
        # that came from them are named, not sent (``name_kept``; off, every walk is sent).
        self._instance, self._name_kept = next(_INSTANCES), name_kept
        self._held: set[int] = set()
        self._seen = 0  # the last answer read
        self._outbox: queue.Queue = queue.Queue()
        self._pending: dict[int, tuple[Future, TurningWalkPlanner | None, TurningWalkPlanner | None]] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.ready = threading.Event()
        self.sent_bytes = 0  # the size of the last request's pickle (a walk in transit: its present)

    def start(self) -> None:
        """Start the process now (an interpreter and the planner's imports: 1-2 s at the lowest
        priority), so that the first change does not wait for it."""
        if self._proc is not None and self._proc.poll() is None:
            return
        self.ready.clear()
        # Each process its own queue and its own plans awaited: the reader of one that died fails
        # only what was sent to it. A new one holds no plan.
        self._outbox, self._pending = queue.Queue(), {}
        with self._lock:
            self._held, self._seen = set(), 0
        proc = subprocess.Popen(
            [sys.executable, "-c", WORKER_COMMAND], stdin=subprocess.PIPE, stdout=subprocess.PIPE
        )
        self._proc = proc
        threading.Thread(target=self._write, args=(proc, self._outbox), daemon=True).start()
        threading.Thread(target=self._read, args=(proc, self._pending), daemon=True).start()

    def plan(
        self,
        session: WalkSession,
        base: TurningWalkPlanner | None,
        request: WalkRequest | CloseFeet | Halt,
        lead_s: float,
    ) -> Future:
        """Plan ``request`` (a walk, or the walk's feet closing) from ``session`` as it is now, its
        walk in progress given as ``base`` (a snapshot taken in the control cycle's thread): a
        Future of the PlannedWalk (or of the exception that refused it), whose walks are the
        caller's own."""
        self.start()
        sent = session.for_planning(base)
        future: Future = Future()
        ident = next(self._ids)
        with self._lock:
            # What the worker lets go at this request, this side forgets too (``_let_go``): all it
            # had answered (and this side had read) but the plans of the walks this side holds.
            walks = (base, session.planner, session.halted_walk)
            keep = frozenset(i for w in walks if w is not None and (i := self._kept(w.footsteps)) is not None)
            self._held.difference_update(_let_go(self._held, self._seen, keep))
            sent.planner, sent._resume = (_in_transit(w, self._kept) for w in (sent.planner, sent._resume))
            self._pending[ident] = (future, session.planner, session.halted_walk)
            seen = self._seen
        self._outbox.put((ident, sent, request, lead_s, seen, keep))
        return future

    def _kept(self, footsteps: FootstepPlan) -> int | None:
        """The answer of this worker whose plan ``footsteps`` is, while the worker holds it."""
        name = footsteps.kept_as
        if not self._name_kept or name is None or name[0] != self._instance or name[1] not in self._held:
            return None
        return name[1]

    def _write(self, proc: subprocess.Popen, outbox: queue.Queue) -> None:
        while (item := outbox.get()) is not None:
            try:
                data = pickle.dumps(item)
                self.sent_bytes = len(data)
                proc.stdin.write(data)
                proc.stdin.flush()
            except (BrokenPipeError, OSError, ValueError):
                return  # the worker is gone: _read fails what waits
        with contextlib.suppress(BrokenPipeError, OSError):
            proc.stdin.close()

    def _read(self, proc: subprocess.Popen, pending: dict) -> None:
        while True:
            try:
                ident, answer, error = pickle.load(proc.stdout)
            except (EOFError, OSError, pickle.UnpicklingError):
                break
            if ident == 0:
                self.ready.set()
                continue
            with self._lock:
                future, live, resume = pending.pop(ident)
                self._seen = ident
                if error is None:
                    self._held.add(ident)
            if error is not None:
                future.set_exception(error)
                continue
            try:  # the walk planned, made a planner again here (beside the control cycle)
                future.set_result(_received(answer, live, resume, (self._instance, ident)))
            except Exception as exc:  # the caller's to handle, as a refusal is
                future.set_exception(exc)
        with self._lock:  # the worker ended (closed, or killed): what waited for it is not coming
            left = list(pending.values())
            pending.clear()
        for future, _, _ in left:
            future.set_exception(RuntimeError(f"the planning worker ended (exit code {proc.wait()})"))

    def close(self) -> None:
        """End the worker now (it holds nothing but the plan in progress, which nobody waits for)."""
        if self._proc is not None:
            self._outbox.put(None)
            self._proc.kill()
            self._proc.wait()
            self._proc = None
