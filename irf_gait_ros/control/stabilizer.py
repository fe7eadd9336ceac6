"""The DCM stabilizer: the commanded ZMP is the planned one plus feedback of the DCM error.

The MPC's plan runs open loop from its own LIP state, as the anchors' do (lipm_walking_controller,
BaselineWalkingController); this module closes the loop around it. With the divergent component
of motion (DCM, capture point) of the LIP (Eq 5, ``cddot = omega^2 (c - p)``)

    xi = c + cdot / omega                                       (m; omega = sqrt(g / h), 1/s)

the LIP's DCM obeys ``xidot = omega (xi - p)``. Commanding

    p_cmd = p_plan + k_p (xi - xi_plan) + k_i integral(xi - xi_plan) dt

makes the DCM error ``e`` decay as ``edot = -omega (k_p - 1) e`` (Englsberger et al. 2015; Murooka's
BaselineWalkingController, whose k_p is 2): ``k_p > 1`` is required. The integral leaks with time
constant ``dcm_integral_leak_s`` and stops while the command is clipped (no wind-up).

The commanded ZMP must lie in the support polygon. It is split between the feet as the feedforward
splits the planned one (``dynamics.support_shares``: all on the stance foot; in double support by
where it falls between the soles), and each foot's centre of pressure is clipped into its sole, a
margin inside the edges. The commanded ZMP reported is what those clipped CoPs add up to. Frames:
world axes, m; the measured DCM is the estimate placed on the planned footholds
(``on_plan.point_on_plan``), so a drift of the robot over the floor is not an error to correct.

How the robot realizes it (measured on the simulated BHR-6, README "The stabilizer"): the ZMP moves
by ``dp`` when the ground pushes the body with the horizontal force ``f = -m omega^2 dp`` (Eq 5), so
the whole-body controller puts that force on the pelvis through the stance legs' torques
(``whole_body.finish``), split between the feet by the load shares, beside its COM velocity damping.
Two other realizations were measured and dropped: torque-controlled stance ankles (the CoP followed
the command within 1 cm, but the position-servoed hips and knees then fight the body's motion in
double support, and the walk fell) and moving the IK's COM target along the commanded ZMP's LIP (it
gives way to a push and cannot come back while the ZMP is clipped: a 15 N s push felled it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.compiled import kernel
from irf_gait_ros.config import Config
from irf_gait_ros.robot.dynamics import STANCE_CODE, SoleTargets, sole_arrays, sole_loads_into

FloatArray = NDArray[np.float64]
_NO_DCM = np.zeros(2)  # the measured DCM's place when there is none


def dcm(com: FloatArray, com_velocity: FloatArray, omega: float) -> FloatArray:
    """The LIP's divergent component of motion ``c + cdot / omega`` (xy, m)."""
    return np.asarray(com, float)[:2] + np.asarray(com_velocity, float)[:2] / omega


class StabilizerOutput(NamedTuple):  # a named tuple: made every control cycle (see MpcSolution)
    zmp_cmd: FloatArray  # (2,) commanded ZMP, world, m (after clipping into the soles)
    dcm_error: FloatArray  # (2,) measured minus planned DCM, m
    cops: dict[str, FloatArray]  # side -> commanded centre of pressure (2,), world, feet with load
    shares: dict[str, float]  # side -> share of the vertical load
    clipped: bool
    force: FloatArray  # (2,) N, world: the horizontal force on the body that moves the ZMP so


