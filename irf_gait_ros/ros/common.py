"""What every node shares: QoS profiles, stamps, and message <-> numpy conversions."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3, Wrench
from numpy.typing import NDArray
from rclpy.action import ActionClient, ActionServer
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from sensor_msgs.msg import Imu
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.interface import CommandPreview, ImuReading, JointCommand, PelvisState

FloatArray = NDArray[np.float64]

RELIABLE = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
# The newest state only: a node that fell behind (a loaded machine, in real time) takes the latest
# reading instead of working off a backlog of stale ones; in lock-step nothing is ever dropped.
NEWEST = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE)
# A recorder's subscriptions (the bag's, the demo's raw ones): deep enough that a moment's hold-up
# of the recording process loses nothing (depth 10 lost 100 setpoints of the demo's first walk).
RECORDING = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=10, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL
)


def destroy_action_endpoints(node: Node) -> None:
    """Destroy ``node``'s action servers and clients (call it before ``destroy_node``; twice is
    harmless). rclpy's ``destroy_node`` leaves them to the garbage collector, and one finalized
    after its context had shut down made Fast DDS wait for the participant's stopped event thread
    forever (``rcl_action_server_fini``: a test suite hung)."""
    for waitable in list(node.waitables):
        if isinstance(waitable, ActionClient | ActionServer):
            waitable.destroy()


def stamp_of(seconds: float) -> Time:
    """A builtin_interfaces/Time for ``seconds`` (rounded to the nanosecond, carry included)."""
    total = round(seconds * 1e9)
    return Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def seconds_of(stamp: Time | Duration) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


# The ``set_*`` helpers fill a message a node keeps and sends every cycle, in place: a message made
# anew each time (rclpy's generated constructors make every nested default first) cost 85 us for a
# ComState, against 9 us filled; the robot's three nodes send ten such messages a cycle.
def set_xyz(msg: Point | Vector3, xyz: FloatArray) -> None:
    """``msg``'s x, y, z from ``xyz`` (up to 3 values; the missing ones 0)."""
    if len(xyz) == 3:
        msg.x, msg.y, msg.z = float(xyz[0]), float(xyz[1]), float(xyz[2])
    else:
        msg.x, msg.y, msg.z = [float(a) for a in xyz] + [0.0] * (3 - len(xyz))


def set_quaternion(msg: Quaternion, rotation: FloatArray) -> None:
    """``msg`` as the unit quaternion of the rotation matrix ``rotation``."""
    msg.x, msg.y, msg.z, msg.w = (float(v) for v in quaternion_xyzw(rotation))


def set_pose(msg: Pose, position: FloatArray, rotation: FloatArray) -> None:
    set_xyz(msg.position, position)
    set_quaternion(msg.orientation, rotation)


def set_sole_pose(msg: Pose, position: FloatArray, yaw: float) -> None:
    set_xyz(msg.position, position)
    q = msg.orientation
    q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def set_wrench(msg: Wrench, values: FloatArray) -> None:
    """``msg`` from ``[fx, fy, fz, tx, ty, tz]``."""
    set_xyz(msg.force, values[:3])
    set_xyz(msg.torque, values[3:])


def point(xyz: FloatArray) -> Point:
    msg = Point()
    set_xyz(msg, xyz)
    return msg


def vector(xyz: FloatArray) -> Vector3:
    msg = Vector3()
    set_xyz(msg, xyz)
    return msg


def array_of(msg: Point | Vector3) -> FloatArray:
    return np.array([msg.x, msg.y, msg.z])


def yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def yaw_of(q: Quaternion) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def sole_pose(position: FloatArray, yaw: float) -> Pose:
    msg = Pose()
    set_sole_pose(msg, position, yaw)
    return msg


def wrench(values: FloatArray) -> Wrench:
    """``[fx, fy, fz, tx, ty, tz]`` as a geometry_msgs/Wrench."""
    msg = Wrench()
    set_wrench(msg, values)
    return msg


def wrench_array(msg: Wrench) -> FloatArray:
    return np.concatenate([array_of(msg.force), array_of(msg.torque)])


def set_imu_reading(imu: Imu, reading: ImuReading) -> None:
    """``imu`` (sensor_msgs/Imu) as an IMU reading: orientation, body-frame rate, specific force."""
    set_quaternion(imu.orientation, reading.orientation)
    set_xyz(imu.angular_velocity, reading.angular_velocity)
    set_xyz(imu.linear_acceleration, reading.linear_acceleration)


