"""What the planner shows RViz (``config/irf_gait.rviz``): the MPC's predicted COM path and the
footprints around the current step with the current ZMP region (the AZR laid in the world)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, Vector3
from nav_msgs.msg import Path
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from irf_gait_ros.config import RobotConfig
from irf_gait_ros.planning.azr import box_boundary
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.ros.common import yaw_quaternion

VIZ_FOOTHOLDS, VIZ_FOOTHOLDS_BEHIND = 12, 4  # footprints drawn: from 4 steps back, 12 in all
COLOURS = {"left": (0.2, 0.4, 1.0, 0.6), "right": (1.0, 0.3, 0.2, 0.6)}


class PlannerViz:
    """The two messages, made once and updated in place each time they are published: the planner
    builds them in its control cycle's thread, where 31 new poses and a dozen new markers cost 2 ms
    before their serialization (measured), and the footprints change only once a step."""

    def __init__(self, robot: RobotConfig, frame_id: str) -> None:
        self.robot = robot
        # One header for every pose and marker: its stamp is set once per publish.
        self.header = Header(frame_id=frame_id)
        self.path = Path(header=self.header)
        self.markers = MarkerArray()
        self._drawn: tuple[object, int] | None = None  # (footstep plan, first foothold) of the markers
        self._azr = Marker(ns="azr", id=0, type=Marker.POINTS, action=Marker.ADD, header=self.header)
        self._azr.scale = Vector3(x=0.005, y=0.005, z=0.0)
        self._azr.color.g, self._azr.color.a = 1.0, 1.0

    def com_path(self, planner: TurningWalkPlanner, stamp: Time) -> Path:
        """The MPC's predicted COM over its horizon (world, m), at the COM height."""
        predicted = planner.predicted_com_world()
        poses = self.path.poses
        if len(poses) != len(predicted):
            self.path.poses = poses = [PoseStamped(header=self.header) for _ in predicted]
        self.header.stamp = stamp
        height = self.robot.com_height_m
        for pose, (x, y) in zip(poses, predicted.tolist(), strict=True):
            position = pose.pose.position
            position.x, position.y, position.z = x, y, height
        return self.path

    def footprints(self, planner: TurningWalkPlanner, stamp: Time) -> MarkerArray:
        """The footholds around the current step only (a long walk's hundred markers, converted and
        serialized in the planner's one thread, would hold its control cycle up for milliseconds), and
        the current ZMP region as points."""
        fs = planner.footsteps
        on_ground = [i for i, f in enumerate(fs.footholds) if f.t_start <= planner.t + 1e-9]
        first = max(0, (on_ground[-1] if on_ground else 0) - VIZ_FOOTHOLDS_BEHIND)
        if self._drawn is None or self._drawn[0] is not fs or self._drawn[1] != first:
            self._drawn = (fs, first)  # the plan itself, not its id: a new plan may reuse an old id
            self.markers.markers = [Marker(ns="footprints", action=Marker.DELETEALL, header=self.header)]
            for i, f in list(enumerate(fs.footholds))[first : first + VIZ_FOOTHOLDS]:
                m = Marker(ns="footprints", id=i, type=Marker.CUBE, action=Marker.ADD, header=self.header)
                m.pose.position = Point(x=f.x, y=f.y, z=0.005)
                m.pose.orientation = yaw_quaternion(f.yaw)
                m.scale = Vector3(x=self.robot.foot_length_m, y=self.robot.foot_width_m, z=0.01)
                m.color.r, m.color.g, m.color.b, m.color.a = COLOURS[f.side]
                self.markers.markers.append(m)
            self.markers.markers.append(self._azr)
        k = min(planner.k, fs.support.size - 1)
        box = fs.path.to_world(*box_boundary(fs.zmp_lo[k], fs.zmp_hi[k]).T)
        self._azr.points = [Point(x=x, y=y, z=0.01) for x, y in np.asarray(box, float).tolist()]
        self.header.stamp = stamp
        return self.markers
