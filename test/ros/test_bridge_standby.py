"""The bridge as a hardware interface: from its start, before any command, it publishes the robot's
sensors with the robot standing in its default posture; the first command places the robot for its
walk, and the stamps go on from the standby's."""

import threading

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_fixtures import ros_context, spin_until
from sensor_msgs.msg import Imu, JointState

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.robot.description import NOMINAL_POSTURE, SIDES
from irf_gait_ros.ros.common import RELIABLE, seconds_of
from sim_bridge.bridge_node import BridgeNode

CONFIG = load_config()
DT = CONFIG.mpc.control_period_s


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_bridge_publishes_its_sensors_before_any_command(mode: str) -> None:
    stand = GaitController(CONFIG).standing_command().joints
    with ros_context() as (context, executor):
        bridge = BridgeNode(context=context, parameter_overrides=[Parameter("mode", value=mode)])
        probe = Node("probe", context=context)
        joints: list[JointState] = []
        fz: dict[str, list[float]] = {side: [] for side in SIDES}
        tilts: list[float] = []
        probe.create_subscription(JointState, "joint_states", joints.append, RELIABLE)
        for side in SIDES:
            probe.create_subscription(
                WrenchStamped,
                f"foot_wrench/{side}",
                lambda m, s=side: fz[s].append(m.wrench.force.z),
                RELIABLE,
            )
        # The pelvis's tilt from the IMU's quaternion: 2 asin(|(qx, qy)|) for a yaw-free attitude.
        probe.create_subscription(
            Imu,
            "imu",
            lambda m: tilts.append(2 * np.arcsin(np.hypot(m.orientation.x, m.orientation.y))),
            RELIABLE,
        )
        commands = probe.create_publisher(JointState, "joint_commands", RELIABLE)
        for node in (bridge, probe):
            executor.add_node(node)
        stop = threading.Event()
        loop = threading.Thread(target=bridge.spin, args=(executor, stop))
        if mode == "realtime":  # its own loop spins the executor
            loop.start()
        try:
            arrived = _wait(executor, mode, lambda: len(joints) >= 150, 5.0)
            assert arrived, f"{len(joints)} joint_states in 5 s"
            standby = list(joints)
            stamps = np.array([seconds_of(m.header.stamp) for m in standby])
            gaps = np.diff(stamps) / DT
            # Each state one step of the robot's clock on from the last (real time: whole periods,
            # by the loop's ticks).
            assert np.all(gaps > 0.5) and np.allclose(gaps, np.round(gaps), atol=1e-3)  # float stamps: 1e-7 s
            if mode == "lockstep":
                assert np.allclose(gaps, 1.0, atol=1e-6)
            # Standing in the default posture, its weight on its feet, upright.
            index = {name: i for i, name in enumerate(standby[-1].name)}
            last = np.array(standby[-1].position)
            for name, angle in NOMINAL_POSTURE.items():
                assert last[index[name]] == pytest.approx(angle, abs=0.05), name
            weight = (CONFIG.robot.mass_kg) * CONFIG.robot.gravity_mps2
            support = np.array(fz["left"][-50:]) + np.array(fz["right"][-50:])
            assert np.all(np.abs(support / weight - 1.0) < 0.1), support / weight
            assert max(tilts[-50:]) < 0.05
            assert not bridge.commanded
            # The first command places the robot for its walk; its stamps go on from the standby's.
            standby_end = stamps[-1]
            msg = JointState(name=list(index), position=[0.0] * len(index))
            order = [index[n] for n in GaitController(CONFIG).joint_names]
            positions, velocities, efforts = (np.zeros(len(index)) for _ in range(3))
            positions[order], velocities[order], efforts[order] = (
                stand.positions,
                stand.velocities,
                stand.efforts,
            )
            msg.position, msg.velocity, msg.effort = positions.tolist(), velocities.tolist(), efforts.tolist()
            commands.publish(msg)
            assert _wait(executor, mode, lambda: bridge.commanded, 10.0)
            _wait(executor, mode, lambda: False, 0.1)  # the states in flight arrive
            stamps = np.array([seconds_of(m.header.stamp) for m in joints])
            assert np.all(np.diff(stamps) > 0.0)
            assert stamps[-1] > standby_end
            if mode == "lockstep":  # the placed robot one period on, then it waits for a command
                assert np.allclose(np.diff(stamps) / DT, 1.0, atol=1e-6)
                assert stamps[-1] == pytest.approx(bridge.last_stamp_s, abs=1e-9)
                seen = len(joints)
                spin_until(executor, lambda: False, 0.1)  # shorter than its resend period
                assert len(joints) == seen
        finally:
            stop.set()
            if loop.is_alive():
                loop.join(timeout=5.0)
        for node in (bridge, probe):
            executor.remove_node(node)
            node.destroy_node()


def _wait(executor, mode: str, done, timeout_s: float) -> bool:
    """Until done() or the deadline: spinning the executor in lock-step; in real time, the bridge's
    own loop spins it, and this waits."""
    if mode == "lockstep":
        return spin_until(executor, done, timeout_s)
    flag = threading.Event()
    timer = threading.Timer(timeout_s, flag.set)
    timer.start()
    try:
        while not flag.is_set():
            if done():
                return True
            flag.wait(0.01)
        return bool(done())
    finally:
        timer.cancel()
