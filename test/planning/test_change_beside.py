"""A change of the walk planned beside the control cycle (``planning/change_beside.py``): asked while
the walk goes on, taken over at a cycle, one at a time, given up when it cannot come in time or its
walk ended, and planned again (twice at most) when it came too late for its step; and a walk from
the standstill, planned there too."""

import copy
import os
import signal
import time
from contextlib import contextmanager

import numpy as np
import pytest
from test_worker import _walking

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.change_beside import ChangeBeside
from irf_gait_ros.planning.session import DONE, CloseFeet, WalkSession, command_request

CONFIG = load_config()
# Other radii, directions and models than the nodes' tests walk.
WALK = command_request(CONFIG, 8, 0.3, 0.6, 0.9, -1, "irf")
CHANGE = command_request(CONFIG, 5, 0.28, 0.65, 1.4, 1, "irf")


def _until_ready(change: ChangeBeside, timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while not change.ready and time.monotonic() < end:
        time.sleep(0.01)
    assert change.ready


@contextmanager
def _worker_stopped(change: ChangeBeside):
    """The worker process held (SIGSTOP), as on a machine with no CPU to spare for it."""
    change.worker.ready.wait(60.0)
    pid = change.worker._proc.pid
    os.kill(pid, signal.SIGSTOP)
    try:
        yield
    finally:
        os.kill(pid, signal.SIGCONT)


@pytest.fixture
def session_and_change():
    session = _walking(260, WALK)
    change = ChangeBeside(session, lead_s=0.3)
    yield session, change
    change.close()


def test_a_change_is_taken_over_at_a_cycle_and_the_walk_ends_done(session_and_change) -> None:
    session, change = session_and_change
    assert change.ask(CHANGE, quiet=False, now_s=0.0)
    assert change.pending and not change.ask(CHANGE, quiet=False, now_s=0.0)  # one at a time
    _until_ready(change)
    assert not change.pending
    taken = change.take()
    assert taken is not None and taken.message and not taken.refusal, taken
    assert change.take() is None  # taken once
    while session.walking:
        session.cycle()
    assert session.state == DONE


def test_a_change_too_late_for_its_step_is_refused_as_retriable_and_planned_again(session_and_change) -> None:
    """The walk went on past the step the change was planned for: refused as stale, which may be
    planned again from now, twice; the third time it is not."""
    session, change = session_and_change
    assert change.ask(CHANGE, quiet=True, now_s=0.0)
    _until_ready(change)
    for _ in range(int(0.8 / session.planner.dt)):  # past the lift-off it was planned for
        session.cycle()
    taken = change.take()
    assert taken is not None and taken.refusal and taken.retriable, taken
    assert change.retry(now_s=1.0) and change.pending and change.quiet
    _until_ready(change)
    assert change.take().message  # planned from now, it takes


def test_a_change_pending_too_long_or_past_its_walk_is_given_up(session_and_change) -> None:
    session, change = session_and_change
    with _worker_stopped(change):
        assert change.ask(CHANGE, quiet=False, now_s=10.0)
        assert change.overdue(now_s=10.0 + change.timeout_s) == ""  # not yet
        reason = change.overdue(now_s=10.0 + change.timeout_s + 0.01)
        assert "could not be planned within" in reason and not change.pending
    time.sleep(2.0)  # the worker answers the change given up: its answer is dropped
    assert not change.ready
    with _worker_stopped(change):
        assert change.ask(CHANGE, quiet=False, now_s=20.0)
        session.halt("test")
        while session.walking:
            session.cycle()
        assert change.overdue(now_s=20.0) == "the walk ended before the change was planned"


def test_retries_stop_when_the_walk_ended(session_and_change) -> None:
    session, change = session_and_change
    assert change.ask(CHANGE, quiet=False, now_s=0.0)
    _until_ready(change)
    change.take()
    session.halt("test")
    while session.walking:
        session.cycle()
    assert change.retry(now_s=1.0) is False


def test_a_stop_supersedes_a_change_being_planned_and_closes_the_feet(session_and_change) -> None:
    """A still command while a change is being planned: the change is dropped (its answer, when it
    comes, is not taken) and the closing walk, planned beside the cycle too, is taken over."""
    session, change = session_and_change
    steps_planned = len(session.planner.footsteps.swings)
    with _worker_stopped(change):
        assert change.ask(CHANGE, quiet=False, now_s=0.0)
        change.drop()
        assert not change.pending and not change.ready
        assert change.ask(CloseFeet("cmd_vel is zero"), quiet=False, now_s=0.0)
    _until_ready(change)
    taken = change.take()
    assert taken is not None and not taken.refusal, taken
    assert taken.message.startswith("closing the feet (cmd_vel is zero)"), taken.message
    assert change.take() is None  # the dropped change's answer was not kept
    while session.walking:
        session.cycle()
    assert session.state == DONE and len(session.planner.footsteps.swings) < steps_planned


@pytest.mark.parametrize("after_a_walk", [False, True])
def test_a_walk_from_the_standstill_is_planned_beside_and_walks_as_one_planned_in_the_cycle(
    after_a_walk,
) -> None:
    """From standing (at the start, or after a walk that ended DONE): the walk taken over from the
    worker has the footholds of the one ``WalkSession.request`` plans in the cycle, and walks DONE."""
    session = WalkSession(CONFIG)
    if after_a_walk:
        session.request(CHANGE)
        while session.walking:
            session.cycle()
    here = copy.deepcopy(session)
    here.request(WALK)
    change = ChangeBeside(session, lead_s=0.3)
    try:
        assert change.ask(WALK, quiet=False, now_s=0.0) and change.starting
        while change.pending:  # standing meanwhile, as the robot is
            assert session.cycle().walking is False
            assert change.overdue(now_s=1.0) == ""  # no walk to end: it is waited for
            time.sleep(0.005)
        taken = change.take()
        assert taken is not None and not taken.refusal and taken.message.startswith("walking"), taken
        planned = [(f.x, f.y, f.yaw, f.t_start) for f in session.planner.footsteps.footholds]
        expected = [(f.x, f.y, f.yaw, f.t_start) for f in here.planner.footsteps.footholds]
        np.testing.assert_allclose(planned, expected, atol=1e-12)
        while session.walking:
            session.cycle()
        assert session.state == DONE
    finally:
        change.close()


def test_a_walk_from_the_standstill_pending_too_long_or_overtaken_is_given_up() -> None:
    session = WalkSession(CONFIG)
    change = ChangeBeside(session, lead_s=0.3)
    try:
        with _worker_stopped(change):
            assert change.ask(WALK, quiet=False, now_s=10.0)
            assert change.start_timeout_s > change.timeout_s  # the robot stands meanwhile
            assert change.overdue(now_s=10.0 + change.start_timeout_s) == ""
            late = change.overdue(now_s=10.0 + change.start_timeout_s + 0.01)
            assert "the walk could not be planned within" in late
            assert change.ask(WALK, quiet=False, now_s=20.0)
            session.request(CHANGE)  # another walk started meanwhile (in the cycle)
            assert change.overdue(now_s=20.0) == "another walk started before this one was planned"
    finally:
        change.close()
