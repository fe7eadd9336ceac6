"""The ROS 2 system, launch-free: planner + bridge + probe nodes on one executor, own Context."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, Twist, WrenchStamped
from irf_gait_msgs.msg import ComState, GaitSetpoint, PlannerStatus, TurnCommand
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_fixtures import ros_context, spin_until
from sensor_msgs.msg import Imu, JointState
from visualization_msgs.msg import MarkerArray

from irf_gait_ros.ros.estimator_node import EstimatorNode
from irf_gait_ros.ros.planner_node import LATCHED, RELIABLE, PlannerNode
from sim_bridge.bridge_node import BridgeNode

FAST_TURN = {
    "steps": 4,
    "step_length": 0.33,
    "step_duration": 0.6,
    "radius": 0.67,
    "direction": -1,
    "model": "irf",
}


class Probe:
    """A user/monitor node: sends commands, records status, setpoints, joint commands and ZMP."""

    def __init__(self, context) -> None:
        self.node = Node("probe", context=context)
        self.status: list[tuple[int, str]] = []
        self.setpoints: list[float] = []
        self.joint_commands: list[float] = []
        self.command_efforts: list[int] = []  # feedforward torques per joint command
        self.com_heights: list[float] = []
        self.imu = 0
        self.zmp = 0
        self.paths: list[int] = []
        self.markers: list[int] = []
        n = self.node
        n.create_subscription(Path, "planned_com_path", lambda m: self.paths.append(len(m.poses)), RELIABLE)
        n.create_subscription(
            MarkerArray, "footprints", lambda m: self.markers.append(len(m.markers)), RELIABLE
        )
        n.create_subscription(
            PlannerStatus, "planner_status", lambda m: self.status.append((m.state, m.message)), LATCHED
        )
        n.create_subscription(GaitSetpoint, "gait_setpoint", lambda m: self.setpoints.append(_t(m)), RELIABLE)
        n.create_subscription(JointState, "joint_commands", self._on_joint_command, RELIABLE)
        self.estimates: dict[float, np.ndarray] = {}
        self.truths: dict[float, np.ndarray] = {}
        self.imus: dict[float, tuple] = {}  # the bridge's IMU readings by stamp
        self.state_imu: dict[float, tuple] = {}  # the IMU reading in com_state, by stamp
        self.state_wrench: dict[float, float] = {}  # the left F/T normal force in com_state
        self.wrenches: dict[float, float] = {}
        n.create_subscription(
            WrenchStamped,
            "foot_wrench/left",
            lambda m: self.wrenches.__setitem__(_t(m), m.wrench.force.z),
            RELIABLE,
        )
        n.create_subscription(ComState, "com_state", self._on_com, RELIABLE)
        n.create_subscription(
            ComState, "ground_truth/com_state", lambda m: self.truths.__setitem__(_t(m), _xyz(m)), RELIABLE
        )
        n.create_subscription(Imu, "imu", self._on_imu, RELIABLE)
        n.create_subscription(PointStamped, "zmp_measured", self._on_zmp, RELIABLE)
        self.commands = n.create_publisher(TurnCommand, "turn_command", RELIABLE)
        self.cmd_vel = n.create_publisher(Twist, "cmd_vel", RELIABLE)

    def _on_com(self, msg: ComState) -> None:
        self.com_heights.append(msg.position.z)
        self.estimates[_t(msg)] = _xyz(msg)
        q, w = msg.pelvis_orientation, msg.pelvis_angular_velocity
        self.state_imu[_t(msg)] = (q.x, q.y, q.z, q.w, w.x, w.y, w.z)
        self.state_wrench[_t(msg)] = msg.left_wrench.force.z

    def _on_zmp(self, _msg) -> None:
        self.zmp += 1

    def _on_imu(self, msg: Imu) -> None:
        self.imu += 1
        q, w = msg.orientation, msg.angular_velocity
        self.imus[_t(msg)] = (q.x, q.y, q.z, q.w, w.x, w.y, w.z)

    def _on_joint_command(self, msg: JointState) -> None:
        self.joint_commands.append(_t(msg))
        self.command_efforts.append(sum(1 for e in msg.effort if e != 0.0))

    def send(self, **fields) -> None:
        self.commands.publish(TurnCommand(**{**FAST_TURN, **fields}))

    def states_since(self, mark: int) -> list[int]:
        return [s for s, _ in self.status[mark:]]


def _t(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _xyz(msg: ComState) -> np.ndarray:
    return np.array([msg.position.x, msg.position.y, msg.position.z])


@pytest.fixture
def system(request):
    """The three nodes and the probe; ``@pytest.mark.parametrize("system", [...], indirect=True)``
    gives the bridge's parameters."""
    bridge_parameters = getattr(request, "param", [])
    with ros_context() as (context, executor):
        bridge = BridgeNode(context=context, parameter_overrides=bridge_parameters)
        estimator = EstimatorNode(context=context)
        planner = PlannerNode(
            context=context, parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]
        )
        probe = Probe(context)
        for node in (bridge, estimator, planner, probe.node):
            executor.add_node(node)
        assert spin_until(executor, lambda: probe.status and probe.zmp > 0, 20.0)
        yield {"context": context, "executor": executor, "bridge": bridge, "planner": planner, "probe": probe}


