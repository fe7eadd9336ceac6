"""The planner's session without ROS: validation, mid-walk changes from the next step, faults."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import RequestError, StalePlanError
from irf_gait_ros.planning.azr import halfplanes, signed_distance_inside
from irf_gait_ros.planning.footsteps import plan_footsteps, replan_footsteps
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.session import DONE, FAULT, IDLE, WALKING, WalkSession, command_request
from irf_gait_ros.planning.twist import Twist, twist_request

CONFIG = load_config()
TURN = command_request(CONFIG, steps=4, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1)


# A turn the other way, of other steps: the change asked for mid-walk below.
CHANGE = command_request(CONFIG, steps=4, step_length=0.3, step_duration=0.6, radius=1.0, direction=1)


def _request(**gait) -> WalkRequest:
    return WalkRequest.from_defaults(CONFIG.gait, **gait)


def _walking(cycles: int) -> WalkSession:
    """A session ``cycles`` control cycles into an 8-step right turn (2 km/h, r 0.67 m)."""
    session = WalkSession(CONFIG)
    session.request(command_request(CONFIG, 8, 0.33, 0.6, 0.67, -1))
    for _ in range(cycles):
        session.cycle()
    return session


def _walk_until_cycles_before(sessions, changes_at_s: float, cycles: int) -> None:
    """Cycle ``sessions`` (in step) until ``cycles`` control cycles are left before ``changes_at_s``."""
    lead = sessions[0].planner
    while round((changes_at_s - lead.t) / lead.dt) > cycles:
        for session in sessions:
            session.cycle()


def test_replan_keeps_the_past_and_changes_from_the_next_step() -> None:
    old = plan_footsteps(_request(steps=8), CONFIG)
    new_gait = _request(steps=5, radius_m=1.06, direction="left", step_duration_s=0.8, step_length_m=0.25)
    t_now = 2.9  # during the fourth swing (lift 2.8, land 3.28)
    new = replan_footsteps(old, t_now, new_gait)
    started = [sw for sw in old.swings if sw.t_start <= t_now]
    kept = 2 + len(started)
    for a, b in zip(old.footholds[:kept], new.footholds[:kept], strict=True):
        assert (a.side, a.x, a.y, a.yaw) == (b.side, b.x, b.y, b.yaw)
    assert new.swings[len(started)].t_start == old.swings[len(started)].t_start  # no stop in between
    y_change = old.footholds[kept - 1].y_irf
    assert new.path.starts[-1] == pytest.approx(y_change) and new.path.kappas[-1] == pytest.approx(1 / 1.06)
    ys = [f.y_irf for f in new.footholds[kept:-1]]
    assert np.allclose(np.diff([y_change, *ys]), 0.25)
    # The IRF of the past is unchanged: the same point maps to the same world position.
    y = np.linspace(0, y_change, 20)
    assert np.allclose(old.path.to_world(0.05, y), new.path.to_world(0.05, y), atol=1e-12)


def test_session_walks_changes_and_finishes() -> None:
    session = WalkSession(CONFIG)
    assert session.state == IDLE
    assert "walking" in session.request(TURN)
    for _ in range(400):
        step = session.cycle()
    assert step.walking and session.state == WALKING
    com_before = step.com.copy()
    assert "changed" in session.request(command_request(CONFIG, 3, 0.25, 0.8, math.inf, 1))
    step = session.cycle()
    assert np.linalg.norm(step.com - com_before) < 0.01  # continuous across the change
    while session.state == WALKING:
        step = session.cycle()
    assert session.state == DONE
    assert session.steps_done == len(session.planner.footsteps.swings)


@pytest.mark.parametrize(
    ("command", "reason"),
    [
        ((4, 0.33, 0.6, math.nan, -1), "radius is NaN"),
        ((4, -0.1, 0.6, 0.67, -1), "step_length_m must be > 0.0 m"),
        ((4, 0.33, 0.6, 0.67, 0), "direction must be +1 (left) or -1 (right)"),
        ((4, 0.33, 0.6, 0.67, -1, "world" * 10), "model name is 50 characters long"),
        ((4, 0.33, 0.6, 0.67, -1, "bogus"), "unknown model 'bogus'"),
        ((4, 0.6, 0.25, 1.0, -1), "the support polygon cannot carry this speed"),
    ],
)
def test_refused_requests_change_nothing(command, reason) -> None:
    session = WalkSession(CONFIG)
    session.request(TURN)
    for _ in range(100):
        session.cycle()
    k = session.planner.k
    with pytest.raises(RequestError) as info:
        session.request(command_request(CONFIG, *command))
    assert reason in str(info.value)
    assert session.state == WALKING and session.planner.k == k  # the walk in progress goes on


def test_fault_stops_walking_and_recovery_needs_a_new_command() -> None:
    session = WalkSession(CONFIG)
    session.request(TURN)
    for _ in range(300):
        session.cycle()
    session.fault("com_state silent")
    assert session.state == FAULT and not session.cycle().walking
    with pytest.raises(RequestError, match="FAULT"):
        session.request(TURN)
    session.recover()
    assert session.state == IDLE
    session.request(TURN)
    assert session.state == WALKING


@pytest.mark.parametrize("t_halt", [1.25, 2.5])  # late in the first swing; early in the fourth
def test_halt_ends_at_a_double_support_and_the_next_walk_continues_from_the_feet(t_halt: float) -> None:
    session = WalkSession(CONFIG)
    session.request(command_request(CONFIG, 8, 0.33, 0.6, 0.67, -1))
    while session.planner.t < t_halt - 1e-9:
        session.cycle()
    started = sum(1 for sw in session.planner.footsteps.swings if sw.t_start <= session.planner.t + 1e-9)
    assert session.halt("test") and "stopping" in session.message
    fs = session.planner.footsteps
    # It stops at the first double support the COM can be stopped in: after the swing in progress,
    # or one more step when the COM is too fast to stop over the foot just landed.
    assert started <= len(fs.swings) <= started + 1 < 8
    while session.state == WALKING:
        step = session.cycle()
        A, b = halfplanes(fs.support_polygon(step.output.t))
        assert signed_distance_inside(A, b, step.output.zmp[None])[0] >= -1e-6  # the ZMP stays inside
        assert not step.message  # no MPC fallback
    assert session.state == DONE and session.feet_apart
    assert session.steps_done == len(fs.swings)
    last, partner = fs.footholds[-1], fs.footholds[-2]
    assert abs(last.y_irf - partner.y_irf) == pytest.approx(0.33)  # stopped one foot ahead
    soles = session.standing().soles
    assert np.allclose(soles[last.side][0][:2], [last.x, last.y]) and soles[last.side][1] == last.yaw
    # The next walk starts from those footholds: the rear foot swings first, no fallback.
    session.request(command_request(CONFIG, 3, 0.33, 0.6, 0.67, -1))
    resumed = session.planner.footsteps
    pose = [(f.side, f.x, f.y, f.yaw, f.t_start) for f in fs.footholds]
    assert [(f.side, f.x, f.y, f.yaw, f.t_start) for f in resumed.footholds[: len(pose)]] == pose
    assert resumed.swings[len(fs.swings)].side == partner.side
    while session.state == WALKING:
        assert not session.cycle().message
    assert session.state == DONE and session.steps_done == 3 and not session.feet_apart


def test_a_change_planned_beside_the_walk_takes_over_where_it_has_got_to() -> None:
    """``plan`` leaves the session as it is (the robot walks on meanwhile, 20 cycles here);
    ``adopt`` continues the change from the walk's present, with the footholds a change requested
    then would have, up to the change's first new lift-off; after it, the change is refused."""
    beside, at_once = _walking(420), _walking(420)  # in the fourth swing's single support
    planned = beside.plan(CHANGE)
    for _ in range(20):
        beside.cycle()
        at_once.cycle()
    assert beside.planner is planned.changes  # nothing taken yet
    assert beside.adopt(planned).startswith("changed") and at_once.request(CHANGE).startswith("changed")
    assert beside.planner.k == at_once.planner.k
    for a, b in zip(beside.planner.footsteps.footholds, at_once.planner.footsteps.footholds, strict=True):
        assert (a.side, a.x, a.y, a.yaw) == pytest.approx((b.side, b.x, b.y, b.yaw), abs=1e-12)
    (com_a, _), (com_b, _) = beside.planner.com_world(), at_once.planner.com_world()
    assert np.allclose(com_a, com_b, atol=1e-12)
    while beside.walking:
        assert not beside.cycle().message
    assert beside.state == DONE

    late = _walking(420)
    planned = late.plan(CHANGE)
    while late.planner.t + late.planner.dt <= planned.changes_at_s:
        late.cycle()
    with pytest.raises(StalePlanError, match="too late"):
        late.adopt(planned)
    assert late.state == WALKING and late.request(CHANGE).startswith("changed")


