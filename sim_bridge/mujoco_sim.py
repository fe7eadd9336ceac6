"""The MuJoCo world: the same robot, servos, sensors and placement as ``simulation.py``'s PyBullet
world, on MuJoCo's soft-contact model (``sim.engine: mujoco``), so that no closed-loop figure is an
artefact of one contact model.

The model is compiled from the one robot description (``robot/description.build_urdf``) by MuJoCo's
URDF compiler, edited with ``mujoco.MjSpec``: a free joint on the pelvis, the fixed ankle-foot joints
kept as bodies of their own (``fusestatic`` off) so that each foot carries its six-axis F/T sensor
(a force and a torque sensor at a site on the sensor joint's origin), and a floor plane. The joint
servos are the shared ``RobotSimulator.servo_torques``, applied as generalised forces at every
physics step (``sim.physics_substeps`` per control period, as in PyBullet); the readings and their
noise are the shared ``RobotSimulator._sensors``. Contacts use MuJoCo's own soft-contact defaults
(``solref`` 0.02 s, damping ratio 1) with the floor's friction of ``sim.yaml``: PyBullet's contact
stiffness and damping in N/m have no one-to-one counterpart (MuJoCo's are per unit of effective mass).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.robot.attitude import quaternion_xyzw
from irf_gait_ros.robot.description import SIDES, build_urdf, foot_link
from irf_gait_ros.robot.interface import JointCommand
from sim_bridge.hardware import RobotSimulator, SimSample

FloatArray = NDArray[np.float64]
PELVIS = "pelvis"


def _wxyz(rotation) -> list[float]:
    """MuJoCo's quaternion (w, x, y, z) of a rotation given as rows."""
    x, y, z, w = quaternion_xyzw(np.array(rotation, float))
    return [w, x, y, z]


def build_model(config: Config) -> mujoco.MjModel:
    """The robot description as a MuJoCo model on a floor (see the module's docstring)."""
    sim = config.sim
    spec = mujoco.MjSpec.from_string(build_urdf(config))
    spec.compiler.fusestatic = False  # the feet stay bodies: each carries its F/T sensor
    spec.compiler.discardvisual = True
    spec.option.timestep = config.mpc.control_period_s / sim.physics_substeps
    spec.option.gravity = [0.0, 0.0, -config.robot.gravity_mps2]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.body(PELVIS).add_freejoint()
    friction = [sim.friction, sim.spinning_friction, 1e-4]  # sliding, torsional (m), rolling
    terrain = config.terrain
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],
        friction=friction,
        condim=4,
        quat=_wxyz(terrain.floor_rotation()),
    )
    for box in terrain.boxes:  # on the floor, with the floor's contact
        centre, rotation = terrain.box_pose(box)
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * box.length, 0.5 * box.width, 0.5 * box.height],
            pos=list(centre),
            quat=_wxyz(rotation),
            friction=friction,
            condim=4,
        )
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX:  # the soles
            geom.friction, geom.condim = friction, 4
    for side in SIDES:
        spec.body(foot_link(side)).add_site(name=f"{side}_ft")  # the sensor joint's origin
        for kind in (mujoco.mjtSensor.mjSENS_FORCE, mujoco.mjtSensor.mjSENS_TORQUE):
            spec.add_sensor(
                name=f"{side}_{kind.name}", type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{side}_ft"
            )
    return spec.compile()


