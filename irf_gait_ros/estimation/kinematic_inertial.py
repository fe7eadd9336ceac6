"""The floating base and the COM from the IMU and the leg kinematics, anchored at the stance feet.

The robot has no sensor of its position: encoders, a pelvis IMU and two ankle F/T sensors. The de
facto standard estimate (mc_rtc's KinematicInertial, Xinjilefu 2015) is used:

1. Attitude: the IMU's orientation ``R`` (world <- pelvis).
2. Contacts: ``contact.py`` (F/T normal force, hysteresis, weights).
3. Position: with the joint angles and ``R``, forward kinematics gives each sole relative to the
   pelvis, ``r_i``. A foot that touches down is anchored where the estimate puts it then, on the
   floor (``z = 0``); while it stays down, the pelvis is where its anchored soles say,
   ``p = sum_i w_i (a_i - r_i)`` (weights of ``contact.py``).
4. Velocity: a sole in contact does not move, so the pelvis velocity ``v`` solves
   ``J_lin,i [v, omega, qdot] = 0`` (its sole Jacobian's linear rows; ``omega`` the gyro, ``qdot``
   the encoders' rates), weighted least squares over the contacts.
5. COM and its velocity: Pinocchio's ``centerOfMass`` of ``(q, v)``, i.e. the COM Jacobian; the
   velocity low-passed with ``estimation.com_velocity_time_constant_s`` (the encoders' rate noise).

It drifts over the floor as a walking robot's odometry does (each touch-down anchors the foot where
the estimate is then), and it does not drift while both feet stay down. World frame: the odometry
frame, which at the first reading puts the soles' midpoint at the origin on the floor (the plan's
frame at the start of the first walk). Units: m, rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.estimation.contact import ContactDetector
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import SIDES
from irf_gait_ros.robot.interface import PelvisState, SensorReadings
from irf_gait_ros.robot.model import floating_base_model, joint_indices

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Estimate:
    """The robot's state as its own sensors give it (odometry world frame)."""

    t: float
    base_position: FloatArray  # (3,) m, pelvis frame origin
    base_rotation: FloatArray  # (3, 3)
    base_velocity: FloatArray  # (3,) m/s, world axes
    base_angular_velocity: FloatArray  # (3,) rad/s, world axes
    com: FloatArray  # (3,) m
    com_velocity: FloatArray  # (3,) m/s
    soles: dict[str, tuple[FloatArray, FloatArray]]  # side -> (centre (3,), rotation (3, 3))
    sole_velocities: dict[str, FloatArray]  # side -> (3,) m/s, sole centre, world
    contact_weights: dict[str, float]  # side -> 0..1 (0: in the air)

    @property
    def pelvis(self) -> PelvisState:
        return PelvisState(self.base_rotation, self.base_angular_velocity)


