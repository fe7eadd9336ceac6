"""The simulated BHR-6 as data: links, joints, masses and limits, and a short URDF builder.

23 actuated joints, as Table 1: two 6-DoF legs (hip yaw, roll, pitch; knee; ankle pitch, roll), a
waist yaw, two 4-DoF arms (shoulder pitch, roll, yaw; elbow) and a 2-DoF neck. Between each ankle and
its sole plate a fixed joint carries the six-axis force/torque sensor, as on the real robot.

Frames: the base link is the pelvis, its origin midway between the hip joints; every joint frame is
parallel to the pelvis at the zero configuration (x forward, y left, z up). The feet are
``hip_width_m`` apart (Table 1: hip width 15 cm), soles 24 x 14 cm under the ankle axes. Inertias
are those of solid boxes, cylinders and spheres of the link sizes and masses. All figures come from
``config/robot.yaml`` (Table 1) and ``config/sim.yaml`` (the body); this module only lays them out.

Used alike by the controller (Pinocchio model), the estimator and the simulator (PyBullet).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from irf_gait_ros.config import Config
from irf_gait_ros.errors import ConfigError

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
SOLE_THICKNESS_M = 0.02
BASE_LINK = "pelvis"
IMU_FRAME = "pelvis"  # the IMU sits in the pelvis, axes aligned with it

# Standing posture the IK starts from (rad): knees bent (the COM height needs it), arms slightly out.
NOMINAL_POSTURE = {
    "left_hip_pitch": -0.3,
    "right_hip_pitch": -0.3,
    "left_knee": 0.6,
    "right_knee": 0.6,
    "left_ankle_pitch": -0.3,
    "right_ankle_pitch": -0.3,
    "left_shoulder_roll": 0.15,
    "right_shoulder_roll": -0.15,
    "left_elbow": -0.4,
    "right_elbow": -0.4,
}


def actuated_joint_names() -> list[str]:
    """The 23 actuated joints, in a fixed order shared by the IK, the simulator and joint_states."""
    names = [f"{s}_{j}" for s in SIDES for j in LEG_JOINTS]
    names.append("waist_yaw")
    names += [f"{s}_{j}" for s in SIDES for j in ARM_JOINTS]
    names += ["neck_yaw", "neck_pitch"]
    return names


def is_leg_joint(name: str) -> bool:
    return any(k in name for k in ("hip", "knee", "ankle"))


def foot_link(side: str) -> str:
    return f"{side}_foot"


def sensor_joint(side: str) -> str:
    """The fixed joint between ankle and sole plate that carries the F/T sensor."""
    return f"{side}_ft_sensor"


def sole_frame(side: str) -> str:
    """Name of the sole-centre frame on the ground plane under the ankle (F/T wrenches refer to it)."""
    return f"{side}_sole"


@dataclass(frozen=True)
class Inertia:
    mass: float
    com: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float


def box(mass: float, size: tuple[float, float, float], com: tuple[float, float, float]) -> Inertia:
    a, b, c = size
    return Inertia(
        mass, com, mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12
    )


def rod(mass: float, radius: float, length: float) -> Inertia:
    """A cylinder hanging from its joint (origin at the top, axis along -z)."""
    side = mass * (3 * radius * radius + length * length) / 12
    return Inertia(mass, (0.0, 0.0, -length / 2), side, side, mass * radius * radius / 2)


def ball(mass: float, radius: float, com: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Inertia:
    i = 0.4 * mass * radius * radius
    return Inertia(mass, com, i, i, i)


@dataclass(frozen=True)
class Shape:
    """A visual (and, when ``collides``, collision) geometry: URDF geometry text, origin, colour."""

    geometry: str
    origin: tuple[float, float, float]
    rgba: str
    collides: bool = False


@dataclass(frozen=True)
class Link:
    name: str
    inertia: Inertia
    shape: Shape | None = None


@dataclass(frozen=True)
class Joint:
    """A joint to ``child`` from ``parent``; ``axis`` empty = fixed. Limits in rad, effort in N m."""

    name: str
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: str = ""
    limits: tuple[float, float] = (0.0, 0.0)
    effort_nm: float = 0.0


@dataclass(frozen=True)
class RobotDescription:
    """Links and joints (in URDF order) of the simulated BHR-6, with its actuated-joint limits."""

    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)

    @property
    def mass_kg(self) -> float:
        return sum(link.inertia.mass for link in self.links)

    def torque_limits(self) -> list[float]:
        """N m per actuated joint, in ``actuated_joint_names()`` order."""
        return [self.joint(n).effort_nm for n in actuated_joint_names()]

    def position_limits(self) -> list[tuple[float, float]]:
        return [self.joint(n).limits for n in actuated_joint_names()]


GREY, BLUE, DARK = "0.75 0.75 0.78 1", "0.25 0.4 0.8 1", "0.2 0.2 0.2 1"
JOINT_VELOCITY_LIMIT_RADPS = 12.0


def describe_robot(config: Config) -> RobotDescription:
    """The robot's table of links and joints from the configuration; raises ConfigError when the
    link masses do not sum to Table 1's mass."""
    robot, sim = config.robot, config.sim
    small, upper = sim.joint_link_mass_kg, sim.upper_body_torque_limit_nm
    torso, ua, fa = sim.torso_length_m, sim.upper_arm_length_m, sim.forearm_length_m
    th, sh, ah = sim.thigh_length_m, sim.shank_length_m, sim.ankle_height_m
    links = [
        Link("pelvis", box(sim.pelvis_mass_kg, (0.20, 0.25, 0.12), (0, 0, 0.05)),
             Shape('<box size="0.2 0.25 0.12"/>', (0, 0, 0.05), GREY)),
        Link("waist_link", ball(small, 0.04)),
        Link("torso", box(sim.torso_mass_kg, (0.20, 0.32, torso), (0, 0, torso / 2)),
             Shape(f'<box size="0.2 0.32 {torso}"/>', (0, 0, torso / 2), BLUE)),
        Link("neck_link", ball(small, 0.04)),
        Link("head", ball(sim.head_mass_kg, sim.head_radius_m, (0, 0, sim.head_offset_m)),
             Shape(f'<sphere radius="{sim.head_radius_m}"/>', (0, 0, sim.head_offset_m), GREY, True)),
    ]  # fmt: skip
    joints = [
        Joint("waist_yaw", "pelvis", "waist_link", (0, 0, sim.waist_height_m), "z", (-1.0, 1.0), upper),
        Joint("torso_fixed", "waist_link", "torso", (0, 0, 0)),
        Joint("neck_yaw", "torso", "neck_link", (0, 0, torso), "z", (-1.2, 1.2), upper),
        Joint("neck_pitch", "neck_link", "head", (0, 0, 0), "y", (-0.8, 0.8), upper),
    ]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        s = side
        shoulder = (0.0, sign * sim.shoulder_width_m / 2, torso - 0.06)
        sole = f'<box size="{robot.foot_length_m} {robot.foot_width_m} {SOLE_THICKNESS_M}"/>'
        links += [
            Link(f"{s}_shoulder_pitch_link", ball(small, 0.04)),
            Link(f"{s}_shoulder_roll_link", ball(small, 0.04)),
            Link(f"{s}_upper_arm", rod(sim.upper_arm_mass_kg, 0.04, ua), _cylinder(0.04, ua, GREY)),
            Link(f"{s}_forearm", rod(sim.forearm_mass_kg, 0.035, fa), _cylinder(0.035, fa, GREY)),
            Link(f"{s}_hip_yaw_link", ball(small, 0.05)),
            Link(f"{s}_hip_roll_link", ball(small, 0.05)),
            Link(f"{s}_thigh", rod(sim.thigh_mass_kg, 0.06, th), _cylinder(0.06, th, BLUE)),
            Link(f"{s}_shank", rod(sim.shank_mass_kg, 0.05, sh), _cylinder(0.05, sh, GREY)),
            Link(f"{s}_ankle_pitch_link", ball(small, 0.04)),
            Link(f"{s}_ankle", ball(small, 0.04)),
            Link(foot_link(s), box(sim.foot_mass_kg, (robot.foot_length_m, robot.foot_width_m, ah), (0, 0, -ah / 2)),
                 Shape(sole, (0, 0, -ah + SOLE_THICKNESS_M / 2), DARK, True)),
        ]  # fmt: skip
        roll = (0.0, 2.0) if sign > 0 else (-2.0, 0.0)
        hip, knee, ankle = sim.hip_torque_limit_nm, sim.knee_torque_limit_nm, sim.ankle_torque_limit_nm
        joints += [
            Joint(f"{s}_shoulder_pitch", "torso", f"{s}_shoulder_pitch_link", shoulder, "y", (-2.5, 2.5), upper),
            Joint(f"{s}_shoulder_roll", f"{s}_shoulder_pitch_link", f"{s}_shoulder_roll_link", (0, 0, 0), "x", roll, upper),
            Joint(f"{s}_shoulder_yaw", f"{s}_shoulder_roll_link", f"{s}_upper_arm", (0, 0, 0), "z", (-1.5, 1.5), upper),
            Joint(f"{s}_elbow", f"{s}_upper_arm", f"{s}_forearm", (0, 0, -ua), "y", (-2.4, 0.0), upper),
            Joint(f"{s}_hip_yaw", "pelvis", f"{s}_hip_yaw_link", (0, sign * robot.hip_width_m / 2, 0), "z", (-0.9, 0.9), hip),
            Joint(f"{s}_hip_roll", f"{s}_hip_yaw_link", f"{s}_hip_roll_link", (0, 0, 0), "x", (-0.6, 0.6), hip),
            Joint(f"{s}_hip_pitch", f"{s}_hip_roll_link", f"{s}_thigh", (0, 0, 0), "y", (-2.0, 1.0), hip),
            Joint(f"{s}_knee", f"{s}_thigh", f"{s}_shank", (0, 0, -th), "y", (0.0, 2.5), knee),
            Joint(f"{s}_ankle_pitch", f"{s}_shank", f"{s}_ankle_pitch_link", (0, 0, -sh), "y", (-1.2, 1.2), ankle),
            Joint(f"{s}_ankle_roll", f"{s}_ankle_pitch_link", f"{s}_ankle", (0, 0, 0), "x", (-0.7, 0.7), ankle),
            Joint(sensor_joint(s), f"{s}_ankle", foot_link(s), (0, 0, 0)),
        ]  # fmt: skip
    description = RobotDescription(tuple(links), tuple(joints))
    if abs(description.mass_kg - robot.mass_kg) > 1e-6:
        raise ConfigError(
            f"sim link masses sum to {description.mass_kg:.3f} kg, robot.mass_kg is {robot.mass_kg} kg"
        )
    return description