class MujocoRobot(RobotSimulator):
    """One robot in one MuJoCo model and data (no window)."""

    def __init__(self, config: Config, gui: bool = False) -> None:
        super().__init__(config)
        self.model = build_model(config)
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = [m.joint(name) for name in self.joint_names]
        self.qpos_index = np.array([j.qposadr[0] for j in joints])
        self.dof_index = np.array([j.dofadr[0] for j in joints])
        self.pelvis = m.body(PELVIS).id
        self.foot = {s: m.body(foot_link(s)).id for s in SIDES}
        self.foot_geoms = {m.geom(i).id for i in range(m.ngeom) if m.geom_bodyid[i] in self.foot.values()}
        self.sensor_site = {s: m.site(f"{s}_ft").id for s in SIDES}
        self.sensor_address = {
            s: (m.sensor(f"{s}_mjSENS_FORCE").adr[0], m.sensor(f"{s}_mjSENS_TORQUE").adr[0]) for s in SIDES
        }
        self.masses = m.body_mass.copy()
        self._foot_com = {s: np.zeros(3) for s in SIDES}

    def reset(self, base_position: FloatArray, base_quaternion: FloatArray, stand: JointCommand) -> None:
        """Place the robot at rest: pelvis frame pose (xyz, quaternion xyzw) and a command to hold."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        x, y, z, w = np.asarray(base_quaternion, float)
        d.qpos[:3] = base_position
        d.qpos[3:7] = [w, x, y, z]
        d.qpos[self.qpos_index] = stand.positions
        mujoco.mj_forward(self.model, d)
        self._reset_state(stand)
        self._foot_com = {s: d.xipos[self.foot[s]].copy() for s in SIDES}

    def advance(self) -> SimSample:
        """Advance one control period; the F/T sensors and the contacts are averaged over its physics
        steps, as in PyBullet's world."""
        m, d = self.model, self.data
        raw = {s: np.zeros(6) for s in SIDES}
        cop_sum, fn_sum = np.zeros(2), 0.0
        applied = np.zeros(len(self.joint_names))
        h = m.opt.timestep
        force6 = np.zeros(6)
        for i in range(self.substeps):
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[self.dof_index] = self.servo_torques(
                d.qpos[self.qpos_index], d.qvel[self.dof_index]
            )
            applied += self._applied
            push = self.pushing(self.t + i * h)
            d.xfrc_applied[self.pelvis, :3] = push if push is not None else 0.0
            mujoco.mj_step(m, d)
            mujoco.mj_rnePostConstraint(m, d)  # the sensors of the state just reached
            mujoco.mj_sensorAcc(m, d)
            for s in SIDES:
                raw[s] += self._reaction(s)
            for k in range(d.ncon):
                contact = d.contact[k]
                if contact.geom1 in self.foot_geoms or contact.geom2 in self.foot_geoms:
                    mujoco.mj_contactForce(m, d, k, force6)
                    cop_sum += force6[0] * contact.pos[:2]
                    fn_sum += force6[0]
        return self._end_period(raw, cop_sum, fn_sum, applied)

    def _reaction(self, side: str) -> FloatArray:
        """The wrench the ankle applies to the foot, world axes, about the sensor's origin: MuJoCo's
        force and torque sensors give the one the foot (the site's body) receives from its parent,
        in the site's axes."""
        force_at, torque_at = self.sensor_address[side]
        rot = self.data.site_xmat[self.sensor_site[side]].reshape(3, 3)
        force = self.data.sensordata[force_at : force_at + 3]
        torque = self.data.sensordata[torque_at : torque_at + 3]
        return np.concatenate([rot @ force, rot @ torque])

    def read(self) -> SimSample:
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        com = d.subtree_com[self.pelvis].copy()
        com_vel = d.subtree_linvel[self.pelvis].copy()
        if not self._sensor_mean:  # placed, not stepped yet: the readings of this state
            mujoco.mj_rnePostConstraint(m, d)
            mujoco.mj_sensorAcc(m, d)
        feet = {}
        for s in SIDES:
            body = self.foot[s]
            rot = d.xmat[body].reshape(3, 3).copy()
            reaction = self._sensor_mean[s] if self._sensor_mean else self._reaction(s)
            foot_com = d.xipos[body].copy()
            foot_vel = (foot_com - self._foot_com[s]) / self.dt
            self._foot_com[s] = foot_com
            feet[s] = (*self.foot_wrench(s, reaction, d.xpos[body].copy(), rot, foot_com, foot_vel), rot)
        rotation = d.xmat[self.pelvis].reshape(3, 3).copy()
        return self.sample(
            com,
            com_vel,
            d.qpos[:3].copy(),  # the pelvis frame's origin (a free joint's position)
            rotation,
            rotation @ d.qvel[3:6],  # a free joint's angular velocity is in its body's axes
            d.qvel[:3].copy(),  # the pelvis origin's velocity, world
            d.qpos[self.qpos_index].copy(),
            d.qvel[self.dof_index].copy(),
            feet,
            self._cop if self._sensor_mean else None,
        )
