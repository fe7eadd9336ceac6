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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.dynamics import SoleTargets, sole_loads

FloatArray = NDArray[np.float64]


def dcm(com: FloatArray, com_velocity: FloatArray, omega: float) -> FloatArray:
    """The LIP's divergent component of motion ``c + cdot / omega`` (xy, m)."""
    return np.asarray(com, float)[:2] + np.asarray(com_velocity, float)[:2] / omega


@dataclass(frozen=True)
class StabilizerOutput:
    zmp_cmd: FloatArray  # (2,) commanded ZMP, world, m (after clipping into the soles)
    dcm_error: FloatArray  # (2,) measured minus planned DCM, m
    cops: dict[str, FloatArray]  # side -> commanded centre of pressure (2,), world, feet with load
    shares: dict[str, float]  # side -> share of the vertical load
    clipped: bool
    force: FloatArray  # (2,) N, world: the horizontal force on the body that moves the ZMP so


def split_zmp(
    zmp: FloatArray,
    soles: SoleTargets,
    stance: str | None,
    half_size_m: tuple[float, float],
) -> tuple[dict[str, float], dict[str, FloatArray], FloatArray]:
    """Shares, each loaded foot's CoP clipped into its sole (``half_size_m``: half length, width),
    and the ZMP those CoPs make (world xy, m)."""
    loads = sole_loads(zmp, soles, stance, half_size_m)  # the feedforward's points, clipped the same
    shares = loads.share_of()
    cops = {
        side: np.asarray(soles[side][0], float)[:2] + loads.points[row]
        for row, side in enumerate(("left", "right"))
        if shares[side] > 0.0
    }
    total = sum((shares[side] * cop for side, cop in cops.items()), np.zeros(2))
    return shares, cops, total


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
        error = np.zeros(2)
        feedback = np.zeros(2)
        if dcm_measured is not None:
            error = np.asarray(dcm_measured, float)[:2] - np.asarray(dcm_plan, float)[:2]
        if self.enabled and dcm_measured is not None:
            feedback = self.k_p * error + self.k_i * self.integral
        wanted = np.asarray(zmp_plan, float)[:2] + feedback
        shares, cops, zmp_cmd = split_zmp(wanted, soles, stance, self.half_size)
        clipped = bool(np.linalg.norm(zmp_cmd - wanted) > 1e-6)
        if self.enabled and dcm_measured is not None and not clipped:
            self.integral = self.leak * self.integral + error * self.dt
        if not self.enabled:  # the plan is the command: the paper's open loop
            return StabilizerOutput(wanted, error, cops, shares, False, np.zeros(2))
        force = -self.stiffness_n_per_m * (zmp_cmd - np.asarray(zmp_plan, float)[:2])
        return StabilizerOutput(zmp_cmd, error, cops, shares, clipped, force)