def _wait_state(system, state: int, mark: int, timeout_s: float) -> bool:
    probe = system["probe"]
    return spin_until(system["executor"], lambda: state in probe.states_since(mark), timeout_s)


def test_walk_to_done_with_one_setpoint_per_control_cycle(system) -> None:
    probe = system["probe"]
    mark, zmp_before, heights_before = len(probe.status), probe.zmp, len(probe.com_heights)
    planner = system["planner"]
    probe.send()
    assert _wait_state(system, PlannerStatus.WALKING, mark, 10.0)
    cycles_at_start, ahead_at_start = planner.compute.count, planner.planned_ahead_cycles
    assert _wait_state(system, PlannerStatus.DONE, mark, 120.0), probe.status[-3:]
    walk_cycles = planner.compute.count - cycles_at_start
    walk_ahead = planner.planned_ahead_cycles - ahead_at_start
    stamps = np.array(probe.setpoints)
    gaps = np.diff(stamps)
    assert len(stamps) > 1000  # ~4.7 s of walk at 4 ms
    assert np.mean(np.abs(gaps - 0.004) < 0.0005) >= 0.99
    commands = np.array(probe.joint_commands)
    assert np.mean(np.abs(np.diff(commands) - 0.004) < 0.0005) >= 0.99
    assert probe.zmp - zmp_before > 200  # published whenever a foot carries load
    # The robot walked over topics without falling: its COM stayed at the walking height, driven by
    # joint-impedance commands with feedforward torques, with the pelvis IMU in the loop.
    assert min(probe.com_heights[heights_before:]) > 0.75
    assert min(probe.command_efforts[-1000:]) >= 12 and probe.imu > 1000
    # For RViz while walking: the MPC's predicted COM (one pose per horizon sample) and the
    # footholds (4 steps + 2 initial) plus the current AZR.
    assert probe.paths and max(probe.paths) == 31
    assert probe.markers and max(probe.markers) == 1 + 4 + 2 + 1  # DELETEALL, footholds, AZR
    assert "done: 4 steps" in probe.status[-1][1] or any("done" in m for _, m in probe.status[mark:])
    # In lock-step each cycle of the walk is planned while the robot carries out the command before
    # it, and finished with its state by the feedback alone. Not the first few: a walk that starts
    # at the robot's first command meets a bridge still standing by on its own clock (states
    # missed, each planned at its state: the walk's first cycle and one after it, in every run).
    assert planner.plan_ahead and walk_cycles > 1000
    assert walk_ahead >= walk_cycles - 4, f"{walk_ahead} of {walk_cycles} cycles planned ahead"
    # com_state is the estimator's alone (the bridge publishes the ground truth elsewhere), and it
    # follows the simulator's ground truth to millimetres over the walk.
    publishers = system["planner"].get_publishers_info_by_topic("com_state")
    assert [p.node_name for p in publishers] == ["irf_state_estimator"]
    common = sorted(set(probe.estimates) & set(probe.truths))
    assert len(common) > 1000
    errors = np.array([probe.estimates[t] - probe.truths[t] for t in common])
    assert np.sqrt(np.mean(np.sum(errors**2, axis=1))) < 0.01
    # Each com_state is its cycle's whole measurement: the IMU reading and the F/T wrenches of the
    # same stamp (the planner's attitude control reads them there, never from another cycle).
    same = sorted(set(probe.state_imu) & set(probe.imus) & set(probe.wrenches))
    assert len(same) > 1000
    for t in same:
        mine, imu = np.array(probe.state_imu[t]), np.array(probe.imus[t])
        assert abs(abs(float(mine[:4] @ imu[:4])) - 1.0) < 1e-9 and np.array_equal(mine[4:], imu[4:])
    assert all(probe.state_wrench[t] == probe.wrenches[t] for t in same)


