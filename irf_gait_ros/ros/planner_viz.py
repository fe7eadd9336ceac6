"""What the planner shows RViz (``config/irf_gait.rviz``): the MPC's predicted COM path and the
footprints around the current step with the current ZMP region (the AZR laid in the world)."""

from __future__ import annotations

from geometry_msgs.msg import Point, PoseStamped, Vector3
from nav_msgs.msg import Path
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from irf_gait_ros.config import RobotConfig
from irf_gait_ros.planning.azr import box_boundary
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.ros.common import point, yaw_quaternion

VIZ_FOOTHOLDS, VIZ_FOOTHOLDS_BEHIND = 12, 4  # footprints drawn: from 4 steps back, 12 in all
COLOURS = {"left": (0.2, 0.4, 1.0, 0.6), "right": (1.0, 0.3, 0.2, 0.6)}


def com_path(planner: TurningWalkPlanner, header: Header, com_height_m: float) -> Path:
    """The MPC's predicted COM over its horizon (world, m), at the COM height."""
    path = Path(header=header)
    for p in planner.predicted_com_world():
        path.poses.append(PoseStamped(header=header))
        path.poses[-1].pose.position = point([*p, com_height_m])
    return path


def footprints(planner: TurningWalkPlanner, header: Header, robot: RobotConfig) -> MarkerArray:
    """The footholds around the current step only (a long walk's hundred markers, converted and
    serialized in the planner's one thread, would hold its control cycle up for milliseconds), and
    the current ZMP region as points."""
    fs = planner.footsteps
    markers = MarkerArray()
    on_ground = [i for i, f in enumerate(fs.footholds) if f.t_start <= planner.t + 1e-9]
    first = max(0, (on_ground[-1] if on_ground else 0) - VIZ_FOOTHOLDS_BEHIND)
    markers.markers.append(Marker(ns="footprints", action=Marker.DELETEALL))
    for i, f in list(enumerate(fs.footholds))[first : first + VIZ_FOOTHOLDS]:
        m = Marker(ns="footprints", id=i, type=Marker.CUBE, action=Marker.ADD, header=header)
        m.pose.position = Point(x=f.x, y=f.y, z=0.005)
        m.pose.orientation = yaw_quaternion(f.yaw)
        m.scale = Vector3(x=robot.foot_length_m, y=robot.foot_width_m, z=0.01)
        m.color.r, m.color.g, m.color.b, m.color.a = COLOURS[f.side]
        markers.markers.append(m)
    k = min(planner.k, fs.support.size - 1)
    box = fs.path.to_world(*box_boundary(fs.zmp_lo[k], fs.zmp_hi[k]).T)
    azr = Marker(ns="azr", id=0, type=Marker.POINTS, action=Marker.ADD, header=header)
    azr.scale = Vector3(x=0.005, y=0.005, z=0.0)
    azr.color.g, azr.color.a = 1.0, 1.0
    azr.points = [Point(x=float(p[0]), y=float(p[1]), z=0.01) for p in box]
    markers.markers.append(azr)
    return markers
