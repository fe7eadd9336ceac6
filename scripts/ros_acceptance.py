"""Four processes, as a user would run them: irf_sim_bridge, irf_state_estimator, irf_planner (sim
time), and this one.

It sends a TurnCommand and measures the stamp gaps, then bad commands and a valid one, then kills
the bridge mid-walk and times the FAULT. Run with the venv's python; prints one line per check.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped
from irf_gait_msgs.msg import GaitSetpoint, PlannerStatus, TurnCommand
from rclpy.node import Node
from sensor_msgs.msg import JointState

from irf_gait_ros.ros.common import LATCHED, RELIABLE, seconds_of

BIN = Path(sys.executable).parent


def stamp(msg) -> float:
    return seconds_of(msg.header.stamp)


class User(Node):
    def __init__(self) -> None:
        super().__init__("acceptance_user")
        self.status: list[tuple[float, int, str]] = []
        self.setpoints: list[float] = []
        self.commands: list[float] = []
        self.zmp = 0
        self.create_subscription(PlannerStatus, "planner_status", self.on_status, LATCHED)
        self.create_subscription(
            GaitSetpoint, "gait_setpoint", lambda m: self.setpoints.append(stamp(m)), RELIABLE
        )
        self.create_subscription(
            JointState, "joint_commands", lambda m: self.commands.append(stamp(m)), RELIABLE
        )
        self.create_subscription(PointStamped, "zmp_measured", self.on_zmp, RELIABLE)
        self.pub = self.create_publisher(TurnCommand, "turn_command", RELIABLE)

    def on_status(self, msg: PlannerStatus) -> None:
        self.status.append((time.monotonic(), msg.state, msg.message))

    def on_zmp(self, _msg) -> None:
        self.zmp += 1

    def spin_until(self, done, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while not done() and time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=0.01)
        return done()

    def wait_state(self, state: int, mark: int, timeout_s: float) -> bool:
        return self.spin_until(lambda: any(s == state for _, s, _ in self.status[mark:]), timeout_s)


def start(script: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / script), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> int:
    bridge = start("irf_sim_bridge")
    estimator = start("irf_state_estimator")
    planner = start("irf_planner", "--ros-args", "-p", "use_sim_time:=true")
    rclpy.init()
    user = User()
    ok = True
    try:
        assert user.spin_until(lambda: user.zmp > 0 and user.status, 60.0), "nodes did not come up"
        mark = len(user.status)
        user.pub.publish(TurnCommand(steps=6, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1))
        walking = user.wait_state(PlannerStatus.WALKING, mark, 20.0)
        done = user.wait_state(PlannerStatus.DONE, mark, 300.0)
        gaps = np.diff(user.setpoints)
        cgaps = np.diff(user.commands)
        good = float(np.mean(np.abs(gaps - 0.004) < 0.0005)) if gaps.size else 0.0
        cgood = float(np.mean(np.abs(cgaps - 0.004) < 0.0005)) if cgaps.size else 0.0
        print(
            f"walk: WALKING {walking}, DONE {done}; {len(user.setpoints)} gait_setpoint, {good:.4f} of gaps "
            f"within 0.5 ms of 4 ms; joint_commands {cgood:.4f}; zmp_measured messages {user.zmp}"
        )
        ok &= walking and done and good >= 0.99 and cgood >= 0.99 and user.zmp > 0
        sources = [p.node_name for p in user.get_publishers_info_by_topic("com_state")]
        print(f"com_state published by {sources}")
        ok &= sources == ["irf_state_estimator"]
        for fields in (
            {"radius": math.nan},
            {"step_duration": -1.0},
            {"radius": 0.01},
            {"model": "bogus"},
            {"step_length": math.inf},
        ):
            mark = len(user.status)
            cmd = {
                "steps": 6,
                "step_length": 0.33,
                "step_duration": 0.6,
                "radius": 0.67,
                "direction": -1,
                **fields,
            }
            user.pub.publish(TurnCommand(**cmd))
            rejected = user.wait_state(PlannerStatus.REJECTED, mark, 20.0)
            reason = next((m for _, s, m in user.status[mark:] if s == PlannerStatus.REJECTED), "")
            print(f"bad {fields}: REJECTED {rejected}: {reason}")
            ok &= rejected
        alive = bridge.poll() is None and planner.poll() is None and estimator.poll() is None
        mark = len(user.status)
        user.pub.publish(TurnCommand(steps=6, step_length=0.33, step_duration=0.6, radius=0.67, direction=-1))
        walks = user.wait_state(PlannerStatus.WALKING, mark, 20.0)
        print(f"all nodes up after the bad commands: {alive}; a valid command afterwards walks: {walks}")
        ok &= alive and walks
        user.spin_until(lambda: False, 2.0)
        mark = len(user.status)
        killed = time.monotonic()
        bridge.send_signal(signal.SIGKILL)
        fault = user.wait_state(PlannerStatus.FAULT, mark, 10.0)
        when = next((t for t, s, _ in user.status[mark:] if s == PlannerStatus.FAULT), math.inf) - killed
        reason = next((m for _, s, m in user.status[mark:] if s == PlannerStatus.FAULT), "")
        print(
            f"bridge killed mid-walk: FAULT {fault} after {when:.2f} s ({reason}); "
            f"planner up {planner.poll() is None}"
        )
        ok &= fault and when < 1.0 and planner.poll() is None
    finally:
        user.destroy_node()
        rclpy.try_shutdown()
        for proc in (bridge, estimator, planner):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
    print("ALL CHECKS PASSED" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sys.exit(main())