@pytest.mark.parametrize(
    ("fields", "reason"),
    [
        ({"radius": math.nan}, "radius is NaN"),
        ({"step_duration": -1.0}, "step_duration_s must be >= 0.2 s, got -1.0"),
        ({"radius": 0.01}, "radius 0.01 m is too tight for the feet"),
        ({"model": "bogus"}, "unknown model 'bogus'"),
        ({"step_length": math.inf}, "step_length_m must be finite"),
        ({"steps": 0}, "steps must be >= 1"),
        ({"steps": 4_000_000}, "steps must be <= 10000"),
        ({"model": "x" * 500}, "model name is 500 characters long"),
        (
            {"step_length": 0.6, "step_duration": 0.25, "radius": 1.0},
            "the support polygon cannot carry this speed",
        ),
    ],
)
def test_bad_commands_are_rejected_and_a_valid_one_walks_after(system, fields, reason) -> None:
    probe = system["probe"]
    mark = len(probe.status)
    probe.send(**fields)
    assert _wait_state(system, PlannerStatus.REJECTED, mark, 20.0)
    rejected = [m for s, m in probe.status[mark:] if s == PlannerStatus.REJECTED]
    assert reason in rejected[0], rejected
    mark = len(probe.status)
    probe.send(steps=2)
    assert _wait_state(system, PlannerStatus.WALKING, mark, 20.0), probe.status[-2:]


def test_bridge_loss_gives_fault_within_a_second_and_the_planner_recovers(system) -> None:
    probe, executor, bridge = system["probe"], system["executor"], system["bridge"]
    mark = len(probe.status)
    probe.send(steps=6)
    assert _wait_state(system, PlannerStatus.WALKING, mark, 10.0)
    spin_until(executor, lambda: len(probe.setpoints) > 300, 30.0)
    executor.remove_node(bridge)
    bridge.destroy_node()
    mark = len(probe.status)
    import time

    start = time.monotonic()
    assert _wait_state(system, PlannerStatus.FAULT, mark, 5.0)
    assert time.monotonic() - start < 1.0
    fault = next(m for s, m in probe.status[mark:] if s == PlannerStatus.FAULT)
    assert "com_state silent" in fault
    # A new bridge: the state returns, the planner stands by, and a new command walks.
    new_bridge = BridgeNode(context=system["context"])
    executor.add_node(new_bridge)
    mark = len(probe.status)
    assert _wait_state(system, PlannerStatus.IDLE, mark, 20.0)
    mark = len(probe.status)
    probe.send(steps=2)
    assert _wait_state(system, PlannerStatus.WALKING, mark, 20.0)


