"""The reading guard: each kind of bad reading is dropped with its reason and counted, good ones
pass untouched, and the robot's time follows the stream (a burst off it is dropped; a restarted
robot's whole cycles are taken after a short run)."""

import math

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.estimation.reading_guard import (
    FAR_IN_TIME,
    MALFORMED,
    NOT_FINITE,
    ON_TIME,
    OUT_OF_ORDER,
    OUT_OF_RANGE,
    RESENT,
    ReadingGuard,
)
from irf_gait_ros.robot.description import actuated_joint_names
from irf_gait_ros.robot.interface import ImuReading

CONFIG = load_config()
NAMES = actuated_joint_names()
EST = CONFIG.estimation


def _guard() -> ReadingGuard:
    return ReadingGuard(CONFIG, NAMES)


def test_good_joint_states_pass_in_any_order_and_bad_ones_are_dropped() -> None:
    guard, n = _guard(), len(NAMES)
    q, v, e = np.linspace(-0.1, 0.1, n), np.full(n, 0.5), np.full(n, 2.0)
    order = np.random.default_rng(3).permutation(n)
    got = guard.joints([NAMES[i] for i in order], q[order], v[order], e[order])
    assert all(np.array_equal(a, b) for a, b in zip(got, (q, v, e), strict=True))
    assert np.array_equal(guard.joints(NAMES, q, [], [])[1], np.zeros(n))  # rates and efforts optional
    nan_q = q.copy()
    nan_q[4] = math.nan
    far = q.copy()
    far[2] = 3 * math.pi  # far past any joint's stop
    cases = {
        NOT_FINITE: [(NAMES, nan_q, v, e), (NAMES, q, np.full(n, math.inf), e)],
        OUT_OF_RANGE: [(NAMES, far, v, e)],
        MALFORMED: [
            (NAMES[:-1], q[:-1], v[:-1], e[:-1]),  # a joint missing
            ([*NAMES[:-1], "tail"], q, v, e),  # a joint the robot does not have
            ([*NAMES[:-1], NAMES[0]], q, v, e),  # one named twice
            (NAMES, q[:-2], v, e),  # lengths differ
            (NAMES, q, v[:3], e),
        ],
    }
    for reason, bad in cases.items():
        for args in bad:
            assert guard.joints(*args) == reason
        assert guard.dropped[reason] == len(bad)


def test_imu_and_wrench_past_their_sensors_range_are_dropped() -> None:
    guard = _guard()
    upright = ImuReading(np.eye(3), np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.0, 9.81]))
    assert guard.imu((0.0, 0.0, 0.0, 1.0), upright) == ""
    spin = ImuReading(
        np.eye(3), np.array([0.0, 0.0, EST.gyro_range_radps * 1.5]), upright.linear_acceleration
    )
    shock = ImuReading(np.eye(3), upright.angular_velocity, np.array([EST.accel_range_mps2 * 2, 0.0, 0.0]))
    assert guard.imu((0.0, 0.0, 0.0, 1.0), spin) == OUT_OF_RANGE
    assert guard.imu((0.0, 0.0, 0.0, 1.0), shock) == OUT_OF_RANGE
    assert guard.imu((0.0, 0.0, 0.0, 7.0), upright) == OUT_OF_RANGE  # not an attitude
    assert guard.imu((0.0, 0.0, 0.0, 1.0), None) == NOT_FINITE
    standing = np.array([3.0, -2.0, 245.0, 0.4, -1.1, 0.02])
    assert guard.wrench(standing) == ""
    for bad, reason in [
        (standing * [1, 1, 20, 1, 1, 1], OUT_OF_RANGE),  # 4.9 kN on one foot of a 50 kg robot
        (standing * [1, 1, 1, 1000, 1, 1], OUT_OF_RANGE),
        (standing * [1, 1, 1, 1, math.nan, 1], NOT_FINITE),
    ]:
        assert guard.wrench(bad) == reason
    assert guard.dropped[OUT_OF_RANGE] == 5 and guard.dropped[NOT_FINITE] == 2


