# One control-cycle setpoint of the walk (planner -> bridge and monitors, topic gait_setpoint),
# published once per 4 ms control cycle while walking.

uint8 DOUBLE = 0
uint8 LEFT = 1
uint8 RIGHT = 2

std_msgs/Header header                # stamp: time this setpoint is for; frame_id "world"
geometry_msgs/Point com               # m, planned COM position in the world frame (z = COM height)
geometry_msgs/Vector3 com_velocity    # m/s, planned COM velocity in the world frame
geometry_msgs/Point zmp               # m, planned ZMP in the world frame (z = 0, ground)
geometry_msgs/Point zmp_irf           # m, planned ZMP in the involute reference frame: x lateral (right), y forward (arc length)
geometry_msgs/Pose left_foot          # m and quaternion, left sole centre pose in the world frame
geometry_msgs/Pose right_foot         # m and quaternion, right sole centre pose in the world frame
uint8 support                         # which feet carry the robot: DOUBLE, LEFT or RIGHT
float64 alpha                         # rad, COM heading (tangent of the turning path) in the world frame
float64 dzmp                          # m, centrifugal ZMP shift of Eq 7, ydot^2 / (omega^2 r_c), >= 0
