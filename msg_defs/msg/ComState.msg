# Estimated centre-of-mass state of the robot (estimator -> planner, topic com_state; the
# simulator's ground truth on ground_truth/com_state, for evaluation only).

std_msgs/Header header              # stamp: time of the estimate; frame_id "world"
geometry_msgs/Point position        # m, COM position in the world frame (z up)
geometry_msgs/Vector3 velocity      # m/s, COM velocity in the world frame
# What the estimate stands on (the estimator's; zero on ground_truth/com_state):
geometry_msgs/Pose left_sole        # m and quaternion, estimated left sole centre pose, world frame
geometry_msgs/Pose right_sole       # m and quaternion, estimated right sole centre pose, world frame
float64 left_contact                # 0..1, the left foot's contact weight (0: in the air)
float64 right_contact               # 0..1, the right foot's contact weight
# The rest of the same cycle's readings, so that one message is the cycle's whole measurement (a
# consumer that falls behind takes the newest state whole, never a state of one cycle with an IMU
# reading of another): the estimator's from the hardware; on ground_truth/com_state, the
# simulator's pelvis and no wrenches.
geometry_msgs/Quaternion pelvis_orientation    # world <- pelvis: the IMU's attitude
geometry_msgs/Vector3 pelvis_angular_velocity  # rad/s, pelvis frame: the gyro
geometry_msgs/Wrench left_wrench               # N and N m: the left ankle F/T sensor, sole frame, about the sole centre
geometry_msgs/Wrench right_wrench              # N and N m: the right one (zero: in the air)
