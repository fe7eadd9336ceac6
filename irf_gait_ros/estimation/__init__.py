"""The robot's state estimation: pure (numpy, Pinocchio), no ROS."""
