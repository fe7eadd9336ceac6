"""Which sensor readings the estimator may use: a few bad packets must never cost the robot its walk.

A reading is dropped, with the reason counted, when it is

- ``not finite``: a NaN or an infinity anywhere in it;
- ``out of range``: past its sensor's physical range (``estimation.yaml``: the F/T force and moment,
  the gyro's rate, the accelerometer's specific force, an encoder past its joint's stop by more
  than a margin, an IMU quaternion far from unit length): a value no sensor of the robot can give;
- ``malformed``: joint states of the wrong length, naming a joint the robot does not have, or
  missing one it has;
- ``out of order``: stamped before the robot's time (the stamp of the last estimate: that cycle
  is over);
- ``far from the robot's time``: stamped more than ``estimation.max_reading_gap_s`` after it (a
  sender's wall clock, say, while the robot runs on its own time), plus the wall time since that
  estimate: a robot stack that was itself held up (its process busy planning a long walk, say)
  finds the robot's time moved on by as much, and its readings are not bad.

The robot's time is the stream's own: the first complete cycle sets it, each estimate advances it.
A robot that restarts (its time starts over) or a stream that began on a bad stamp would otherwise
be locked out for good: when ``estimation.restart_after_cycles`` complete cycles in a row come off
the robot's time but in line with each other (each stamped within the gap after the one before,
and read within the gap of wall time after it: a stream, as a robot sends its cycles), the robot's
time is theirs from then on. A burst of bad packets is no such run: its readings are single, not
complete cycles of every sensor at one stamp; nor are two bursts of whole cycles a second apart
(stamped by a clock an hour off, say), whose stamps may be in line: on a loaded machine the sender
stamped the second by a reading of the robot it had taken late, and with the estimate silent
meanwhile nothing ended the run (CI took such a pair for a restart, and the walk was lost). Nor is
a run with readings of the robot's own time among it: a restarted robot's old time does not go on,
and any reading on it ends the run (a robot stack held up took two such bursts together, the
estimate silent between them, and its walk was lost: CI, 2026-12-22).

Pure numpy, no ROS: the estimator node (``ros/estimator_node.py``) calls it on every reading.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.interface import ImuReading
from irf_gait_ros.robot.limits import JointLimits

FloatArray = NDArray[np.float64]

NOT_FINITE = "not finite"
OUT_OF_RANGE = "out of range"
MALFORMED = "malformed"
OUT_OF_ORDER = "out of order"
FAR_IN_TIME = "far from the robot's time"
REASONS = (NOT_FINITE, OUT_OF_RANGE, MALFORMED, OUT_OF_ORDER, FAR_IN_TIME)

ON_TIME, RESENT, NEW_TIMELINE = "on time", "re-sent", "new timeline"
QUATERNION_NORM_TOLERANCE = 0.1  # |q| of a valid attitude: 1 to rounding; a glitch is far off


class ReadingGuard:
    """The checks of each reading and the robot's time (``time_of``); counts what it drops."""

    def __init__(self, config: Config, joint_names: Sequence[str]) -> None:
        est = config.estimation
        self.force_range_n = est.ft_force_range_n
        self.moment_range_nm = est.ft_moment_range_nm
        self.gyro_range_radps = est.gyro_range_radps
        self.accel_range_mps2 = est.accel_range_mps2
        self.max_gap_s = est.max_reading_gap_s
        self.restart_after = est.restart_after_cycles
        limits = JointLimits.of(config)
        order = {name: i for i, name in enumerate(limits.names)}
        rows = [order[n] for n in joint_names]
        margin = est.encoder_margin_rad
        self.lower, self.upper = limits.lower[rows] - margin, limits.upper[rows] + margin
        self.names = list(joint_names)
        self.index = {name: i for i, name in enumerate(self.names)}
        self.dropped = dict.fromkeys(REASONS, 0)
        self.robot_time_s: float | None = None  # the last estimate's stamp
        self.estimated_wall_s = 0.0  # and the wall (monotonic) time it was made at
        # Complete cycles in a row off the robot's time, in line: (stamp, wall time read), s.
        self._run: list[tuple[float, float]] = []

    # ----- the readings -------------------------------------------------------------------------
    def joints(
        self, names: Sequence[str], positions: Sequence[float], velocities: Sequence[float],
        efforts: Sequence[float],
    ) -> tuple[FloatArray, FloatArray, FloatArray] | str:  # fmt: skip
        """The encoders' (q, v, tau) in the robot's joint order, or why they are dropped (counted).
        Velocities and efforts may be empty (zero), as sensor_msgs/JointState allows."""
        n = len(names)
        if (
            n != len(self.names)
            or len(positions) != n
            or len(velocities) not in (0, n)
            or len(efforts) not in (0, n)
        ):
            return self._drop(MALFORMED)
        rows = [self.index.get(name, -1) for name in names]
        if -1 in rows or len(set(rows)) != n:
            return self._drop(MALFORMED)
        q, v, e = np.empty(n), np.zeros(n), np.zeros(n)
        q[rows] = positions
        if len(velocities):
            v[rows] = velocities
        if len(efforts):
            e[rows] = efforts
        if not (np.isfinite(q).all() and np.isfinite(v).all() and np.isfinite(e).all()):
            return self._drop(NOT_FINITE)
        if np.any(q < self.lower) or np.any(q > self.upper):
            return self._drop(OUT_OF_RANGE)
        return q, v, e

    def imu(self, quaternion_xyzw: Sequence[float], reading: ImuReading | None) -> str:
        """'' when the IMU reading may be used, else why not (counted); ``reading`` None: not finite."""
        if reading is None:
            return self._drop(NOT_FINITE)
        norm = math.sqrt(sum(x * x for x in quaternion_xyzw))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            return self._drop(OUT_OF_RANGE)
        if np.abs(reading.angular_velocity).max() > self.gyro_range_radps:
            return self._drop(OUT_OF_RANGE)
        if np.abs(reading.linear_acceleration).max() > self.accel_range_mps2:
            return self._drop(OUT_OF_RANGE)
        return ""

    def wrench(self, values: FloatArray) -> str:
        """'' when the F/T wrench [f, m] (N, N m) may be used, else why not (counted)."""
        if not np.isfinite(values).all():
            return self._drop(NOT_FINITE)
        if np.abs(values[:3]).max() > self.force_range_n or np.abs(values[3:]).max() > self.moment_range_nm:
            return self._drop(OUT_OF_RANGE)
        return ""

    # ----- the robot's time ---------------------------------------------------------------------
    def time_of(self, t_s: float, wall_s: float) -> str:
        """Where a reading stamped ``t_s`` and read at ``wall_s`` (monotonic, s) stands: ON_TIME
        (after the robot's time, within the gap and the wall time since), RESENT (the last
        estimate's own stamp), or the reason it is off the robot's time (counted as dropped;
        ``complete_off_time`` may yet make its cycle a new timeline)."""
        now = self.robot_time_s
        if now is None or now < t_s <= now + self.max_gap_s + max(wall_s - self.estimated_wall_s, 0.0):
            self._run = []  # the robot's own stream goes on: cycles off its time are another sender's
            return ON_TIME
        if t_s == now:
            self._run = []
            return RESENT
        return self._drop(OUT_OF_ORDER if t_s < now else FAR_IN_TIME)

    def complete_off_time(self, t_s: float, wall_s: float) -> bool:
        """A complete cycle (every sensor at one stamp) off the robot's time, its last reading read
        at ``wall_s`` (monotonic, s): True when it is the ``restart_after_cycles``-th in a row in
        line with the one before (stamped after it within the gap, and read within the gap of wall
        time after it), i.e. the robot's time is now this stream's (the caller starts its estimate
        over)."""
        if self._run and t_s == self._run[-1][0]:
            return False  # the same cycle re-sent (a lock-step robot waiting): not one more
        if self._run:
            last_t, last_wall = self._run[-1]
            if not (last_t < t_s <= last_t + self.max_gap_s and wall_s - last_wall <= self.max_gap_s):
                self._run = []
        self._run.append((t_s, wall_s))
        if len(self._run) < self.restart_after:
            return False
        self._run = []
        self.robot_time_s = None
        return True

    def estimated(self, t_s: float, wall_s: float) -> None:
        """An estimate was made at ``t_s`` (the robot's time), at ``wall_s`` (monotonic, s)."""
        self.robot_time_s, self.estimated_wall_s = t_s, wall_s
        self._run = []

    def _drop(self, reason: str) -> str:
        self.dropped[reason] += 1
        return reason