class KinematicInertialEstimator:
    """IMU attitude + leg kinematics anchored at the stance feet, every control cycle."""

    def __init__(self, config: Config) -> None:
        self.model, self.sole_ids = floating_base_model(config)
        self.data = self.model.createData()
        self.q_index, self.v_index = joint_indices(self.model)
        self.settings = config.estimation
        self.dt = config.mpc.control_period_s
        tau = self.settings.com_velocity_time_constant_s
        self.velocity_blend = 1.0 - np.exp(-self.dt / tau) if tau > 0.0 else 1.0
        self.reset()

    def reset(self) -> None:
        """Forget the odometry: the next reading starts a new frame at the soles' midpoint."""
        self.anchors: dict[str, FloatArray] = {}
        self.base_position: FloatArray | None = None
        self.com_velocity: FloatArray | None = None
        self.base_velocity_world = np.zeros(3)  # the last one the contacts gave (m/s)
        self.contacts = ContactDetector(self.settings.contact_on_n, self.settings.contact_off_n)

    def update(self, readings: SensorReadings) -> Estimate:
        """The estimate of one cycle's readings (see the module docstring for the steps)."""
        rotation = np.asarray(readings.imu.orientation, float)
        omega_world = rotation @ np.asarray(readings.imu.angular_velocity, float)
        q = pin.neutral(self.model)
        q[self.q_index] = readings.joint_positions
        q[3:7] = quaternion_xyzw(rotation)
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        relative = {s: data.oMf[self.sole_ids[s]].translation.copy() for s in SIDES}  # base at 0
        weights = self.contacts.update({s: float(readings.foot_wrenches[s][2]) for s in SIDES})
        if self.base_position is None:  # the first reading: both feet down about the origin
            self.base_position = -0.5 * (relative["left"] + relative["right"])
            self.anchors = {s: self.base_position + relative[s] for s in SIDES}
        for side in SIDES:
            if weights[side] > 0.0 and side not in self.anchors:  # touch-down: anchor it on the floor
                anchor = self.base_position + relative[side]
                anchor[2] = 0.0
                self.anchors[side] = anchor
            elif weights[side] == 0.0:
                self.anchors.pop(side, None)
        if any(weights.values()):
            self.base_position = sum(w * (self.anchors[s] - relative[s]) for s, w in weights.items() if w > 0)
            # A foot carrying part of the weight is held only as firmly as it is loaded: its anchor
            # follows the kinematics by its unloaded share, so a foot being loaded (touch-down, its
            # anchor set from one noisy sample) or unloaded (lift-off, when it may roll) does not
            # pull the estimate, and the one that carries the robot anchors it.
            for side, w in weights.items():
                if 0.0 < w < 1.0:
                    follow = self.base_position + relative[side]
                    follow[2] = 0.0
                    self.anchors[side] = w * self.anchors[side] + (1.0 - w) * follow
        v = np.zeros(model.nv)
        v[self.v_index] = readings.joint_velocities
        v[3:6] = rotation.T @ omega_world  # Pinocchio's free-flyer twist is in the base frame
        v[:3] = self._base_velocity(weights, v, rotation)
        q[:3] = self.base_position
        com = pin.centerOfMass(model, data, q, v)
        raw = data.vcom[0].copy()
        if self.com_velocity is None:
            self.com_velocity = raw
        self.com_velocity = self.com_velocity + self.velocity_blend * (raw - self.com_velocity)
        com_velocity = self.com_velocity.copy()
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        soles, sole_velocities = {}, {}
        for side, fid in self.sole_ids.items():
            pose = data.oMf[fid]
            soles[side] = (pose.translation.copy(), pose.rotation.copy())
            sole_velocities[side] = np.array(pin.getFrameVelocity(model, data, fid, world).linear)
        return Estimate(
            readings.t,
            self.base_position.copy(),
            rotation,
            rotation @ v[:3],
            omega_world,
            np.array(com),
            com_velocity,
            soles,
            sole_velocities,
            weights,
        )

    def _base_velocity(self, weights: dict[str, float], v: FloatArray, base: FloatArray) -> FloatArray:
        """The pelvis's linear velocity (base frame) that keeps the weighted contact soles still:
        the least squares of ``sum_i w_i |J_i v|^2`` over the base's linear velocity. The columns of
        that velocity in every sole's Jacobian (world-aligned) are the same, the base's rotation
        ``R`` (a point fixed to the base moves by ``R v_base``), so it has a closed form: ``v_base =
        -R^T sum_i w_i J_i' v' / sum_i w_i``, ``J_i' v'`` the sole's velocity from the rest of ``v``
        (numpy's lstsq of the stacked rows gave the same to the last bits, at 50 us a reading).
        With no foot loaded (a bounce, a jump, a fall) the last velocity the contacts gave holds
        (``base``: the IMU's rotation, world <- pelvis); it was taken as rest, which put the COM
        velocity off by the body's whole speed for the cycles of a bounce."""
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        moved, total, rotation = np.zeros(3), 0.0, None
        for side, w in weights.items():
            if w <= 0.0:
                continue
            J = pin.getFrameJacobian(self.model, self.data, self.sole_ids[side], world)
            rotation = J[:3, :3]
            moved += w * (J[:3, 3:] @ v[3:])
            total += w
        if rotation is None:
            return base.T @ self.base_velocity_world
        self.base_velocity_world = -moved / total
        return rotation.T @ self.base_velocity_world