@pytest.mark.parametrize("cycles_in", [400, 475])
def test_a_change_taken_over_too_near_its_first_new_step_gives_way_to_the_walk_in_progress(
    cycles_in: int,
) -> None:
    """A change checked from the walk as it was when asked for, taken over only a few cycles
    before its first new lift-off (planned beside a loaded control cycle), has no MPC solution
    from where the walk is now (the COM is on its way to the old step). Its first cycle gives it
    up with the reason, and the walk in progress goes on as if it had never been asked for, to
    DONE; with more lead the same change is taken. As if: the change solved its first cycle on
    the walk's own QPs (``PlanModel.take_solvers``), whose next solve is warm-started from that
    refused one, so the walk goes on to within the QPs' tolerance (measured: 4e-5 m), not to the
    bit."""
    asked, never = _walking(cycles_in), _walking(cycles_in)
    planned = asked.plan(CHANGE)
    _walk_until_cycles_before((asked, never), planned.changes_at_s, 5)
    assert asked.adopt(planned).startswith("changed")
    asked.cycle()
    never.cycle()
    assert "cannot be carried from where the walk is now" in asked.refused_change
    assert asked.planner is not planned.planner and asked.state == WALKING
    assert asked.message.startswith("walking")
    while never.walking:
        a, b = asked.cycle(), never.cycle()
        assert np.allclose(a.com, b.com, atol=1e-4) and np.allclose(a.output.zmp, b.output.zmp, atol=1e-4)
    assert asked.state == DONE and asked.steps_done == never.steps_done == 8

    early = _walking(cycles_in)
    planned = early.plan(CHANGE)
    _walk_until_cycles_before((early,), planned.changes_at_s, 25)
    early.adopt(planned)
    early.cycle()
    assert not early.refused_change and early.planner is planned.planner