def test_a_robot_pushed_over_mid_walk_stops_walking_with_a_fault_and_holds_its_standing_command(
    system,
) -> None:
    """A fallen robot (its pelvis tilted past control.fall_tilt_rad, read off the IMU in com_state)
    is a FAULT with the reason, not a plan walked on the ground; the planner stays up and keeps
    sending its commands, and refuses a walk while the robot lies there."""
    probe, executor, bridge = system["probe"], system["executor"], system["bridge"]
    planner = system["planner"]
    mark = len(probe.status)
    probe.send(steps=8)
    assert _wait_state(system, PlannerStatus.WALKING, mark, 10.0)
    spin_until(executor, lambda: len(probe.setpoints) > 200, 30.0)
    # Sideways, hard, at the pelvis, for 0.3 s: far past any push a step takes (docs/results.md).
    bridge.robot.push(np.array([0.0, 1500.0, 0.0]), bridge.robot.t, 0.3)
    assert _wait_state(system, PlannerStatus.FAULT, mark, 20.0), probe.status[mark:]
    fault = next(m for st, m in probe.status[mark:] if st == PlannerStatus.FAULT)
    assert fault.startswith("the robot fell: the pelvis tilted") and planner.falls == 1, fault
    sent = len(probe.joint_commands)
    assert spin_until(executor, lambda: len(probe.joint_commands) > sent + 100, 20.0)
    assert planner.session.state == PlannerStatus.FAULT and not planner.session.walking, probe.status[mark:]
    mark = len(probe.status)
    probe.send(steps=2)
    assert spin_until(executor, lambda: PlannerStatus.REJECTED in probe.states_since(mark), 5.0)


def test_new_command_mid_walk_changes_the_gait_from_the_next_step(system) -> None:
    probe, executor, planner = system["probe"], system["executor"], system["planner"]
    mark = len(probe.status)
    probe.send(steps=6)
    assert _wait_state(system, PlannerStatus.WALKING, mark, 10.0)
    spin_until(executor, lambda: len(probe.setpoints) > 400, 40.0)  # 1.6 s: the first step is on
    probe.send(steps=3, radius=1.06, direction=1, step_duration=0.8)
    assert spin_until(executor, lambda: any("changed" in m for _, m in probe.status[mark:]), 20.0)
    path = planner.session.planner.footsteps.path
    assert len(path.kappas) == 2 and path.kappas[1] == pytest.approx(1 / 1.06)
    assert PlannerStatus.DONE not in probe.states_since(mark)  # it did not stop in between
    assert _wait_state(system, PlannerStatus.DONE, mark, 120.0)


def test_cmd_vel_walks_while_it_keeps_coming(system) -> None:
    probe, executor = system["probe"], system["executor"]
    mark = len(probe.status)
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.3, -0.3  # 0.3 m/s, radius 1 m to the right
    import time

    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        probe.cmd_vel.publish(twist)
        spin_until(executor, lambda: False, 0.1)
    assert PlannerStatus.WALKING in probe.states_since(mark)
    assert _wait_state(system, PlannerStatus.DONE, mark, 120.0)  # stops at a standstill after


