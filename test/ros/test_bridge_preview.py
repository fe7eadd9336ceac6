"""Commands that outlive a late planner: each command's preview goes over ``joint_trajectory`` as
trajectory_msgs/JointTrajectory and back unchanged, a malformed one is refused with its reason, and
the real-time bridge plays the newest preview by its own clock while no newer command comes, then
holds its last point (lock-step never plays one)."""

import threading

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_fixtures import ros_context, spin_until
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.robot.interface import CommandPreview, JointCommand
from irf_gait_ros.ros.common import RELIABLE, preview_of, seconds_of, stamp_of, trajectory_msg
from sim_bridge.bridge_node import BridgeNode

CONFIG = load_config()
NAMES = GaitController(CONFIG).joint_names


def _preview(stand: JointCommand, offsets_rad: list[float], times_s: list[float]) -> CommandPreview:
    """The standing command, its knees bent by each offset at each time."""
    knees = np.array(["knee" in n for n in NAMES])
    commands = tuple(
        JointCommand(stand.positions + knees * d, stand.velocities, stand.efforts) for d in offsets_rad
    )
    return CommandPreview(tuple(times_s), commands)


def test_a_preview_goes_over_joint_trajectory_and_back() -> None:
    stand = GaitController(CONFIG).standing_command().joints
    preview = _preview(stand, [0.0, 0.01, 0.03], [0.0, 0.04, 0.08])
    msg = trajectory_msg(NAMES, preview, stamp_of(12.345))
    start_s, back = preview_of(msg, NAMES)
    assert start_s == pytest.approx(12.345) and back.times_s == pytest.approx(preview.times_s)
    for a, b in zip(preview.commands, back.commands, strict=True):
        assert np.allclose(a.positions, b.positions) and np.allclose(a.efforts, b.efforts)
    # In another joint order, the joints come back in the robot's.
    order = list(reversed(range(len(NAMES))))
    shuffled = JointTrajectory(joint_names=[NAMES[i] for i in order], points=msg.points)
    for point in shuffled.points:
        point.positions = [point.positions[i] for i in order]
        point.velocities = [point.velocities[i] for i in order]
        point.effort = [point.effort[i] for i in order]
    assert np.allclose(preview_of(shuffled, NAMES)[1].commands[2].positions, preview.commands[2].positions)
    # Between points the command is linear, past the end the last point holds.
    mid = preview.command_at(0.06).positions - stand.positions
    assert mid.max() == pytest.approx(0.02)
    assert np.allclose(preview.command_at(1.0).positions, preview.commands[-1].positions)
    bad = [
        JointTrajectory(joint_names=NAMES[:-1], points=msg.points),  # a joint missing
        JointTrajectory(joint_names=NAMES, points=[]),
        JointTrajectory(joint_names=NAMES, points=[msg.points[1], msg.points[0]]),  # back in time
    ]
    short = trajectory_msg(NAMES, preview, Time())
    short.points[1].positions = short.points[1].positions[:3]
    for msg_bad in [*bad, short]:
        assert isinstance(preview_of(msg_bad, NAMES), str)


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_the_bridge_plays_the_preview_while_no_command_comes(mode: str) -> None:
    stand = GaitController(CONFIG).standing_command().joints
    knees = np.array(["knee" in n for n in NAMES])
    with ros_context() as (context, executor):
        bridge = BridgeNode(context=context, parameter_overrides=[Parameter("mode", value=mode)])
        probe = Node("probe", context=context)
        stamps: list[float] = []
        probe.create_subscription(
            JointState, "joint_states", lambda m: stamps.append(seconds_of(m.header.stamp)), RELIABLE
        )
        commands = probe.create_publisher(JointState, "joint_commands", RELIABLE)
        previews = probe.create_publisher(JointTrajectory, "joint_trajectory", RELIABLE)
        for node in (bridge, probe):
            executor.add_node(node)

        def command(stamp_s: float) -> None:
            msg = JointState(name=NAMES, position=stand.positions.tolist())
            msg.velocity, msg.effort = stand.velocities.tolist(), stand.efforts.tolist()
            msg.header.stamp = stamp_of(stamp_s)
            commands.publish(msg)

        assert spin_until(executor, lambda: commands.get_subscription_count() > 0, 10.0)
        command(0.0)  # the first command: the robot leaves its standby (standing, as it was)
        if mode == "lockstep":  # it steps for the command; in real time the loop below steps
            assert spin_until(executor, lambda: stamps, 30.0)
        stop = threading.Event()
        loop = threading.Thread(target=bridge.spin, args=(executor, stop))
        loop.start()
        try:
            if mode == "realtime":
                assert spin_until_flag(lambda: len(stamps) > 5, 5.0)
            else:
                spin_until_flag(lambda: False, 0.3)
            # One command for the next step and its preview, then silence: a frozen planner.
            stamp_s = (stamps[-1] if stamps else 0.0) + bridge.robot.dt
            preview = _preview(stand, [0.0, 0.02, 0.05], [0.0, 0.04, 0.08])
            command(stamp_s)
            previews.publish(trajectory_msg(NAMES, preview, stamp_of(stamp_s)))
            spin_until_flag(lambda: False, 0.4)
        finally:
            stop.set()
            loop.join(timeout=5.0)
        bent = (bridge.robot._targets - stand.positions)[knees]
        if mode == "realtime":
            # 0.4 s without a command: played from the preview since the command's own step, and
            # its last point held past its end.
            assert bridge.preview_longest >= 50 and bridge.preview_periods >= bridge.preview_longest
            assert np.allclose(bent, 0.05)
        else:  # lock-step: time waits for the next command; nothing is played
            assert bridge.preview_periods == 0 and np.allclose(bent, 0.0)


def spin_until_flag(done, timeout_s: float) -> bool:
    """Wait (the bridge's own loop spins the executor) until done() or the deadline."""
    deadline = threading.Event()
    timer = threading.Timer(timeout_s, deadline.set)
    timer.start()
    while not done() and not deadline.is_set():
        deadline.wait(0.01)
    timer.cancel()
    return done()
