"""The legs' angular momentum about the COM, and the ZMP offset it makes, along a footstep plan.

The LIP (Eq 5) puts the whole mass at the COM. A walking robot's legs move relative to it: the
swing leg sweeps forward below the COM, the stance leg sweeps back, and the upper body moves against
both so that the COM stays where the plan puts it. Their centroidal angular momentum ``L`` (kg m^2/s)
moves the ZMP away from the LIP's (Kajita et al. 2003, the ZMP of a multi-body system at constant
COM height ``h``):

    p_x = c_x - (h / g) cddot_x - Ldot_y / (m g),    p_y = c_y - (h / g) cddot_y + Ldot_x / (m g)

so the pendulum moves as if its ZMP were at ``p + d`` with ``d = (Ldot_y, -Ldot_x) / (m g)`` (m), the
same form as Eq 6's centrifugal shift (``lip.py``). On the simulated BHR-6 at 2 km/h ``|d|`` is some
5 cm RMS, and the measured ZMP error of a walk planned without it correlates with it at 0.82 (README).
The shift is known in advance from the footstep plan, so the MPC can plan with it: the ZMP it plans
is then the one the robot's feet must produce, and the COM moves so that the legs' swing is carried.

The legs are modelled from the robot description's figures (``config.sim``): each is a hip point
that moves with the COM (at ``mpc.hip_height_m``, ``robot.hip_width_m`` apart), an ankle above the
planned sole, a knee where two equal segments meet (bent forward), and point masses at the thigh's
and shank's midpoints, the ankle and the foot. The rest of the body is one point mass that moves
against the legs to keep the COM on the plan. Units: m, kg, s; world axes; returned in the IRF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from irf_gait_ros.config import Config
from irf_gait_ros.planning.footsteps import FootstepPlan, smoothing_reach_samples

FloatArray = NDArray[np.float64]


def _knees(hip: FloatArray, ankle: FloatArray, segment_m: float, heading: FloatArray) -> FloatArray:
    """Knee positions (n, 3) of legs with two ``segment_m`` links, bent toward the heading."""
    axis = hip - ankle
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    unit = axis / np.maximum(length, 1e-9)
    forward = np.stack([np.cos(heading), np.sin(heading), np.zeros_like(heading)], axis=1)
    bend = forward - np.sum(forward * unit, axis=1, keepdims=True) * unit
    bend /= np.maximum(np.linalg.norm(bend, axis=1, keepdims=True), 1e-9)
    depth = np.sqrt(np.maximum(segment_m**2 - (length / 2) ** 2, 0.0))
    return (hip + ankle) / 2 + depth * bend


@dataclass(frozen=True)
class MomentumShift:
    """``d`` per timeline sample (the padding included), m."""

    world: FloatArray  # (n, 2) world X, Y
    irf: FloatArray  # (n, 2) IRF [lateral (right), forward] at the reference COM's heading

    @classmethod
    def none(cls, samples: int) -> MomentumShift:
        return cls(np.zeros((samples, 2)), np.zeros((samples, 2)))


def leg_momentum_shift(footsteps: FootstepPlan, config: Config) -> MomentumShift:
    """The legs' ZMP shift ``d`` along the plan (see the module docstring), made once per plan and
    configuration (0.15 s for a 104-step walk) and read-only after."""
    # (by equality: a plan that came from another process carries its own copy of the config)
    cached = footsteps._leg_momentum
    if cached is not None and (cached[0] is config or cached[0] == config):
        return cached[1]
    before, footsteps._momentum_before = footsteps._momentum_before, None
    if before is not None and (before[0][0] is config or before[0][0] == config):
        # A changed walk (``replan_footsteps``): the plan it changes is the same before ``first``.
        (_, earlier), first = before
        later = _leg_momentum_shift(footsteps, config, first)
        shift = MomentumShift(
            np.concatenate([earlier.world[:first], later.world]),
            np.concatenate([earlier.irf[:first], later.irf]),
        )
    else:
        shift = _leg_momentum_shift(footsteps, config)
    footsteps._leg_momentum = (config, shift)
    return shift


def _leg_momentum_shift(footsteps: FootstepPlan, config: Config, first: int = 0) -> MomentumShift:
    """The shift from sample ``first`` on: computed from as many samples before it as the smoothing
    and the two differences reach (so the same values as from the start), not from the start."""
    dt = footsteps.dt
    robot, sim = config.robot, config.sim
    path = footsteps.path
    sigma = 1.0 / (robot.omega * dt)
    start = max(first - smoothing_reach_samples(config), 0)
    n = footsteps.support.size - start
    # The reference COM: on the path, at the arc length of the ZMP reference (the footholds'
    # staircase) smoothed over the LIP's own time constant 1/omega, as the COM rounds it. It is tied
    # to the footholds, so a plan changed mid-walk gets the same as a plan made whole.
    arc = gaussian_filter1d(footsteps.zmp_ref[start:, 1], sigma, mode="nearest")
    path_heading = path.heading(arc)
    # The legs hang about the body, which faces the path heading less the walk angle (0 on the
    # paper's walks; sideways, backward and in place it is not the path's).
    heading = path_heading - footsteps.body_offsets()[start:]
    com = np.zeros((n, 3))
    com[:, :2] = path.to_world(np.zeros(n), arc)
    com[:, 2] = robot.com_height_m
    right = np.stack([np.sin(heading), -np.cos(heading), np.zeros(n)], axis=1)
    segment = 0.5 * (sim.thigh_length_m + sim.shank_length_m)
    points, masses = [], []
    for sign, side in ((-1.0, "left"), (1.0, "right")):
        sole = footsteps.foot_trajectory(side)[0][start:]
        hip = com + sign * 0.5 * robot.hip_width_m * right
        hip[:, 2] = config.mpc.hip_height_m
        ankle = sole + np.array([0.0, 0.0, sim.ankle_height_m])
        knee = _knees(hip, ankle, segment, heading)
        foot = sole + np.array([0.0, 0.0, 0.5 * sim.ankle_height_m])
        points += [(hip + knee) / 2, (knee + ankle) / 2, ankle, foot]
        masses += [sim.thigh_mass_kg, sim.shank_mass_kg, sim.joint_link_mass_kg, sim.foot_mass_kg]
    m = np.array(masses)
    rho = np.stack(points) - com[None]  # (links, n, 3), relative to the COM
    rest = robot.mass_kg - m.sum()
    rho_rest = -np.einsum("l,lnk->nk", m, rho) / rest  # the upper body keeps the COM on the plan
    rho = np.concatenate([rho, rho_rest[None]])
    m = np.append(m, rest)
    rho_dot = np.gradient(rho, dt, axis=1)
    momentum = np.einsum("l,lnk->nk", m, np.cross(rho, rho_dot))
    rate = np.gradient(momentum, dt, axis=0)
    shift_world = np.stack([rate[:, 1], -rate[:, 0]], axis=1) / (robot.mass_kg * robot.gravity_mps2)
    # In the IRF: across and along the path.
    forward = np.stack([np.cos(path_heading), np.sin(path_heading)], axis=1)
    path_right = np.stack([np.sin(path_heading), -np.cos(path_heading)], axis=1)
    lateral = np.sum(shift_world * path_right, axis=1)
    along = np.sum(shift_world * forward, axis=1)
    keep = first - start
    return MomentumShift(shift_world[keep:], np.stack([lateral, along], axis=1)[keep:])