def _yaw(q: tuple) -> float:
    x, y, z, w = q[:4]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_cmd_vel_drives_every_kind_of_walk_and_changes_it_without_a_stop(system) -> None:
    """nav2's cmd_vel at 20 Hz through six commands (forward, left, right, backward, in place, an
    arc forward: each axis both ways, changes of walk angle, a reversal, into and out of a turn in
    place), each held 5 s of the robot's time, then silence: nothing falls, the walk never stands
    still between them, and over the
    second half of each the robot's body-frame velocity (ground truth COM, the IMU's yaw) is the
    command's. Out of a turn in place the new walk reaches its velocity 3.0-3.9 steps after its
    command (docs/results.md), a step more where the MPC carries no handover at the first step it
    is tried: up to 2.9 s, hence 5 s. The window is not a whole number of steps
    (the sway does not cancel), hence the 30 % or 5 cm/s (0.12 rad/s) tolerance; `irf-gait sim
    --twist` measures the tracking over whole steps (README)."""
    probe, executor = system["probe"], system["executor"]
    phases = [
        (0.3, 0.0, 0.0),
        (0.0, 0.1, 0.0),
        (0.0, -0.1, 0.0),
        (-0.15, 0.0, 0.0),
        (0.0, 0.0, 0.4),
        (0.2, 0.0, -0.3),
    ]
    hold_s = 5.0

    def robot_time() -> float:
        return max(probe.truths) if probe.truths else 0.0

    def send(v: tuple[float, float, float]) -> None:
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = v
        probe.cmd_vel.publish(twist)
        spin_until(executor, lambda: False, 0.05)

    mark, heights_before = len(probe.status), len(probe.com_heights)
    windows = []
    for command in phases:
        start, said = robot_time(), len(probe.status)
        while robot_time() < start + hold_s:
            send(command)
        windows.append((start + hold_s / 2, robot_time(), command, said))
    # Then no command at all: past cmd_vel_timeout_s the feet close and the walk ends (a zero
    # command does the same: the CLI's schedules end so).
    assert _wait_state(system, PlannerStatus.DONE, mark, 120.0), probe.status[-3:]
    assert any("no cmd_vel for" in m for _, m in probe.status[mark:])
    assert min(probe.com_heights[heights_before:]) > 0.75
    states = probe.states_since(mark)
    assert PlannerStatus.REJECTED not in states, [
        m for s, m in probe.status[mark:] if s == PlannerStatus.REJECTED
    ]
    assert states.count(PlannerStatus.DONE) == 1  # one walk, changed five times, then stopped
    stamps = np.array(sorted(set(probe.truths) & set(probe.imus)))
    xy = np.array([probe.truths[t][:2] for t in stamps])
    yaw = np.unwrap([_yaw(probe.imus[t]) for t in stamps])
    for t0, t1, command, said in windows:
        # What the planner said while the command held (a change refused or late shows here).
        messages = list(dict.fromkeys(m for _, m in probe.status[said:]))
        inside = (stamps >= t0) & (stamps <= t1)
        velocity = np.diff(xy[inside], axis=0) / np.diff(stamps[inside])[:, None]
        c, s = np.cos(yaw[inside][:-1]), np.sin(yaw[inside][:-1])
        body = [
            np.mean(c * velocity[:, 0] + s * velocity[:, 1]),
            np.mean(-s * velocity[:, 0] + c * velocity[:, 1]),
        ]
        wz = (yaw[inside][-1] - yaw[inside][0]) / (stamps[inside][-1] - stamps[inside][0])
        for measured, asked, floor in (
            (body[0], command[0], 0.05),
            (body[1], command[1], 0.05),
            (wz, command[2], 0.12),
        ):
            assert abs(measured - asked) <= max(0.3 * abs(asked), floor), (command, body, wz, messages)


MUJOCO = [Parameter("engine", Parameter.Type.STRING, "mujoco")]


@pytest.mark.parametrize("system", [MUJOCO], indirect=True, ids=["mujoco"])
def test_the_bridge_on_mujoco_walks_a_short_turn(system) -> None:
    """The second engine behind the same bridge (``-p engine:=mujoco``): the fast turn over ROS, in
    lock-step, to DONE without falling, one setpoint per control period."""
    from sim_bridge.mujoco_sim import MujocoRobot

    probe = system["probe"]
    assert isinstance(system["bridge"].robot, MujocoRobot)
    mark, heights_before = len(probe.status), len(probe.com_heights)
    probe.send()
    assert _wait_state(system, PlannerStatus.WALKING, mark, 10.0)
    assert _wait_state(system, PlannerStatus.DONE, mark, 120.0), probe.status[-3:]
    assert min(probe.com_heights[heights_before:]) > 0.75
    gaps = np.diff(np.array(probe.setpoints))
    assert len(gaps) > 1000 and np.mean(np.abs(gaps - 0.004) < 0.0005) >= 0.99


def test_a_fallen_robot_is_taken_back_only_after_its_pelvis_stayed_level_for_a_second() -> None:
    """A tumbling robot passes level in flight: level for a moment is not up again."""
    from irf_gait_ros.planning.session import FAULT, IDLE

    with ros_context() as (context, _executor):
        planner = PlannerNode(context=context)
        try:
            limit = planner.config.control.fall_tilt_rad
            planner.have_state = True  # as on_com_state sets it before it watches the tilt
            planner._watch_for_a_fall(0.9 * limit, 1.0)
            assert planner.session.state == IDLE and planner.falls == 0  # tilted, not fallen
            planner._watch_for_a_fall(1.2 * limit, 1.004)
            assert planner.session.state == FAULT and planner.falls == 1
            planner._recover_if_ready()  # as when com_state comes back after a silence
            assert planner.session.state == FAULT  # the robot still lies there
            for t in np.arange(1.008, 1.6, 0.004):  # level in flight for 0.6 s, then over again
                planner._watch_for_a_fall(0.1, float(t))
            planner._watch_for_a_fall(1.5, 1.604)
            for t in np.arange(1.608, 2.5, 0.004):
                planner._watch_for_a_fall(0.1, float(t))
            assert planner.session.state == FAULT and planner.falls == 1  # one fall, not yet up
            for t in np.arange(2.5, 2.7, 0.004):
                planner._watch_for_a_fall(0.1, float(t))
            assert planner.session.state == IDLE  # level for a second: commands again
        finally:
            planner.destroy_node()


