"""A change of the walk planned in the worker process (``planning/worker.py``): the same walk as
planned in the caller's process, mapped back to the caller's own walk (so that a walk that changed
meanwhile still refuses it), refusals carried whole, and a worker that died replaced."""

import pickle

import numpy as np
import pytest

from irf_gait_ros.config import MODEL_NAMES, load_config
from irf_gait_ros.errors import RequestError, StalePlanError
from irf_gait_ros.planning.footsteps import rows_read_from
from irf_gait_ros.planning.planner import PlannerInTransit, TurningWalkPlanner
from irf_gait_ros.planning.session import DONE, CloseFeet, Halt, WalkSession, command_request
from irf_gait_ros.planning.twist import Twist, twist_request
from irf_gait_ros.planning.worker import PlanningWorker

CONFIG = load_config()
# Walks of other radii, directions and models than the nodes' tests use, changed mid-step.
WALK = command_request(CONFIG, 8, 0.3, 0.6, 1.2, 1, "irf_full")
CHANGE = command_request(CONFIG, 5, 0.25, 0.7, 0.8, -1, "irf_full")
OTHER_KIND = command_request(CONFIG, 4, 0.3, 0.6, 1.0, 1, "lip")  # another model: closes the feet first


def _walking(cycles: int, walk=WALK) -> WalkSession:
    """A session ``cycles`` control cycles into ``walk``."""
    session = WalkSession(CONFIG)
    session.request(walk)
    for _ in range(cycles):
        session.cycle()
    return session


@pytest.fixture(scope="module")
def worker():
    planning = PlanningWorker()
    planning.start()
    yield planning
    planning.close()


@pytest.mark.parametrize("change", [CHANGE, OTHER_KIND])
def test_a_change_planned_in_the_worker_walks_as_one_planned_here(worker: PlanningWorker, change) -> None:
    """Planned in the worker from a snapshot, the change is adopted by the caller's session (its walk
    in progress is the caller's own object again) and walks, cycle by cycle, as the same change
    planned in the caller's process; both end DONE."""
    here, there = _walking(333), _walking(333)
    planned_here = here.plan(change, here.planner.snapshot(), 0.3)
    planned_there = worker.plan(there, there.planner.snapshot(), change, 0.3).result(timeout=60)
    assert planned_there.changes is there.planner
    assert planned_there.changes_at_s == planned_here.changes_at_s
    assert there.adopt(planned_there) == here.adopt(planned_here)
    cycles = 0
    while here.walking or there.walking:
        a, b = here.cycle(), there.cycle()
        assert np.allclose(a.com, b.com, rtol=0.0, atol=1e-9) and a.walking == b.walking
        if a.output is not None:
            assert np.allclose(a.output.zmp, b.output.zmp, rtol=0.0, atol=1e-9)
        cycles += 1
    assert here.state == there.state == DONE and here.steps_done == there.steps_done and cycles > 500


def test_a_walk_that_went_on_meanwhile_refuses_a_change_planned_from_its_past(worker: PlanningWorker) -> None:
    """The answer names the walk it was planned from: a walk replaced since refuses it as stale."""
    session = _walking(200)
    planned = worker.plan(session, session.planner.snapshot(), CHANGE, 0.3).result(timeout=60)
    session.request(command_request(CONFIG, 6, 0.3, 0.6, 0.9, -1))  # another walk replaced it
    with pytest.raises(StalePlanError):
        session.adopt(planned)


def test_a_refusal_comes_back_whole_and_the_worker_plans_on(worker: PlanningWorker) -> None:
    """A path mid-walk is refused in the worker as it is here (RequestError, the same reason); the
    worker then plans the next change."""
    session = _walking(200)
    path = command_request(CONFIG, 10, 0.3, 0.6, 0.0, 1).along([(0.0, 0.0), (1.0, 0.0), (2.0, 0.5)])
    with pytest.raises(RequestError) as here:
        session.plan(path, session.planner.snapshot(), 0.3)
    with pytest.raises(RequestError) as there:
        worker.plan(session, session.planner.snapshot(), path, 0.3).result(timeout=60)
    assert str(there.value) == str(here.value)
    assert (
        worker.plan(session, session.planner.snapshot(), CHANGE, 0.3).result(timeout=60).changes
        is session.planner
    )


