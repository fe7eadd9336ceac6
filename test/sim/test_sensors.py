"""The F/T sensor arithmetic of ``sim_bridge/sensors.py`` (compiled) against its formulas written
with numpy's cross products: the ground wrench on a foot, the wrench in the sole's axes, the ZMP."""

import numpy as np
import pinocchio as pin

from sim_bridge.sensors import ground_wrench, to_sole_frame, zmp_from_wrenches

RNG = np.random.default_rng(7)


def test_ground_wrench_is_the_foots_balance_about_the_sole_centre() -> None:
    for _ in range(20):
        fs, ms, origin, sole, com, acc = (RNG.normal(size=3) for _ in range(6))
        mass, gravity = 1.3, np.array([0.0, 0.0, -9.81])
        inertial = mass * (acc - gravity)
        expected_force = inertial - fs
        expected_moment = np.cross(com - sole, inertial) - ms - np.cross(origin - sole, fs)
        wrench = ground_wrench(fs, ms, origin, sole, mass, com, acc, gravity)
        assert np.allclose(wrench, np.concatenate([expected_force, expected_moment]), atol=1e-12)


def test_a_wrench_in_the_soles_axes_is_its_world_form_turned_back() -> None:
    for _ in range(20):
        rotation, wrench = pin.exp3(RNG.normal(size=3)), RNG.normal(size=6)
        seen = to_sole_frame(wrench, rotation)
        expected = np.concatenate([rotation.T @ wrench[:3], rotation.T @ wrench[3:]])
        assert np.allclose(seen, expected, atol=1e-12)


def test_the_zmp_is_where_the_ground_moment_has_no_horizontal_part_and_none_when_airborne() -> None:
    soles = np.array([[0.1, 0.1, 0.02], [-0.05, -0.1, 0.0]])
    wrenches = np.array([[1.0, -2.0, 300.0, 4.0, -6.0, 0.1], [0.5, 1.0, 200.0, -3.0, 2.0, 0.0]])
    zmp = zmp_from_wrenches(wrenches, soles)
    # The total moment about the ZMP (on z = 0) has no horizontal part.
    point = np.array([*zmp, 0.0])
    moment = sum(w[3:] + np.cross(s - point, w[:3]) for w, s in zip(wrenches, soles, strict=True))
    assert np.allclose(moment[:2], 0.0, atol=1e-9)
    # A foot below the contact threshold adds nothing; no foot loaded: no ZMP.
    lifted = wrenches.copy()
    lifted[1, 2] = 1.0
    assert np.allclose(zmp_from_wrenches(lifted, soles), zmp_from_wrenches(lifted[:1], soles[:1]))
    assert zmp_from_wrenches(np.zeros((2, 6)), soles) is None
