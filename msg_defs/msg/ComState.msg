# Estimated centre-of-mass state of the robot (bridge -> planner, topic com_state).

std_msgs/Header header              # stamp: time of the estimate; frame_id "world"
geometry_msgs/Point position        # m, COM position in the world frame (z up)
geometry_msgs/Vector3 velocity      # m/s, COM velocity in the world frame