def test_a_killed_worker_fails_what_waited_and_a_new_one_plans_the_next() -> None:
    planning = PlanningWorker()
    try:
        planning.start()
        assert planning.ready.wait(60)
        session = _walking(200)
        waiting = planning.plan(session, session.planner.snapshot(), CHANGE, 0.3)
        planning._proc.kill()
        with pytest.raises(RuntimeError, match="the planning worker ended"):
            waiting.result(timeout=60)
        again = planning.plan(session, session.planner.snapshot(), CHANGE, 0.3).result(timeout=60)
        assert again.changes is session.planner
    finally:
        planning.close()


def test_a_planner_carried_to_another_process_walks_on_as_the_original() -> None:
    """Pickled (its MPC's solvers rebuilt, not copied: a copied proxsuite QP crashed at its first
    solve), a walk in progress cycles on as the original does, to 1e-6 m (its first solve is not
    warm-started)."""
    session = _walking(250)
    original: TurningWalkPlanner = session.planner
    twin = pickle.loads(pickle.dumps(original.snapshot()))
    worst = 0.0
    for _ in range(300):
        a, b = original.cycle(), twin.cycle()
        worst = max(worst, np.abs(a.zmp - b.zmp).max(), np.abs(a.com - b.com).max())
    assert worst < 1e-6  # the QP's tolerance is 1e-7: a cold start lands elsewhere within it


@pytest.mark.parametrize(
    ("walk", "turned"),
    [
        (WALK, None),
        (command_request(CONFIG, 12, 0.25, 0.7, 0.9, -1, "lip"), None),
        ("in_place", -0.9),
        ("in_place then arc", -0.9),
    ],
)
def test_the_feet_closed_in_the_worker_walk_as_closed_here(worker: PlanningWorker, walk, turned) -> None:
    """A still velocity command's closing walk (``CloseFeet``), planned in the worker, is the one
    ``close_feet`` plans and takes in the caller's process: the same message, the same walk, cycle
    by cycle; a turn in place closes toward the yaw asked."""
    then = None
    if walk in ("in_place", "in_place then arc"):
        from irf_gait_ros.planning.twist import Twist, twist_request

        if walk == "in_place then arc":  # the walk of another kind starts where the feet close
            then = twist_request(Twist(0.25, 0.0, 0.2), CONFIG, 6, "irf")
        walk = twist_request(Twist(0.0, 0.0, -0.4), CONFIG, 12, "irf")
    here, there = _walking(400, walk), _walking(400, walk)
    close = CloseFeet("cmd_vel is zero", turned, then)
    assert here.close_feet(close.reason, then=then, turned_rad=turned)
    planned = worker.plan(there, there.planner.snapshot(), close, there.planner.dt).result(timeout=60)
    assert planned.changes is there.planner and planned.closing == close.reason
    assert there.adopt(planned) == here.message and here.message.startswith("closing the feet")
    while here.walking or there.walking:
        a, b = here.cycle(), there.cycle()
        assert np.allclose(a.com, b.com, rtol=0.0, atol=1e-9) and a.walking == b.walking
    assert here.state == there.state == DONE and here.steps_done == there.steps_done
    if then is not None:  # the arc was walked after the feet closed, its steps after the turn's
        assert (
            here.planner.footsteps.request.radius_m == then.radius_m
            and not here.planner.footsteps.request.in_place
        )
        assert here.steps_done > then.steps
        return
    assert here.steps_done < walk.steps
    if turned is not None:
        left, right = here.standing().soles["left"][1], here.standing().soles["right"][1]
        assert left == pytest.approx(right, abs=1e-9)  # side by side
        # toward the yaw asked, as far as its two closing steps reach (2 turns of the hip yaw)
        assert turned <= left < 0.0 and left - turned <= 2 * abs(walk.turn_in_place_rad) + 1e-9


@pytest.mark.parametrize("cycles", [150, 333, 520])
def test_a_halt_planned_in_the_worker_walks_as_one_halted_here(worker: PlanningWorker, cycles: int) -> None:
    """The stop service's halt (``Halt``), planned in the worker at several moments of a step,
    walks cycle by cycle as ``halt`` here, with the same message, and ends DONE with fewer steps."""
    here, there = _walking(cycles), _walking(cycles)
    assert here.halt("stop service") and there.plan_halt_needed()
    planned = worker.plan(there, there.planner.snapshot(), Halt("stop service"), 0.0).result(timeout=60)
    assert planned.changes is there.planner and planned.halting == "stop service"
    assert there.adopt(planned) == here.message and here.message.startswith("stopping (stop service)")
    assert not there.plan_halt_needed()  # halting already
    assert there.planner.footsteps.footholds == here.planner.footsteps.footholds
    assert there.planner.footsteps.swings == here.planner.footsteps.swings
    # The same walk to the QP's tolerance: here the halted walk's QP is warm from its feasibility
    # check, carried back from the worker it starts cold (``mpc._without_qp``).
    while here.walking or there.walking:
        a, b = here.cycle(), there.cycle()
        assert np.allclose(a.com, b.com, rtol=0.0, atol=1e-5) and a.walking == b.walking
    assert here.state == there.state == DONE and here.steps_done == there.steps_done < WALK.steps


