"""`irf-gait sim --bag DIR`: the offline closed loop's record as a rosbag2 (MCAP), with the topics,
types and frames the nodes publish, so a walk simulated without ROS opens in ``ros2 bag``, Foxglove
and PlotJuggler beside one recorded from the nodes (``ros/recorder.py``).

Written with ``rosbags`` (no rclpy needed), stamped with the simulation's time (one message per
topic and control cycle):

- ``gait_setpoint`` (irf_gait_msgs/GaitSetpoint): the plan's COM, its velocity, the ZMP (world and
  IRF), the soles, the support, alpha and dzmp;
- ``com_state`` (irf_gait_msgs/ComState): the estimator's COM and velocity, world (the sole poses
  and contact weights are not in the offline log: zero; nor the pelvis: NaN);
- ``ground_truth/com_state`` (irf_gait_msgs/ComState): the simulator's COM and velocity;
- ``zmp_measured``, ``zmp_commanded`` (geometry_msgs/PointStamped): the F/T ZMP and the
  stabilizer's commanded ZMP, world;
- ``foot_wrench/left``, ``foot_wrench/right`` (geometry_msgs/WrenchStamped): the ground's wrench on
  the foot, world axes (frame ``world``).

The nodes publish the foot wrenches in the sole frames, as the sensors give them; the offline log
has them in world axes, and the frame id says so.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from irf_gait_ros.ros.bag_types import check_new_bag_folder, typestore_with_our_messages
from irf_gait_ros.tools.sim_run import SimResult

FRAME = "world"


def write_sim_bag(result: SimResult, path: Path) -> dict[str, int]:
    """Write ``result``'s log into the new folder ``path``; returns the message count per topic."""
    path = check_new_bag_folder(path)
    ts = typestore_with_our_messages()
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Point, Vector3, Quaternion = (
        T["geometry_msgs/msg/Point"],
        T["geometry_msgs/msg/Vector3"],
        T["geometry_msgs/msg/Quaternion"],
    )
    Pose, Wrench = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Wrench"]
    PointStamped, WrenchStamped = T["geometry_msgs/msg/PointStamped"], T["geometry_msgs/msg/WrenchStamped"]
    GaitSetpoint, ComState = T["irf_gait_msgs/msg/GaitSetpoint"], T["irf_gait_msgs/msg/ComState"]
    log, height = result.log, result.config.robot.com_height_m

    def point(v) -> object:
        v = [float(x) if math.isfinite(x) else math.nan for x in v] + [0.0] * (3 - len(v))
        return Point(x=v[0], y=v[1], z=v[2])

    def vector(v) -> object:
        p = point(v)
        return Vector3(x=p.x, y=p.y, z=p.z)

    def pose(centre, yaw: float) -> object:
        q = Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return Pose(position=point(centre), orientation=q)

    def no_sole() -> object:
        return Pose(position=point([0.0]), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))

    counts: dict[str, int] = {}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections: dict[str, object] = {}

        def write(topic: str, msg: object, t_ns: int) -> None:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msg.__msgtype__, typestore=ts)
            writer.write(connections[topic], t_ns, ts.serialize_cdr(msg, msg.__msgtype__))
            counts[topic] = counts.get(topic, 0) + 1

        for i, t in enumerate(log.t):
            t_ns = round(t * 1e9)
            header = Header(
                stamp=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000), frame_id=FRAME
            )
            soles = log.soles_plan[i]
            write(
                "/gait_setpoint",
                GaitSetpoint(
                    header=header,
                    com=point([*log.com_ref[i], height]),
                    com_velocity=vector(log.com_vel_ref[i]),
                    zmp=point(log.zmp_ref[i]),
                    zmp_irf=point(log.zmp_ref_irf[i]),
                    left_foot=pose(*soles["left"]),
                    right_foot=pose(*soles["right"]),
                    support=log.support_code[i],
                    alpha=log.alpha[i],
                    dzmp=log.dzmp[i],
                ),
                t_ns,
            )
            for topic, com, vel in (
                ("/com_state", log.com_est[i], log.com_vel_est[i]),
                ("/ground_truth/com_state", log.com[i], log.com_vel[i]),
            ):
                if np.all(np.isfinite(com)):
                    state = ComState(
                        header=header,
                        position=point(com),
                        velocity=vector(vel),
                        left_sole=no_sole(),
                        right_sole=no_sole(),
                        left_contact=0.0,
                        right_contact=0.0,
                        # Not in the offline log: the wrenches are on foot_wrench/<side>.
                        pelvis_orientation=Quaternion(x=math.nan, y=math.nan, z=math.nan, w=math.nan),
                        pelvis_angular_velocity=vector([math.nan] * 3),
                        left_wrench=Wrench(force=vector([0.0] * 3), torque=vector([0.0] * 3)),
                        right_wrench=Wrench(force=vector([0.0] * 3), torque=vector([0.0] * 3)),
                    )
                    write(topic, state, t_ns)
            for topic, zmp in (("/zmp_measured", log.zmp_meas[i]), ("/zmp_commanded", log.zmp_cmd[i])):
                if np.all(np.isfinite(zmp)):
                    write(topic, PointStamped(header=header, point=point(zmp)), t_ns)
            for side, values in (("left", log.wrench_left[i]), ("right", log.wrench_right[i])):
                w = Wrench(force=vector(values[:3]), torque=vector(values[3:]))
                write(f"/foot_wrench/{side}", WrenchStamped(header=header, wrench=w), t_ns)
    return counts
