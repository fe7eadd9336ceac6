"""sim_bridge: the PyBullet robot standing in for the BHR-6 hardware interface, and its ROS 2 node."""