WORKER_OF_A_REAL_TIME_CALLER = """
import os, sys
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(5))
except PermissionError:
    print("no SCHED_FIFO"); sys.exit(0)
from irf_gait_ros.planning.worker import PlanningWorker
worker = PlanningWorker()
worker.start()
worker.ready.wait(60.0)
pid = worker._proc.pid
print(os.sched_getscheduler(pid) == os.SCHED_OTHER, os.getpriority(os.PRIO_PROCESS, pid))
worker.close()
"""


def test_the_worker_of_a_real_time_caller_plans_on_the_normal_scheduler_at_nice_19() -> None:
    """Started from a SCHED_FIFO thread (a real-time node's spin), the worker would inherit its
    priority and take the core from the cycle it must leave alone."""
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", WORKER_OF_A_REAL_TIME_CALLER], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    if "no SCHED_FIFO" in out.stdout:
        pytest.skip("this user may not use SCHED_FIFO")
    assert out.stdout.split() == ["True", "19"], out.stdout


def test_a_cmd_vel_walk_changed_every_step_in_the_worker_walks_as_here_and_sends_its_present_only(
    worker: PlanningWorker,
) -> None:
    """A velocity command changed at every step for 24 steps, each change planned in the worker
    from a snapshot (as the planner node does) and the same changes planned here: the walks agree
    to the QP's tolerance, and what goes to the worker per change is the walk's footholds and state,
    not its timeline (a change makes its own from the walk's present on)."""
    commands = [Twist(0.3, 0.0, 0.2), Twist(0.25, 0.0, -0.1), Twist(0.3, 0.0, 0.0)]
    here, there = WalkSession(CONFIG), WalkSession(CONFIG)
    for session in (here, there):
        session.request(twist_request(commands[0], CONFIG, 4))
    sizes, worst = [], 0.0
    for step in range(24):
        for _ in range(150):
            a, b = here.cycle(), there.cycle()
            worst = max(worst, float(np.abs(a.com - b.com).max()))
        change = twist_request(commands[(step + 1) % len(commands)], CONFIG, 4)
        planned_here = here.plan(change, here.planner.snapshot(), 0.004)
        planned_there = worker.plan(there, there.planner.snapshot(), change, 0.004).result(timeout=60)
        sizes.append(worker.sent_bytes)
        assert there.adopt(planned_there) == here.adopt(planned_here)
    assert worst < 1e-6, worst
    assert len(there.planner.footsteps.footholds) > 24
    # Per step walked, a foothold and a swing more (some 0.7 kB), not the timeline's 150 rows (30 kB).
    assert (sizes[-1] - sizes[4]) / (len(sizes) - 5) < 1000, sizes
    assert there.planner.footsteps._rows_from > 0 and here.planner.footsteps._rows_from == 0


