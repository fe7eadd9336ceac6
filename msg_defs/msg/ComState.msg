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