def imu_reading_msg(reading: ImuReading) -> Imu:
    """An IMU reading as sensor_msgs/Imu (orientation, body-frame rate, specific force)."""
    imu = Imu()
    set_imu_reading(imu, reading)
    return imu


def imu_reading_of(imu: Imu) -> ImuReading | None:
    """A sensor_msgs/Imu as an ImuReading; None when it is not finite or not set."""
    q = imu.orientation
    values = [q.x, q.y, q.z, q.w, *array_of(imu.angular_velocity), *array_of(imu.linear_acceleration)]
    if not all(math.isfinite(v) for v in values) or not any(values[:4]):
        return None
    rotation = pin.Quaternion(q.w, q.x, q.y, q.z).normalized().toRotationMatrix()
    return ImuReading(rotation, array_of(imu.angular_velocity), array_of(imu.linear_acceleration))


def rotation_quaternion(rotation: FloatArray) -> Quaternion:
    msg = Quaternion()
    set_quaternion(msg, rotation)
    return msg


def pose_of(position: FloatArray, rotation: FloatArray) -> Pose:
    msg = Pose()
    set_pose(msg, position, rotation)
    return msg


def pose_arrays(pose: Pose) -> tuple[FloatArray, FloatArray]:
    """A geometry_msgs/Pose as (position (3,), rotation (3, 3))."""
    q = pose.orientation
    quat = pin.Quaternion(q.w, q.x, q.y, q.z)
    rotation = quat.normalized().toRotationMatrix() if quat.norm() > 0 else np.eye(3)
    return array_of(pose.position), rotation


def pelvis_of(orientation: Quaternion, angular_velocity_pelvis: Vector3) -> PelvisState | None:
    """An IMU's attitude and body-frame rate (as in sensor_msgs/Imu) as a world-axes PelvisState;
    None when not finite or not set."""
    q, w = orientation, angular_velocity_pelvis
    values = [q.x, q.y, q.z, q.w, w.x, w.y, w.z]
    if not all(math.isfinite(v) for v in values) or not any(values[:4]):
        return None
    rotation = pin.Quaternion(q.w, q.x, q.y, q.z).normalized().toRotationMatrix()
    return PelvisState(rotation, rotation @ np.array(values[4:]))


def trajectory_msg(names: list[str], preview: CommandPreview, stamp: Time) -> JointTrajectory:
    """A command preview as trajectory_msgs/JointTrajectory: the header stamps its first point
    (the cycle's command), each point's ``time_from_start`` its offset from it."""
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp = stamp
    for t, command in zip(preview.times_s, preview.commands, strict=True):
        nanoseconds = round(t * 1e9)
        msg.points.append(
            JointTrajectoryPoint(
                positions=command.positions.tolist(),
                velocities=command.velocities.tolist(),
                effort=command.efforts.tolist(),
                time_from_start=Duration(
                    sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000
                ),
            )
        )
    return msg


def preview_of(msg: JointTrajectory, names: list[str]) -> tuple[float, CommandPreview] | str:
    """The preview in ``msg`` with the joints in ``names`` order and its start stamp (s), or why it
    cannot be one: a joint missing or unknown, points of the wrong length, times not increasing."""
    if sorted(msg.joint_names) != sorted(names) or len(set(msg.joint_names)) != len(names):
        return "joint_trajectory must name each joint once"
    if not msg.points:
        return "joint_trajectory has no point"
    order = [msg.joint_names.index(n) for n in names]
    n = len(names)
    times, commands = [], []
    for point_msg in msg.points:
        if len(point_msg.positions) != n or len(point_msg.velocities) != n or len(point_msg.effort) != n:
            return "each point needs positions, velocities and efforts for every joint"
        t = seconds_of(point_msg.time_from_start)
        if times and t <= times[-1]:
            return "point times must increase"
        times.append(t)
        commands.append(
            JointCommand(
                np.asarray(point_msg.positions, float)[order],
                np.asarray(point_msg.velocities, float)[order],
                np.asarray(point_msg.effort, float)[order],
            )
        )
    return seconds_of(msg.header.stamp), CommandPreview(tuple(times), tuple(commands))