def test_a_change_from_the_worker_makes_nothing_of_the_walks_past_in_the_caller(
    worker: PlanningWorker,
) -> None:
    """What the caller makes of an answer (its planner, its first cycle) is what the rows from its
    present on need, not the walk's age: the tail integrals come with the plan (Eq 7's shift over
    the whole timeline is not made), the footholds' shifts are made at a first move only, the
    swings' ends are those of the walk changed plus the new ones, and the rows before the present
    are zeros the caller never wrote (``timeline_zeros``)."""
    session = WalkSession(CONFIG)
    session.request(twist_request(Twist(0.3, 0.0, 0.2), CONFIG, 4))
    for step in range(8):
        for _ in range(150):
            session.cycle()
        change = twist_request(Twist(0.25 + 0.05 * (step % 2), 0.0, 0.15), CONFIG, 4)
        session.adopt(worker.plan(session, session.planner.snapshot(), change, 0.004).result(timeout=60))
        impl, fs = session.planner.impl, session.planner.footsteps
        assert "shift_ref" not in vars(impl)
        assert not {"_key_t", "_swing_in", "_swing_out"} & set(vars(impl.shifts))
        session.cycle()
        assert fs._swing_ends == sorted(sw.t_end for sw in fs.swings)
        first = fs._rows_from  # 0 while the walk is younger than what planning reads before it
        assert not fs.zmp_ref[:first].any() and not impl._timeline[:first].any()
        assert np.array_equal(impl._timeline[first:, :2], fs.zmp_ref[first:])
    assert session.planner.footsteps._rows_from > 0


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_every_model_walks_on_after_a_trip_in_transit_as_after_one_whole(model: str) -> None:
    """A walk of each model carried as ``PlannerInTransit`` (its plan from its present's reach on,
    its model made again) walks on as the same walk pickled whole does (both start their QPs cold:
    the ``world`` model's coupled QP then lands 1e-4 m from the warm original, the others within 1e-6)."""
    session = _walking(250, command_request(CONFIG, 8, 0.3, 0.6, 1.2, 1, model))
    original: TurningWalkPlanner = session.planner
    rows = rows_read_from(CONFIG, original.k)
    sent = PlannerInTransit.of(original, original.footsteps.in_transit(rows))
    twin = pickle.loads(pickle.dumps(sent)).restore()
    whole = pickle.loads(pickle.dumps(original.snapshot()))
    assert twin.footsteps._rows_from == rows and twin.k == whole.k == original.k
    worst = 0.0
    for _ in range(300):
        a, b = whole.cycle(), twin.cycle()
        worst = max(worst, np.abs(a.zmp - b.zmp).max(), np.abs(a.com - b.com).max())
    assert worst < 1e-9, worst


def test_a_walk_that_came_from_the_worker_is_named_not_sent_and_plans_the_same_changes() -> None:
    """A walk the worker answered is named to it at its next change (it keeps the plans it
    answered, and lets go those the caller no longer holds): the changes and the walks are the
    same to the bit as with every walk sent whole, and a request weighs a few kB, not the walk's
    footholds since its start. Velocity commands of every kind (arcs, backward, sideways, a turn in
    place, a stop), changed at several phases of a step, and a halt among them."""
    commands = [
        Twist(0.3, 0.0, 0.2),
        Twist(0.25, 0.0, -0.15),
        Twist(0.3, 0.0, 0.0),
        Twist(0.2, 0.05, -0.2),
        Twist(0.28, 0.0, 0.1),
    ]
    workers = PlanningWorker(), PlanningWorker(name_kept=False)
    sessions = WalkSession(CONFIG), WalkSession(CONFIG)
    try:
        for session in sessions:
            session.request(twist_request(commands[0], CONFIG, 4))
        sizes: list[tuple[int, int]] = []
        for step in range(20):
            for _ in range(110 + 17 * (step % 3)):  # changes at several phases of the step
                a, b = (s.cycle() for s in sessions)
                assert np.array_equal(a.com, b.com) and a.walking == b.walking
            needed = [s.plan_halt_needed() for s in sessions]
            assert needed[0] == needed[1]
            halting = step >= 12 and needed[0]  # not while a walk closes its feet anyway
            if halting:
                request = Halt("stop service")
            else:
                request = twist_request(commands[(step + 1) % len(commands)], CONFIG, 4)
            planned = [
                w.plan(s, s.planner.snapshot(), request, 0.004).result(timeout=60)
                for w, s in zip(workers, sessions, strict=True)
            ]
            # A walk that came from the worker is named; one made here (the first, and a walk of
            # another kind taken over at a landing, built in the cycle) is sent.
            if sessions[0].planner.footsteps.kept_as is not None:
                sizes.append((workers[0].sent_bytes, workers[1].sent_bytes))
            assert sessions[0].adopt(planned[0]) == sessions[1].adopt(planned[1])
            assert sessions[0].planner.footsteps.footholds == sessions[1].planner.footsteps.footholds
            if halting:
                break
        else:
            raise AssertionError("no step to halt at")
        while any(s.walking for s in sessions):
            a, b = (s.cycle() for s in sessions)
            assert np.array_equal(a.com, b.com) and a.walking == b.walking
        assert sessions[0].state == sessions[1].state == DONE
        assert sessions[0].steps_done == sessions[1].steps_done
    finally:
        for w in workers:
            w.close()
    # Named, a request is the walk's state and its plan's name; sent whole, its footholds and
    # swings too (not its boxes and splines, which the worker's answers leave where they are made).
    named, whole = zip(*sizes, strict=True)
    assert len(named) >= 8 and max(named) < 4000 and max(named) < min(whole), sizes