@kernel("b1(f8[:], f8[:], f8[:], b1, b1, f8[:, ::1], f8[::1], i8, " + "f8, " * 7 + "f8[::1], f8[:, ::1])")
def _stabilize(
    zmp_plan: FloatArray, dcm_plan: FloatArray, dcm_measured: FloatArray, measured: bool, enabled: bool,
    sole_xyz: FloatArray, sole_yaw: FloatArray, stance: int, half_x: float, half_y: float, k_p: float,
    k_i: float, leak: float, dt: float, stiffness_n_per_m: float, integral: FloatArray, out: FloatArray,
) -> bool:  # fmt: skip
    """``DcmStabilizer.update`` on arrays (the module docstring): the integral (2,) is updated in
    place and ``out`` (6, 2) gets the commanded ZMP, the DCM error, each foot's commanded CoP (rows
    left, right; world xy, m), the load shares and the force (N). Returns whether the command was
    clipped (always False when not ``enabled``, where the plan is the command)."""
    error, feedback = np.zeros(2), np.zeros(2)
    if measured:
        error[:] = dcm_measured[:2] - dcm_plan[:2]
        if enabled:
            feedback[:] = k_p * error + k_i * integral
    wanted = zmp_plan[:2] + feedback
    shares, points, wrenches = out[4], np.empty((2, 2)), np.empty((2, 6))
    sole_loads_into(
        wanted, np.zeros(2), sole_xyz, sole_yaw, stance, half_x, half_y, 0.0, 0.0, shares, points, wrenches
    )
    zmp_cmd = np.zeros(2)
    for side in range(2):  # the ZMP the clipped CoPs of the loaded feet make
        out[2 + side] = sole_xyz[side, :2] + points[side]
        if shares[side] > 0.0:
            zmp_cmd += shares[side] * out[2 + side]
    out[1] = error
    if not enabled:
        out[0], out[5] = wanted, 0.0
        return False
    miss = zmp_cmd - wanted
    clipped = math.sqrt(miss[0] * miss[0] + miss[1] * miss[1]) > 1e-6
    if measured and not clipped:  # no wind-up while clipped
        integral[:] = leak * integral + error * dt
    out[0] = zmp_cmd
    out[5] = -stiffness_n_per_m * (zmp_cmd - zmp_plan[:2])
    return clipped


class DcmStabilizer:
    """DCM PI feedback on the planned ZMP, clipped into the soles, every control cycle."""

    def __init__(self, config: Config) -> None:
        control = config.control
        self.enabled = control.stabilizer
        self.omega = config.robot.omega
        self.dt = config.mpc.control_period_s
        self.k_p = control.dcm_gain
        self.k_i = control.dcm_integral_gain
        self.leak = math.exp(-self.dt / control.dcm_integral_leak_s)
        margin = control.stabilizer_sole_margin_m
        robot = config.robot
        self.half_size = (robot.foot_length_m / 2 - margin, robot.foot_width_m / 2 - margin)
        self.stiffness_n_per_m = robot.mass_kg * self.omega**2  # f = -m omega^2 dp (Eq 5)
        self.integral = np.zeros(2)

    def reset(self) -> None:
        self.integral = np.zeros(2)

    def update(
        self,
        zmp_plan: FloatArray,
        dcm_plan: FloatArray,
        dcm_measured: FloatArray | None,
        soles: SoleTargets,
        stance: str | None,
    ) -> StabilizerOutput:
        """The commanded ZMP of this cycle; the planned one (clipped) without a measurement."""
        xyz, yaws = sole_arrays(soles)
        out = np.empty((6, 2))
        measured = dcm_measured is not None
        clipped = _stabilize(
            np.asarray(zmp_plan, float), np.asarray(dcm_plan, float),
            np.asarray(dcm_measured, float) if measured else _NO_DCM, measured, self.enabled, xyz,
            yaws, STANCE_CODE[stance], *self.half_size, self.k_p,
            self.k_i, self.leak, self.dt, self.stiffness_n_per_m, self.integral, out,
        )  # fmt: skip
        shares = {"left": float(out[4, 0]), "right": float(out[4, 1])}
        cops = {side: out[2 + row] for row, side in enumerate(("left", "right")) if shares[side] > 0.0}
        return StabilizerOutput(out[0], out[1], cops, shares, bool(clipped), out[5])