def _started_nodes(executor, nodes) -> None:
    for node in nodes:
        executor.add_node(node)


def _walk_planner(context) -> PlannerNode:
    return PlannerNode(
        context=context, parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)]
    )


@pytest.mark.parametrize("by", ["turn_command", "walk goal"])
def test_a_walk_asked_for_before_the_robot_is_up_starts_when_it_takes_the_commands(by) -> None:
    """Sent before the robot is there, a turn_command (or a walk goal, accepted) is held, not walked
    alone on the states of a robot standing by (in lock-step they come by the wall clock, taken or
    not): the walk starts once the bridge has taken a command, and from its first cycle each state
    answers one; the goal succeeds."""
    from irf_gait_msgs.action import Walk
    from rclpy.action import ActionClient

    with ros_context() as (context, executor):
        planner, probe = _walk_planner(context), Probe(context)
        _started_nodes(executor, (EstimatorNode(context=context), planner, probe.node))
        walk = ActionClient(probe.node, Walk, "walk")
        assert spin_until(executor, lambda: probe.commands.get_subscription_count() > 0, 10.0)
        assert walk.wait_for_server(timeout_sec=10.0)
        mark = len(probe.status)
        if by == "turn_command":
            probe.send()
        else:
            fields = {k: v for k, v in FAST_TURN.items() if k != "model"}
            sent = walk.send_goal_async(Walk.Goal(**fields, model="irf"))
            assert spin_until(executor, sent.done, 10.0) and sent.result().accepted
        assert spin_until(executor, lambda: any("held until" in m for _, m in probe.status[mark:]), 5.0)
        bridge = BridgeNode(context=context)
        _started_nodes(executor, (bridge,))
        assert spin_until(executor, lambda: PlannerStatus.WALKING in probe.states_since(mark), 20.0)
        assert not bridge.standby and not planner.robot_standby
        assert spin_until(executor, lambda: PlannerStatus.DONE in probe.states_since(mark), 120.0)
        if by == "walk goal":
            result = sent.result().get_result_async()
            assert spin_until(executor, result.done, 10.0)
            assert result.result().result.success, result.result().result.message
        gaps = np.diff(np.array(probe.setpoints))
        assert len(gaps) > 1000 and np.all(np.abs(gaps - 0.004) < 1e-6), "a state the planner did not command"
        assert min(probe.com_heights) > 0.75


def test_a_walk_held_for_a_robot_that_takes_no_command_is_rejected_with_the_reason(monkeypatch) -> None:
    """The bridge does not hear the planner (its joint_commands remapped away): it stands by, and
    a walk held for it is REJECTED after ``HOLD_S``, the robot left standing."""
    import irf_gait_ros.ros.planner_node as planner_node

    monkeypatch.setattr(planner_node, "HOLD_S", 1.0)
    with ros_context() as (context, executor):
        deaf = BridgeNode(context=context, cli_args=["--ros-args", "-r", "joint_commands:=elsewhere"])
        planner, probe = _walk_planner(context), Probe(context)
        _started_nodes(executor, (deaf, EstimatorNode(context=context), planner, probe.node))
        assert spin_until(executor, lambda: planner.have_state and planner.robot_standby, 20.0)
        mark = len(probe.status)
        probe.send()
        assert spin_until(executor, lambda: PlannerStatus.REJECTED in probe.states_since(mark), 10.0)
        assert "the robot took no command in 1 s" in probe.status[-1][1]
        assert deaf.standby and not planner.session.walking
        assert PlannerStatus.WALKING not in probe.states_since(mark)