def _cylinder(radius: float, length: float, rgba: str) -> Shape:
    return Shape(f'<cylinder radius="{radius}" length="{length}"/>', (0.0, 0.0, -length / 2), rgba)


def _xyz(v: tuple[float, float, float]) -> str:
    return f'<origin xyz="{v[0]:.6f} {v[1]:.6f} {v[2]:.6f}"/>'


def _link_xml(link: Link) -> str:
    i = link.inertia
    inertial = (
        f'<inertial>{_xyz(i.com)}<mass value="{i.mass:.6f}"/><inertia ixx="{i.ixx:.6e}" ixy="0" ixz="0" '
        f'iyy="{i.iyy:.6e}" iyz="0" izz="{i.izz:.6e}"/></inertial>'
    )
    shape, extra = link.shape, ""
    if shape is not None:
        geometry = f"{_xyz(shape.origin)}<geometry>{shape.geometry}</geometry>"
        material = f'<material name="m{shape.rgba}"><color rgba="{shape.rgba}"/></material>'
        extra = f"<visual>{geometry}{material}</visual>"
        if shape.collides:
            extra += f"<collision>{geometry}</collision>"
    return f'<link name="{link.name}">{inertial}{extra}</link>'


def _joint_xml(joint: Joint) -> str:
    kind = "revolute" if joint.axis else "fixed"
    body = f'<parent link="{joint.parent}"/><child link="{joint.child}"/>{_xyz(joint.origin)}'
    if joint.axis:
        axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[joint.axis]
        lo, hi = joint.limits
        body += (
            f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="{joint.effort_nm}" '
            f'velocity="{JOINT_VELOCITY_LIMIT_RADPS:g}"/><dynamics damping="0.1" friction="0.0"/>'
        )
    return f'<joint name="{joint.name}" type="{kind}">{body}</joint>'


def build_urdf(config: Config) -> str:
    """The robot's URDF text. Each link is written before the joint that carries it."""
    description = describe_robot(config)
    joint_of = {j.child: j for j in description.joints}
    parts = []
    for link in description.links:
        parts.append(_link_xml(link))
        if link.name in joint_of:
            parts.append(_joint_xml(joint_of[link.name]))
    return "\n".join(['<?xml version="1.0"?>', '<robot name="bhr6_sim">', *parts, "</robot>", ""])


def write_urdf(config: Config, folder: Path) -> Path:
    """Write the URDF into ``folder`` (PyBullet loads from a file); returns its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bhr6_sim.urdf"
    path.write_text(build_urdf(config))
    return path