@pytest.mark.parametrize("start_s", [0.0, 1234.5678])
def test_the_robot_time_drops_stamps_out_of_order_or_far_and_follows_a_restart(start_s: float) -> None:
    guard, dt = _guard(), CONFIG.mpc.control_period_s
    assert guard.time_of(start_s, 0.0) == ON_TIME  # the first reading sets the robot's time
    guard.estimated(start_s, 0.0)
    t = start_s
    for k in range(1, 200):
        t = start_s + k * dt
        assert guard.time_of(t, k * dt) == ON_TIME
        guard.estimated(t, k * dt)
        if k % 20 == 0:  # a burst now and then: old stamps, a wall clock, the epoch
            assert guard.time_of(t, k * dt) == RESENT
            assert guard.time_of(t - 3 * dt, k * dt) == OUT_OF_ORDER
            assert guard.time_of(t + EST.max_reading_gap_s + 1.0, k * dt) == FAR_IN_TIME
            assert guard.time_of(1.8e9, k * dt) == FAR_IN_TIME
            # A few whole cycles off the robot's time, between two of its own: still dropped.
            assert not any(
                guard.complete_off_time(1.8e9 + j * dt, k * dt) for j in range(EST.restart_after_cycles - 1)
            )
    wall = 199 * dt
    assert guard.time_of(t + 5 * dt, wall) == ON_TIME  # a robot loop that caught up on missed periods
    # This process was held up 3 s (planning a long walk): the robot's time moved on as much.
    assert guard.time_of(t + 3.0, wall + 3.0) == ON_TIME
    assert guard.time_of(t + 3.0 + EST.max_reading_gap_s + 0.1, wall + 3.0) == FAR_IN_TIME
    assert guard.dropped[OUT_OF_ORDER] == 9 and guard.dropped[FAR_IN_TIME] == 18 + 1
    # The robot restarts at 0: its whole cycles come in line with each other, none on the old time.
    restarted = [guard.complete_off_time(j * dt, wall + j * dt) for j in range(EST.restart_after_cycles)]
    assert restarted == [False] * (EST.restart_after_cycles - 1) + [True]
    assert guard.time_of(EST.restart_after_cycles * dt, wall) == ON_TIME


@pytest.mark.parametrize("stamp_gap_s", [0.0, 0.1, 0.3])
def test_two_bursts_of_whole_cycles_a_second_apart_are_no_restart(stamp_gap_s: float) -> None:
    """Whole cycles stamped an hour off, sent in two bursts of half a restart each, 0.9 s of wall
    time apart, with no estimate between them (the estimate was silent meanwhile). Their stamps are
    in line (the sender stamped the second burst by a reading of the robot it took late, as a
    starved process does), yet they are no stream: the robot's time stays; a real restart, whose
    cycles come at the control rate, is still followed."""
    guard, dt = _guard(), CONFIG.mpc.control_period_s
    guard.estimated(100.0, 0.0)
    half = EST.restart_after_cycles // 2 + 1
    first = [guard.complete_off_time(3700.0 + j * dt, 0.01) for j in range(half)]
    start = 3700.0 + (half - 1) * dt + stamp_gap_s
    second = [guard.complete_off_time(start + j * dt, 0.91) for j in range(half)]
    assert not any(first + second)
    assert guard.time_of(100.0 + dt, 0.92) == ON_TIME  # the robot's own time, still
    stream = [guard.complete_off_time(0.0 + j * dt, 1.0 + j * dt) for j in range(EST.restart_after_cycles)]
    assert stream[-1] and not any(stream[:-1])


@pytest.mark.parametrize("robot_goes_on", [False, True])
def test_cycles_off_the_robots_time_restart_it_only_when_its_own_time_stops(robot_goes_on: bool) -> None:
    """Whole cycles in line with each other but an hour off: a restarted robot when nothing comes on
    the robot's own time meanwhile (its time is theirs after ``restart_after_cycles``), another
    sender's when the robot's readings go on among them (never a restart, however many)."""
    guard = _guard()
    guard.estimated(10.0, 100.0)
    restarted = []
    for i in range(3 * guard.restart_after):
        if robot_goes_on:
            assert guard.time_of(10.0 + 0.004 * (i + 1), 100.0 + 0.004 * i) == ON_TIME
        restarted.append(guard.complete_off_time(3610.0 + 0.004 * i, 100.0 + 0.004 * i))
    if robot_goes_on:
        assert not any(restarted) and guard.robot_time_s == 10.0
    else:
        assert restarted.index(True) == guard.restart_after - 1