def test_a_halt_given_up_at_its_first_cycle_leaves_a_walk_that_a_stop_asked_again_halts() -> None:
    """A halt planned beside the cycle and taken over, then given up at its first cycle (no MPC
    solution from where the walk is now), gives the walk in progress back as it was, not halting:
    the stop asked again halts it (it walked all 8 steps and ended "stopped" when the given-up halt
    left the session marked as halting)."""
    from irf_gait_ros.errors import InfeasibleError
    from irf_gait_ros.planning.session import Halt

    session = _walking(400)
    planned = session.plan_halt(Halt("stop service"), session.planner.snapshot())
    assert planned is not None and session.adopt(planned).startswith("stopping")
    halted = session.planner

    def no_solution(periods: int = 1) -> None:
        raise InfeasibleError("lateral MPC: the QP has no solution (a test)")

    halted.cycle = no_solution  # the halted walk cannot be carried from here
    session.cycle()
    assert "cannot be carried" in session.refused_change and session.planner is not halted
    assert session.message.startswith("walking")
    assert session.plan_halt_needed()  # not halting: a stop must be planned again
    assert session.halt("stop service, again")
    while session.walking:
        session.cycle()
    assert session.state == DONE and session.message.startswith("stopped") and session.steps_done < 8


@pytest.mark.parametrize("lead_s", [0.1, 0.3, 0.7])
def test_a_change_with_a_lead_starts_at_the_first_lift_off_that_far_ahead(lead_s: float) -> None:
    """Planned beside the cycle with a lead (``plan(..., lead_s)``), a change keeps every step that
    lifts off within the lead as it was and changes from the first lift-off after it; taken over
    meanwhile, it walks to DONE."""
    session = _walking(390)
    old = session.planner.footsteps
    t_asked = session.planner.t
    planned = session.plan(CHANGE, session.planner.snapshot(), lead_s)
    first_new = next(sw.t_start for sw in old.swings if sw.t_start > t_asked + lead_s + 1e-9)
    assert planned.changes_at_s == pytest.approx(first_new)
    kept = [sw for sw in old.swings if sw.t_start <= t_asked + lead_s + 1e-9]
    for a, b in zip(kept, planned.footsteps.swings, strict=False):
        assert (a.side, a.t_start, a.t_end) == pytest.approx((b.side, b.t_start, b.t_end))
    n_kept = len(kept) + 2  # the two first footholds, then one per kept swing
    for a, b in zip(old.footholds[:n_kept], planned.footsteps.footholds[:n_kept], strict=True):
        assert (a.x, a.y, a.yaw) == pytest.approx((b.x, b.y, b.yaw), abs=1e-12)
    session.cycle()
    assert session.adopt(planned).startswith("changed")
    while session.walking:
        assert not session.cycle().message
    assert session.state == DONE and not session.refused_change


