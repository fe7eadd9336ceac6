"""The simulated BHR-6: a URDF generated from ``config/`` (Table 1 in robot.yaml, links in sim.yaml).

23 actuated joints, as Table 1: two 6-DoF legs (hip yaw, roll, pitch; knee; ankle pitch, roll), a
waist yaw, two 4-DoF arms (shoulder pitch, roll, yaw; elbow) and a 2-DoF neck. Between each ankle and
its sole plate a fixed joint carries the six-axis force/torque sensor, as on the real robot.

Frames: the base link is the pelvis, its origin midway between the hip joints; every joint frame is
parallel to the pelvis at the zero configuration (x forward, y left, z up). The feet are
``hip_width_m`` apart (Table 1: hip width 15 cm), soles 24 x 14 cm under the ankle axes. Inertias
are those of solid boxes, cylinders and spheres of the link sizes and masses.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from irf_gait_ros.config import Config
from irf_gait_ros.errors import ConfigError

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
_SOLE_THICKNESS = 0.02


def actuated_joint_names() -> list[str]:
    """The 23 actuated joints, in a fixed order shared by the IK, the simulator and joint_states."""
    names = [f"{s}_{j}" for s in SIDES for j in LEG_JOINTS]
    names.append("waist_yaw")
    names += [f"{s}_{j}" for s in SIDES for j in ARM_JOINTS]
    names += ["neck_yaw", "neck_pitch"]
    return names


def foot_link(side: str) -> str:
    return f"{side}_foot"


def sensor_joint(side: str) -> str:
    return f"{side}_ft_sensor"


@dataclass(frozen=True)
class _Inertia:
    mass: float
    com: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float

    def xml(self) -> str:
        x, y, z = self.com
        return (
            f'<inertial><origin xyz="{x:.6f} {y:.6f} {z:.6f}"/><mass value="{self.mass:.6f}"/>'
            f'<inertia ixx="{self.ixx:.6e}" ixy="0" ixz="0" iyy="{self.iyy:.6e}" iyz="0" '
            f'izz="{self.izz:.6e}"/>'
            "</inertial>"
        )


def _box(mass: float, size: tuple[float, float, float], com: tuple[float, float, float]) -> _Inertia:
    a, b, c = size
    return _Inertia(
        mass, com, mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12
    )


def _rod(mass: float, radius: float, length: float, com: tuple[float, float, float]) -> _Inertia:
    side = mass * (3 * radius * radius + length * length) / 12
    return _Inertia(mass, com, side, side, mass * radius * radius / 2)


def _ball(mass: float, radius: float, com: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> _Inertia:
    i = 0.4 * mass * radius * radius
    return _Inertia(mass, com, i, i, i)


class _UrdfWriter:
    def __init__(self) -> None:
        self.parts: list[str] = []
        self.masses: dict[str, float] = {}

    def link(self, name: str, inertia: _Inertia, visual: str = "", collision: str = "") -> None:
        self.masses[name] = inertia.mass
        self.parts.append(f'<link name="{name}">{inertia.xml()}{visual}{collision}</link>')

    def joint(
        self,
        name: str,
        kind: str,
        parent: str,
        child: str,
        xyz: tuple[float, float, float],
        axis: str = "",
        limits: tuple[float, float] = (0.0, 0.0),
        effort: float = 0.0,
    ) -> None:
        x, y, z = xyz
        body = f'<parent link="{parent}"/><child link="{child}"/><origin xyz="{x:.6f} {y:.6f} {z:.6f}"/>'
        if kind == "revolute":
            ax = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[axis]
            body += (
                f'<axis xyz="{ax}"/><limit lower="{limits[0]}" upper="{limits[1]}" '
                f'effort="{effort}" velocity="12"/>'
                '<dynamics damping="0.1" friction="0.0"/>'
            )
        self.parts.append(f'<joint name="{name}" type="{kind}">{body}</joint>')


def _limb(w: _UrdfWriter, name: str, mass: float, radius: float, length: float, rgba: str) -> None:
    """A cylindrical limb segment hanging from its joint (origin at the top, axis along -z)."""
    centre = (0.0, 0.0, -length / 2)
    visual = _geometry(f'<cylinder radius="{radius}" length="{length}"/>', centre, rgba)[0]
    w.link(name, _rod(mass, radius, length, centre), visual)


def _geometry(shape: str, xyz: tuple[float, float, float], rgba: str) -> tuple[str, str]:
    x, y, z = xyz
    origin = f'<origin xyz="{x:.6f} {y:.6f} {z:.6f}"/>'
    material = f'<material name="m{rgba}"><color rgba="{rgba}"/></material>'
    visual = f"<visual>{origin}<geometry>{shape}</geometry>{material}</visual>"
    return visual, f"<collision>{origin}<geometry>{shape}</geometry></collision>"


def build_urdf(config: Config) -> str:
    """The robot's URDF text; raises ConfigError when the link masses do not sum to Table 1's mass."""
    robot, sim = config.robot, config.sim
    w = _UrdfWriter()
    grey, blue, dark = "0.75 0.75 0.78 1", "0.25 0.4 0.8 1", "0.2 0.2 0.2 1"
    small = sim.joint_link_mass_kg
    hip_y = robot.hip_width_m / 2

    pelvis_size = (0.20, 0.25, 0.12)
    w.link(
        "pelvis",
        _box(sim.pelvis_mass_kg, pelvis_size, (0.0, 0.0, 0.05)),
        _geometry('<box size="0.2 0.25 0.12"/>', (0.0, 0.0, 0.05), grey)[0],
    )
    torso_size = (0.20, 0.32, sim.torso_length_m)
    w.link("waist_link", _ball(small, 0.04))
    w.joint(
        "waist_yaw",
        "revolute",
        "pelvis",
        "waist_link",
        (0, 0, sim.waist_height_m),
        "z",
        (-1.0, 1.0),
        sim.upper_body_torque_limit_nm,
    )
    w.link(
        "torso",
        _box(sim.torso_mass_kg, torso_size, (0, 0, sim.torso_length_m / 2)),
        _geometry(f'<box size="0.2 0.32 {sim.torso_length_m}"/>', (0, 0, sim.torso_length_m / 2), blue)[0],
    )
    w.joint("torso_fixed", "fixed", "waist_link", "torso", (0, 0, 0))
    w.link("neck_link", _ball(small, 0.04))
    w.joint(
        "neck_yaw",
        "revolute",
        "torso",
        "neck_link",
        (0, 0, sim.torso_length_m),
        "z",
        (-1.2, 1.2),
        sim.upper_body_torque_limit_nm,
    )
    head_vis = _geometry(f'<sphere radius="{sim.head_radius_m}"/>', (0, 0, sim.head_offset_m), grey)
    w.link(
        "head",
        _ball(sim.head_mass_kg, sim.head_radius_m, (0, 0, sim.head_offset_m)),
        head_vis[0],
        head_vis[1],
    )
    w.joint(
        "neck_pitch",
        "revolute",
        "neck_link",
        "head",
        (0, 0, 0),
        "y",
        (-0.8, 0.8),
        sim.upper_body_torque_limit_nm,
    )

    for side, sign in (("left", 1.0), ("right", -1.0)):
        # Arm: shoulder pitch, roll, yaw at the shoulder; elbow; hanging down at zero.
        shoulder = (0.0, sign * sim.shoulder_width_m / 2, sim.torso_length_m - 0.06)
        w.link(f"{side}_shoulder_pitch_link", _ball(small, 0.04))
        w.joint(
            f"{side}_shoulder_pitch",
            "revolute",
            "torso",
            f"{side}_shoulder_pitch_link",
            shoulder,
            "y",
            (-2.5, 2.5),
            sim.upper_body_torque_limit_nm,
        )
        w.link(f"{side}_shoulder_roll_link", _ball(small, 0.04))
        roll_limits = (0.0, 2.0) if sign > 0 else (-2.0, 0.0)
        w.joint(
            f"{side}_shoulder_roll",
            "revolute",
            f"{side}_shoulder_pitch_link",
            f"{side}_shoulder_roll_link",
            (0, 0, 0),
            "x",
            roll_limits,
            sim.upper_body_torque_limit_nm,
        )
        ua = sim.upper_arm_length_m
        _limb(w, f"{side}_upper_arm", sim.upper_arm_mass_kg, 0.04, ua, grey)
        w.joint(
            f"{side}_shoulder_yaw",
            "revolute",
            f"{side}_shoulder_roll_link",
            f"{side}_upper_arm",
            (0, 0, 0),
            "z",
            (-1.5, 1.5),
            sim.upper_body_torque_limit_nm,
        )
        fa = sim.forearm_length_m
        _limb(w, f"{side}_forearm", sim.forearm_mass_kg, 0.035, fa, grey)
        w.joint(
            f"{side}_elbow",
            "revolute",
            f"{side}_upper_arm",
            f"{side}_forearm",
            (0, 0, -ua),
            "y",
            (-2.4, 0.0),
            sim.upper_body_torque_limit_nm,
        )

        # Leg: hip yaw, roll, pitch at the hip; knee; ankle pitch, roll; F/T sensor; sole.
        w.link(f"{side}_hip_yaw_link", _ball(small, 0.05))
        w.joint(
            f"{side}_hip_yaw",
            "revolute",
            "pelvis",
            f"{side}_hip_yaw_link",
            (0, sign * hip_y, 0),
            "z",
            (-0.9, 0.9),
            sim.hip_torque_limit_nm,
        )
        w.link(f"{side}_hip_roll_link", _ball(small, 0.05))
        w.joint(
            f"{side}_hip_roll",
            "revolute",
            f"{side}_hip_yaw_link",
            f"{side}_hip_roll_link",
            (0, 0, 0),
            "x",
            (-0.6, 0.6),
            sim.hip_torque_limit_nm,
        )
        th = sim.thigh_length_m
        _limb(w, f"{side}_thigh", sim.thigh_mass_kg, 0.06, th, blue)
        w.joint(
            f"{side}_hip_pitch",
            "revolute",
            f"{side}_hip_roll_link",
            f"{side}_thigh",
            (0, 0, 0),
            "y",
            (-2.0, 1.0),
            sim.hip_torque_limit_nm,
        )
        sh = sim.shank_length_m
        _limb(w, f"{side}_shank", sim.shank_mass_kg, 0.05, sh, grey)
        w.joint(
            f"{side}_knee",
            "revolute",
            f"{side}_thigh",
            f"{side}_shank",
            (0, 0, -th),
            "y",
            (0.0, 2.5),
            sim.knee_torque_limit_nm,
        )
        w.link(f"{side}_ankle_pitch_link", _ball(small, 0.04))
        w.joint(
            f"{side}_ankle_pitch",
            "revolute",
            f"{side}_shank",
            f"{side}_ankle_pitch_link",
            (0, 0, -sh),
            "y",
            (-1.2, 1.2),
            sim.ankle_torque_limit_nm,
        )
        w.link(f"{side}_ankle", _ball(small, 0.04))
        w.joint(
            f"{side}_ankle_roll",
            "revolute",
            f"{side}_ankle_pitch_link",
            f"{side}_ankle",
            (0, 0, 0),
            "x",
            (-0.7, 0.7),
            sim.ankle_torque_limit_nm,
        )
        ah = sim.ankle_height_m
        sole = f'<box size="{robot.foot_length_m} {robot.foot_width_m} {_SOLE_THICKNESS}"/>'
        vis, col = _geometry(sole, (0, 0, -ah + _SOLE_THICKNESS / 2), dark)
        foot = _box(sim.foot_mass_kg, (robot.foot_length_m, robot.foot_width_m, ah), (0, 0, -ah / 2))
        w.link(foot_link(side), foot, vis, col)
        w.joint(sensor_joint(side), "fixed", f"{side}_ankle", foot_link(side), (0, 0, 0))

    total = sum(w.masses.values())
    if abs(total - robot.mass_kg) > 1e-6:
        raise ConfigError(f"sim link masses sum to {total:.3f} kg, robot.mass_kg is {robot.mass_kg} kg")
    return "\n".join(['<?xml version="1.0"?>', '<robot name="bhr6_sim">', *w.parts, "</robot>", ""])


def write_urdf(config: Config, folder: Path | None = None) -> Path:
    """Write the URDF (PyBullet loads from a file); returns its path."""
    folder = folder or Path(tempfile.mkdtemp(prefix="irf_gait_urdf_"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bhr6_sim.urdf"
    path.write_text(build_urdf(config))
    return path
