"""irf_gait_ros: turning-walk generation in the involute reference frame (IRF).

The numerical core (frames, LIP models, MPC, footsteps and AZR) is pure numpy/scipy/proxsuite and
imports no rclpy; the ROS 2 nodes wire it to topics.
"""

__version__ = "0.1.0"
