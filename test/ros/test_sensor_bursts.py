"""Bad sensor readings never stop the robot: while the robot stack (bridge and ``irf_robot_stack``,
as a user starts them) walks a fast turn, in lock-step and in real time, a probe injects bursts of
every kind of bad reading on the sensor topics: not finite, past the sensor's range, malformed,
stamped out of order, and whole cycles stamped by a clock an hour off the robot's time. No
process dies, the bridge refuses no command (none is non-finite), the planner never reports FAULT,
the robot does not fall, the walk ends DONE, and the estimator's ``/diagnostics`` counts what it
dropped, by reason."""

import copy
import math
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from irf_gait_msgs.msg import PlannerStatus, TurnCommand
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_fixtures import BridgeTruth, assert_clean_exits, interrupt, ros_context, spin_until, start_nodes
from sensor_msgs.msg import Imu, JointState

from irf_gait_ros.estimation.reading_guard import REASONS
from irf_gait_ros.ros.common import LATCHED, RELIABLE, seconds_of, stamp_of

DT = 0.004
SAMPLE = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.BEST_EFFORT)


class Injector:
    """Takes one reading of each sensor, follows the robot's time on its joint states, and sends
    bad readings beside the robot's, one kind per burst."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.last: dict[str, object] = {}
        self.pubs = {
            "joint_states": node.create_publisher(JointState, "joint_states", RELIABLE),
            "imu": node.create_publisher(Imu, "imu", RELIABLE),
            "foot_wrench/left": node.create_publisher(WrenchStamped, "foot_wrench/left", RELIABLE),
            "foot_wrench/right": node.create_publisher(WrenchStamped, "foot_wrench/right", RELIABLE),
        }
        # Best effort, the newest only: a reliable reader in this process would make the bridge
        # keep and resend what it has not taken yet.
        self.subs = {
            topic: node.create_subscription(pub.msg_type, topic, lambda m, t=topic: self._keep(t, m), SAMPLE)
            for topic, pub in self.pubs.items()
        }
        self.sent: dict[str, int] = {}
        self.stamps_sent: set[float] = set()

    def _keep(self, topic: str, msg) -> None:
        """The robot's reading, not one of ours: this node hears what it sends too, and a burst
        stamped about its own packet an hour off (taken for the robot's time) was no longer about
        the robot's."""
        if seconds_of(msg.header.stamp) not in self.stamps_sent:
            self.last[topic] = msg

    def keep_to_the_robots_time(self) -> None:
        """One reading of each sensor is in: from now on only the joint states are followed (the
        robot's time, which every burst is stamped about). Four 250 Hz topics in this process
        took the CPU that the processes under test need in real time."""
        for topic in [t for t in self.subs if t != "joint_states"]:
            self.node.destroy_subscription(self.subs.pop(topic))

    def _send(self, topic: str, msg, stamp_s: float, kind: str) -> None:
        msg.header.stamp = stamp_of(stamp_s)
        self.stamps_sent.add(seconds_of(msg.header.stamp))
        self.pubs[topic].publish(msg)
        self.sent[kind] = self.sent.get(kind, 0) + 1

    def burst(self, k: int) -> None:
        """Five bad readings of kind ``k`` (cycling), stamped about the robot's newest reading."""
        if len(self.last) < 4:
            return
        joints, imu, left = (copy.deepcopy(self.last[t]) for t in ("joint_states", "imu", "foot_wrench/left"))
        t = seconds_of(joints.header.stamp)
        for j in range(5):
            kind = k % 6
            if kind == 0:  # not finite, for the next cycle's stamp
                joints.position = [math.nan, *joints.position[1:]]
                self._send("joint_states", joints, t + DT * (j + 1), "not finite")
            elif kind == 1:  # past the F/T sensor's and the gyro's range
                left.wrench.force.z = 1e5
                self._send("foot_wrench/left", left, t + DT * (j + 1), "out of range")
                imu.angular_velocity.x = 500.0
                self._send("imu", imu, t + DT * (j + 1), "out of range")
            elif kind == 2:  # malformed: a joint missing, then a joint the robot does not have
                short = JointState(name=joints.name[:5], position=joints.position[:5])
                self._send("joint_states", short, t + DT * (j + 1), "malformed")
                alien = copy.deepcopy(joints)
                alien.name = [*alien.name[:-1], "tail_joint"]
                self._send("joint_states", alien, t + DT * (j + 1), "malformed")
            elif kind == 3:  # out of order: this cycle's readings again, stamped 0.1-0.5 s ago
                self._send("joint_states", joints, t - 0.1 * (j + 1), "out of order")
                self._send("foot_wrench/left", left, t - 0.1 * (j + 1), "out of order")
            elif kind == 4:  # an IMU with no attitude, a wrench with an infinity
                imu.orientation.w = imu.orientation.x = imu.orientation.y = imu.orientation.z = math.nan
                self._send("imu", imu, t + DT * (j + 1), "not finite")
                left.wrench.torque.y = math.inf
                self._send("foot_wrench/left", left, t + DT * (j + 1), "not finite")
            else:  # whole cycles stamped by a clock an hour off (a sender on another clock)
                wall = t + 3600.0 + j * DT
                for topic in self.pubs:
                    self._send(topic, copy.deepcopy(self.last[topic]), wall, "far from the robot's time")


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_bursts_of_bad_readings_mid_walk_never_stop_the_robot(tmp_path: Path, mode: str) -> None:
    procs, logs = start_nodes(("irf_sim_bridge", "irf_robot_stack"), tmp_path, mode)
    try:
        with ros_context() as (context, executor):
            node = Node("probe", context=context)
            injector = Injector(node)
            status: list[tuple[int, str]] = []
            node.create_subscription(
                PlannerStatus, "planner_status", lambda m: status.append((m.state, m.message)), LATCHED
            )
            # The simulator's truth and the bridge's guard, from its /diagnostics (not the 250 Hz
            # topics, which cost the processes under test CPU): the lowest COM height, and the
            # commands refused (a non-finite one, one past a joint limit, a malformed one).
            truth = BridgeTruth(node)
            dropped: dict[str, int] = {}

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for st in msg.status:
                    if st.name.startswith("irf_state_estimator"):
                        dropped.update({kv.key: int(kv.value) for kv in st.values if "dropped" in kv.key})

            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE)
            commands = node.create_publisher(TurnCommand, "turn_command", RELIABLE)
            executor.add_node(node)
            assert spin_until(executor, lambda: status and len(injector.last) == 4, 60.0), "no robot"
            injector.keep_to_the_robots_time()
            mark = len(status)
            commands.publish(
                TurnCommand(steps=8, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1)
            )
            assert spin_until(
                executor, lambda: any(s == PlannerStatus.WALKING for s, _ in status[mark:]), 30.0
            )
            k, done = 0, lambda: any(s == PlannerStatus.DONE for s, _ in status[mark:])
            deadline = time.monotonic() + 240.0
            while not done() and time.monotonic() < deadline:
                injector.burst(k)
                k += 1
                spin_until(executor, done, 0.15)
            assert done(), [
                (s, m[:90]) for s, m in status[mark:] if s != PlannerStatus.WALKING or "superseded" in m
            ][:8]
            assert k >= 12  # every kind of burst, twice at least
            states = [s for s, _ in status[mark:]]
            assert PlannerStatus.FAULT not in states, status[mark:]
            assert truth.refresh(executor), "no /diagnostics from the bridge"
            assert truth.refused_commands == 0 and truth.lowest_com_m > 0.75, truth.values
            end = time.monotonic() + 2.5  # the estimator's next /diagnostics
            spin_until(executor, lambda: time.monotonic() > end, 5.0)
            assert dropped.get("readings dropped", 0) > 0, dropped
            for reason in REASONS:
                assert dropped.get(f"readings dropped: {reason}", 0) > 0, (reason, dropped, injector.sent)
            executor.remove_node(node)
            node.destroy_node()
    finally:
        codes = interrupt(procs, logs)
    assert_clean_exits(codes, logs)
