"""The exact LIP discretisation (Eqs 5-9) and the centrifugal shift (Eq 7)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from irf_gait_ros.planning.lip import centrifugal_shift, discretize, divergent_component

OMEGA = np.sqrt(9.81 / 0.8)


def test_step_matches_the_closed_form_pendulum() -> None:
    # With p and d constant the COM is p + d + (c0 - p - d) cosh(wt) + cdot0/w sinh(wt).
    step = discretize(OMEGA, 0.04)
    c0, v0, p, d, h = 0.02, -0.1, 0.05, 0.03, 0.04
    c, v, p1 = step(np.array([c0, v0, p]), 0.0, d)
    e = c0 - p - d
    assert c == pytest.approx(p + d + e * np.cosh(OMEGA * h) + v0 / OMEGA * np.sinh(OMEGA * h), abs=1e-14)
    assert v == pytest.approx(e * OMEGA * np.sinh(OMEGA * h) + v0 * np.cosh(OMEGA * h), abs=1e-13)
    assert p1 == p


def test_step_with_zmp_velocity_matches_integration() -> None:
    step = discretize(OMEGA, 0.04)
    u, d = 0.7, -0.02
    s0 = np.array([0.01, 0.2, -0.03])

    def rhs(_t, s):
        return [s[1], OMEGA**2 * (s[0] - s[2] - d), u]

    ref = solve_ivp(rhs, (0, 0.04), s0, rtol=1e-12, atol=1e-14).y[:, -1]
    assert np.allclose(step(s0, u, d), ref, atol=1e-11)


def test_divergent_component_obeys_eq12() -> None:
    step = discretize(OMEGA, 1e-4)
    s = np.array([0.0, 0.3, 0.05])
    xu0 = divergent_component(s[0], s[1], OMEGA)
    s1 = step(s, 0.0, 0.0)
    xu1 = divergent_component(s1[0], s1[1], OMEGA)
    assert (xu1 - xu0) / 1e-4 == pytest.approx(OMEGA * (xu0 - s[2]), rel=1e-3)


def test_centrifugal_shift_is_v2h_over_gr_towards_the_centre() -> None:
    v, r = 0.55, 0.67
    # Right turn: the centre is at +x. The outward force acts like a ZMP moved towards the centre.
    right = centrifugal_shift(v, -1 / r, OMEGA)
    left = centrifugal_shift(v, 1 / r, OMEGA)
    assert right == pytest.approx(v**2 * 0.8 / (9.81 * r))
    assert left == -right
    assert centrifugal_shift(v, 0.0, OMEGA) == 0.0
