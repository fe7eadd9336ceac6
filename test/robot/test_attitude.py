"""A rotation's quaternion by Pinocchio, without the leak of ``pin.Quaternion(R)``."""

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from irf_gait_ros.robot.attitude import quaternion_xyzw


def _resident_kb() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def test_the_quaternion_is_the_rotations_for_any_attitude() -> None:
    rotations = Rotation.random(500, random_state=7)
    for rotation in rotations:
        q = quaternion_xyzw(rotation.as_matrix())
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        # The same rotation (a quaternion and its negative are one rotation).
        back = pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()
        assert np.allclose(back, rotation.as_matrix(), atol=1e-12)
    assert np.allclose(quaternion_xyzw(np.eye(3)), [0.0, 0.0, 0.0, 1.0])


def test_converting_leaves_no_memory_behind() -> None:
    """200,000 conversions: pin.Quaternion(R) keeps 80 B of each (16 MB); this keeps nothing."""
    rotation = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_matrix()
    for _ in range(1000):
        quaternion_xyzw(rotation)
    before = _resident_kb()
    for _ in range(200_000):
        quaternion_xyzw(rotation)
    assert _resident_kb() - before < 2000  # kB: a fraction of the 16 MB a leak of 80 B a call makes