@pytest.mark.parametrize(
    ("first", "then"),
    [
        ((0.2, 0.0, 0.0), (0.0, 0.12, 0.0)),
        ((0.0, -0.1, 0.0), (-0.15, 0.0, 0.1)),
        ((0.25, 0.0, 0.3), (0.0, 0.0, -0.4)),
    ],
)
def test_a_walk_of_another_kind_takes_over_as_the_feet_close_without_a_stop(first, then) -> None:
    session = WalkSession(CONFIG)
    session.request(twist_request(Twist(*first), CONFIG, 10))
    for _ in range(700):
        session.cycle()
    before = session.planner
    message = session.request(twist_request(Twist(*then), CONFIG, 6))
    assert message.startswith("stopping to change the kind of walk")
    assert session.queued is not None and session.planner is not before  # the closing step, planned
    yaws, coms, states = [], [], []
    while session.walking:
        cycle = session.cycle()
        yaws.append(cycle.yaw)
        coms.append(cycle.com[:2])
        states.append(session.state)
    assert "changed without stopping" in session.message or session.state == DONE
    assert session.queued is None and session.steps_done >= 6
    # The setpoints go on without a jump where the new walk takes over (its own frame, its own clock).
    coms, yaws = np.array(coms), np.unwrap(yaws)
    assert np.max(np.linalg.norm(np.diff(coms, axis=0), axis=1)) < 0.01
    assert np.max(np.abs(np.diff(yaws))) < 0.01
    assert states.count(DONE) <= 1 and DONE not in states[:-1]  # no stop in between


@pytest.mark.parametrize(
    ("first", "then"),
    [
        ((0.3, 0.0, 0.0), (0.0, 0.1, 0.0)),  # forward, then sideways
        ((0.2, 0.0, 0.0), (-0.15, 0.0, 0.0)),  # a reversal
        ((0.0, 0.15, 0.0), (-0.15, 0.0, 0.0)),  # the square's corner
        ((-0.15, 0.0, 0.0), (0.0, -0.1, 0.0)),  # backward, then sideways
    ],
)
def test_a_walk_of_another_kind_takes_over_at_the_next_landing_where_it_is_carried(first, then) -> None:
    """A change of walk angle or a reversal, asked at ten moments of a step: the
    new walk takes over at the landing of the swing under way (one foot ahead of the other, or
    sideways beside it), not a closing step later, where its first moments are carried there; where
    not, at the closed feet. Either way without a stop, and the setpoints go on without a jump.
    Measured (docs/results.md): forward to sideways asked in the first third of a swing closes the
    feet first (half the moments of single support). Into or out of a turn in place the walk closes
    its feet first (``_with_early_handover``)."""
    at_landing, single_support = 0, 0
    for cycles in range(450, 750, 30):
        session = WalkSession(CONFIG)
        session.request(twist_request(Twist(*first), CONFIG, 10))
        for _ in range(cycles):
            session.cycle()
        live = session.planner
        swing = next(sw for sw in live.footsteps.swings if sw.t_end > live.t + live.dt + 1e-9)
        session.request(twist_request(Twist(*then), CONFIG, 6))
        closing = session.planner
        assert session.queued is not None
        coms = []
        while session.planner is closing and session.walking:
            coms.append(session.cycle().com[:2])
        assert session.queued is None and "changed without stopping" in session.message, session.message
        if swing.t_start > live.t:
            continue  # asked in a double support: the next landing is the closing step's
        single_support += 1
        if closing.t == pytest.approx(swing.t_end, abs=1e-9):  # at the landing under way
            at_landing += 1
            assert closing.t < closing.footsteps.swings[-1].t_end - 0.1  # before the closing step's end
        if cycles == 570:
            while session.walking:
                coms.append(session.cycle().com[:2])
            assert np.max(np.linalg.norm(np.diff(np.array(coms), axis=0), axis=1)) < 0.01
            assert session.state == DONE
    assert single_support >= 7 and at_landing >= single_support / 2, (at_landing, single_support)


def test_a_velocity_commands_walk_from_rest_lifts_its_first_foot_sooner() -> None:
    """From rest, a velocity command's walk lifts its first foot after ``gait.twist_start_duration_s``
    (a robot driven by cmd_vel follows within a step), the paper's walks after
    ``gait.start_duration_s``; both are planned from the moment they are asked."""
    gait = CONFIG.gait
    assert gait.twist_start_duration_s < gait.start_duration_s
    for request, start in (
        (twist_request(Twist(0.2, 0.0, 0.0), CONFIG, 4), gait.twist_start_duration_s),
        (twist_request(Twist(0.0, 0.1, 0.0), CONFIG, 4), gait.twist_start_duration_s),
        (twist_request(Twist(0.0, 0.0, 0.4), CONFIG, 4), gait.twist_start_duration_s),
        (WalkRequest.from_defaults(gait, steps=4), gait.start_duration_s),
    ):
        session = WalkSession(CONFIG)
        session.request(request)
        first = min(sw.t_start for sw in session.planner.footsteps.swings)
        assert first == pytest.approx(start, abs=CONFIG.mpc.control_period_s)
        lifted = None
        for k in range(int(1.5 / CONFIG.mpc.control_period_s)):
            out = session.cycle().output
            if lifted is None and out is not None and out.support != 0:
                lifted = k * CONFIG.mpc.control_period_s
        assert lifted == pytest.approx(start, abs=2 * CONFIG.mpc.control_period_s), (request, lifted)
