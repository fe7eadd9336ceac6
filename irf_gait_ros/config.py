"""Typed, validated configuration shared by the CLI and the ROS nodes.

The YAML files in ``config/`` are the one place every setting lives. Each field below carries its
range and unit; the same metadata validates a YAML file, a CLI flag and a ROS parameter, so a bad
value is refused with the same one-line message wherever it comes from.
"""

from __future__ import annotations

import dataclasses
import math
import os
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from irf_gait_ros.errors import ConfigError

MODEL_NAMES = ("irf", "irf_full", "lip", "world")  # planning/models.py has one strategy per name
_DIRECTIONS = ("left", "right")


def _num(
    lo: float | None,
    hi: float | None,
    unit: str,
    doc: str,
    *,
    lo_open: bool = False,
    allow_inf: bool = False,
    read_only: bool = False,
) -> dict[str, Any]:
    return {
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "unit": unit,
        "doc": doc,
        "allow_inf": allow_inf,
        "read_only": read_only,
    }


def _flag(doc: str) -> dict[str, Any]:
    return {"flag": True, "doc": doc, "read_only": True}


ENGINES = ("pybullet", "mujoco")
# The simulated robot's clock (the bridge's ``mode``): lockstep waits for each command (it owns
# /clock), realtime steps every 4 ms whatever comes, as hardware does.
BRIDGE_MODES = ("lockstep", "realtime")


def _choice(choices: tuple[str, ...], doc: str) -> dict[str, Any]:
    return {"choices": choices, "doc": doc, "read_only": False}


@dataclass(frozen=True)
class RobotConfig:
    """The simulated BHR-6: Table 1 of the paper plus the COM height (not in the paper)."""

    dof: int = field(metadata=_num(1, 100, "", "degrees of freedom", read_only=True))
    mass_kg: float = field(metadata=_num(0.0, 500.0, "kg", "total mass", lo_open=True, read_only=True))
    height_m: float = field(metadata=_num(0.0, 3.0, "m", "standing height", lo_open=True, read_only=True))
    foot_length_m: float = field(metadata=_num(0.05, 0.5, "m", "sole length", read_only=True))
    foot_width_m: float = field(metadata=_num(0.03, 0.4, "m", "sole width", read_only=True))
    hip_width_m: float = field(
        metadata=_num(0.05, 0.6, "m", "lateral distance between the feet", read_only=True)
    )
    com_height_m: float = field(metadata=_num(0.2, 2.0, "m", "LIP COM height h_com", read_only=True))
    gravity_mps2: float = field(metadata=_num(1.0, 20.0, "m/s^2", "gravity", read_only=True))

    @property
    def omega(self) -> float:
        """LIP natural frequency sqrt(g / h_com) of Eq 5, in 1/s."""
        return math.sqrt(self.gravity_mps2 / self.com_height_m)


@dataclass(frozen=True)
class GaitConfig:
    """gait.yaml: a walk request's defaults (``planning.request.WalkRequest``, overridden per walk by
    flags or commands) and the gait's tuning (double support, swing height, standstills)."""

    step_length_m: float = field(metadata=_num(0.0, 0.6, "m", "COM arc length per step", lo_open=True))
    step_duration_s: float = field(metadata=_num(0.2, 5.0, "s", "duration of one step"))
    radius_m: float = field(
        metadata=_num(0.0, None, "m", "COM turning radius, inf = straight", lo_open=True, allow_inf=True)
    )
    direction: str = field(metadata=_choice(_DIRECTIONS, "turn direction"))
    steps: int = field(metadata=_num(1, 10000, "", "number of steps"))
    model: str = field(metadata=_choice(MODEL_NAMES, "planner model"))
    double_support_ratio: float = field(metadata=_num(0.05, 0.6, "", "double-support share of a step"))
    swing_height_m: float = field(metadata=_num(0.0, 0.3, "m", "swing-foot apex height"))
    start_duration_s: float = field(metadata=_num(0.2, 10.0, "s", "initial double support"))
    twist_start_duration_s: float = field(
        metadata=_num(0.2, 10.0, "s", "initial double support of a velocity command's walk")
    )
    end_duration_s: float = field(metadata=_num(0.2, 10.0, "s", "final double support"))
    # The velocity commands it walks (cmd_vel, --twist): planning/twist.py saturates to these.
    max_forward_mps: float = field(metadata=_num(0.0, 2.0, "m/s", "fastest forward command", lo_open=True))
    max_backward_mps: float = field(metadata=_num(0.0, 2.0, "m/s", "fastest backward command", lo_open=True))
    max_lateral_mps: float = field(metadata=_num(0.0, 2.0, "m/s", "fastest sideways command", lo_open=True))
    max_yaw_rate_radps: float = field(metadata=_num(0.0, 5.0, "rad/s", "fastest yaw command", lo_open=True))
    cmd_vel_timeout_s: float = field(metadata=_num(0.05, 10.0, "s", "cmd_vel age that stops the walk"))


@dataclass(frozen=True)
class MpcConfig:
    """Settings of the receding-horizon MPC (Eqs 9, 14-17)."""

    control_period_s: float = field(metadata=_num(0.001, 0.05, "s", "control cycle", read_only=True))
    horizon_sample_s: float = field(
        metadata=_num(0.005, 0.2, "s", "horizon sampling after the first interval", read_only=True)
    )
    horizon_s: float = field(metadata=_num(0.2, 5.0, "s", "horizon length", read_only=True))
    tail_duration_s: float = field(metadata=_num(0.5, 20.0, "s", "anticipative tail length", read_only=True))
    weight_com_velocity: float = field(
        metadata=_num(0.0, 1e6, "", "Eq 16 weight", lo_open=True, read_only=True)
    )
    weight_zmp_velocity: float = field(
        metadata=_num(0.0, 1e6, "", "ZMP-velocity weight", lo_open=True, read_only=True)
    )
    weight_zmp_reference: float = field(metadata=_num(0.0, 1e6, "", "ZMP-reference weight", read_only=True))
    zmp_margin_m: float = field(metadata=_num(0.0, 0.05, "m", "AZR safety margin", read_only=True))
    zmp_margin_forward_m: float = field(
        metadata=_num(0.0, 0.1, "m", "AZR margin at the toe and heel", read_only=True)
    )
    com_lateral_limit_m: float = field(
        metadata=_num(
            0.0, 1.0, "m", "largest centrifugal COM offset (legs' reach)", lo_open=True, read_only=True
        )
    )
    leg_momentum: bool = field(metadata=_flag("plan with the legs' angular momentum (planning/momentum.py)"))
    hip_height_m: float = field(
        metadata=_num(0.0, 2.0, "m", "hip joint height of the standing posture", lo_open=True, read_only=True)
    )
    solver_eps_abs: float = field(metadata=_num(1e-12, 1e-2, "", "proxsuite eps_abs", read_only=True))
    solver_max_iter: int = field(metadata=_num(1, 100000, "", "proxsuite max iterations", read_only=True))

    @property
    def horizon_samples(self) -> int:
        """Number of horizon intervals: one control period, then enough coarse ones to cover horizon_s."""
        return 1 + math.ceil((self.horizon_s - self.control_period_s) / self.horizon_sample_s - 1e-9)


def _len(doc: str, lo: float = 0.0, hi: float = 2.0) -> Any:
    return field(metadata=_num(lo, hi, "m", doc, lo_open=True, read_only=True))


def _mass(doc: str) -> Any:
    return field(metadata=_num(0.0, 100.0, "kg", doc, lo_open=True, read_only=True))


def _pos(doc: str, unit: str = "", hi: float = 1e9) -> Any:
    return field(metadata=_num(0.0, hi, unit, doc, lo_open=True, read_only=True))


@dataclass(frozen=True)
class SimConfig:
    """The simulated body (link figures) and the PyBullet physics (sim.yaml)."""

    ankle_height_m: float = _len("sole to ankle axis", hi=0.3)
    shank_length_m: float = _len("knee to ankle")
    thigh_length_m: float = _len("hip to knee")
    waist_height_m: float = _len("hip axis to waist joint", hi=0.5)
    torso_length_m: float = _len("waist joint to neck")
    head_offset_m: float = _len("neck to head centre", hi=0.5)
    head_radius_m: float = _len("head radius", hi=0.5)
    shoulder_width_m: float = _len("distance between the shoulders")
    upper_arm_length_m: float = _len("shoulder to elbow")
    forearm_length_m: float = _len("elbow to hand")
    pelvis_mass_kg: float = _mass("pelvis")
    torso_mass_kg: float = _mass("torso")
    head_mass_kg: float = _mass("head")
    upper_arm_mass_kg: float = _mass("upper arm")
    forearm_mass_kg: float = _mass("forearm with hand")
    thigh_mass_kg: float = _mass("thigh")
    shank_mass_kg: float = _mass("shank")
    foot_mass_kg: float = _mass("foot")
    joint_link_mass_kg: float = _mass("each small link between co-located joint axes")
    hip_torque_limit_nm: float = _pos("hip torque limit", "N m")
    knee_torque_limit_nm: float = _pos("knee torque limit", "N m")
    ankle_torque_limit_nm: float = _pos("ankle torque limit", "N m")
    upper_body_torque_limit_nm: float = _pos("waist, arm and head torque limit", "N m")
    leg_stiffness_nm_per_rad: float = _pos("leg joint impedance stiffness", "N m/rad", hi=1e5)
    leg_damping_nms_per_rad: float = _pos("leg joint impedance damping", "N m s/rad", hi=1e3)
    upper_body_stiffness_nm_per_rad: float = _pos("waist, arm and head joint stiffness", "N m/rad", hi=1e5)
    upper_body_damping_nms_per_rad: float = _pos("waist, arm and head joint damping", "N m s/rad", hi=1e3)
    engine: str = field(metadata=_choice(ENGINES, "physics engine (pybullet, or mujoco beside it)"))
    parallel_physics: bool = field(metadata=_flag("run the physics in its own process, beside the control"))
    physics_substeps: int = field(
        metadata=_num(1, 64, "", "physics steps per control period", read_only=True)
    )
    solver_iterations: int = field(metadata=_num(1, 1000, "", "PyBullet solver iterations", read_only=True))
    friction: float = _pos("sole friction coefficient", hi=5.0)
    spinning_friction: float = field(metadata=_num(0.0, 1.0, "m", "sole spinning friction", read_only=True))
    contact_stiffness: float = _pos("contact stiffness", "N/m")
    contact_damping: float = _pos("contact damping", "N s/m")
    settle_s: float = field(metadata=_num(0.0, 10.0, "s", "standing before the walk", read_only=True))
    fall_height_m: float = _len("base height below which the robot has fallen")
    fall_tilt_rad: float = _pos("pelvis tilt beyond which the robot has fallen", "rad", hi=3.2)
    upright_tilt_rad: float = _pos("pelvis tilt within which the robot counts as upright", "rad", hi=3.2)
    sensor_noise: bool = field(metadata=_flag("noise on what the simulated hardware measures"))
    noise_seed: int = field(metadata=_num(0, 2**31 - 1, "", "seed of the sensor noise", read_only=True))
    encoder_noise_rad: float = field(metadata=_num(0.0, 0.1, "rad", "joint angle noise", read_only=True))
    joint_velocity_noise_radps: float = field(
        metadata=_num(0.0, 10.0, "rad/s", "joint velocity noise (1 sigma)", read_only=True)
    )
    joint_effort_noise_nm: float = field(metadata=_num(0.0, 100.0, "N m", "torque noise", read_only=True))
    gyro_noise_radps: float = field(metadata=_num(0.0, 1.0, "rad/s", "gyro noise (1 sigma)", read_only=True))
    accelerometer_noise_mps2: float = field(
        metadata=_num(0.0, 10.0, "m/s^2", "accelerometer noise (1 sigma)", read_only=True)
    )
    imu_orientation_noise_rad: float = field(
        metadata=_num(0.0, 0.1, "rad", "IMU orientation noise per axis (1 sigma)", read_only=True)
    )
    ft_force_noise_n: float = field(metadata=_num(0.0, 100.0, "N", "F/T force noise", read_only=True))
    ft_moment_noise_nm: float = field(metadata=_num(0.0, 10.0, "N m", "F/T moment noise", read_only=True))


@dataclass(frozen=True)
class ControlConfig:
    """The robot's controller (control.yaml): gains of the whole-body controller, IK effort."""

    attitude_stiffness_nm_per_rad: float = field(
        metadata=_num(0.0, 1e5, "N m/rad", "pelvis attitude stiffness (stance legs)", read_only=True)
    )
    attitude_damping_nms_per_rad: float = field(
        metadata=_num(0.0, 1e4, "N m s/rad", "pelvis attitude damping (stance legs)", read_only=True)
    )
    com_damping_ns_per_m: float = field(
        metadata=_num(0.0, 1e5, "N s/m", "COM velocity damping (stance legs)", read_only=True)
    )
    com_feedback_gain: float = field(
        metadata=_num(0.0, 1.0, "", "share of the measured COM state", read_only=True)
    )
    ik_solver: str = field(
        metadata=_choice(
            ("analytic", "gauss_newton"), "the control cycle's IK (legs in closed form, or iterated)"
        )
    )
    preview_horizon_s: float = field(
        metadata=_num(0.0, 1.0, "s", "how far each command's preview reaches (0: none)", read_only=True)
    )
    preview_period_s: float = field(
        metadata=_num(0.0, 1.0, "s", "a new preview this often (0: with every command)", read_only=True)
    )
    ik_iterations_per_cycle: int = field(
        metadata=_num(1, 100, "", "Gauss-Newton IK iterations per control cycle", read_only=True)
    )
    fall_tilt_rad: float = field(
        metadata=_num(
            0.1, 3.2, "rad", "pelvis tilt (IMU) at which the robot has fallen: walking stops", read_only=True
        )
    )
    stabilizer: bool = field(metadata=_flag("DCM feedback on the planned ZMP (control/stabilizer.py)"))
    dcm_gain: float = field(
        metadata=_num(
            1.0, 20.0, "", "k_p: commanded ZMP = planned + k_p DCM error", lo_open=True, read_only=True
        )
    )
    dcm_integral_gain: float = field(
        metadata=_num(0.0, 100.0, "1/s", "k_i: integral of the DCM error", read_only=True)
    )
    dcm_integral_leak_s: float = field(
        metadata=_num(
            0.0, 100.0, "s", "time constant the DCM error integral leaks with", lo_open=True, read_only=True
        )
    )
    foot_damping_rad_per_nms: float = field(
        metadata=_num(0.0, 1.0, "rad/(N m s)", "ankle admittance on the CoP torque error", read_only=True)
    )
    foot_damping_leak_s: float = field(
        metadata=_num(
            0.0, 10.0, "s", "the ankle offset of an unloaded foot returns in", lo_open=True, read_only=True
        )
    )
    foot_force_admittance_m_per_ns: float = field(
        metadata=_num(0.0, 0.1, "m/(N s)", "sole height rate per N of load error (0: off)", read_only=True)
    )
    foot_force_leak_s: float = field(
        metadata=_num(
            0.0, 10.0, "s", "the sole height offset returns to the plan's in", lo_open=True, read_only=True
        )
    )
    foot_force_max_offset_m: float = field(
        metadata=_num(0.0, 0.1, "m", "largest height offset of either sole", read_only=True)
    )
    touchdown_force_n: float = field(
        metadata=_num(0.0, 1e4, "N", "a swing sole's load that ends its swing early (0: off)", read_only=True)
    )
    touchdown_window_s: float = field(
        metadata=_num(0.0, 0.5, "s", "how early before its landing a contact ends a swing", read_only=True)
    )
    touchdown_min_lead_s: float = field(
        metadata=_num(0.0, 0.5, "s", "a contact this near its landing ends no swing", read_only=True)
    )
    stabilizer_sole_margin_m: float = field(
        metadata=_num(0.0, 0.05, "m", "the commanded CoP stays this far inside each sole", read_only=True)
    )
    step_adjustment: bool = field(
        metadata=_flag("move the swing foot's foothold from the measured DCM (control/step_adjuster.py)")
    )
    step_adjust_deadband_m: float = field(
        metadata=_num(0.0, 0.2, "m", "foothold change the ZMP in the foot takes instead", read_only=True)
    )
    step_adjust_max_outward_m: float = field(
        metadata=_num(0.0, 0.5, "m", "largest foothold move away from the stance foot", read_only=True)
    )
    step_adjust_max_forward_m: float = field(
        metadata=_num(0.0, 0.5, "m", "largest foothold move ahead along the walk", read_only=True)
    )
    step_adjust_max_backward_m: float = field(
        metadata=_num(0.0, 0.5, "m", "largest foothold move back along the walk", read_only=True)
    )
    step_adjust_freeze_s: float = field(
        metadata=_num(0.0, 1.0, "s", "the foothold holds in the swing's last", read_only=True)
    )
    step_adjust_max_rate_mps: float = field(
        metadata=_num(0.0, 20.0, "m/s", "fastest change of the foothold", lo_open=True, read_only=True)
    )
    step_adjust_dcm_time_constant_s: float = field(
        metadata=_num(0.0, 1.0, "s", "the observed DCM error follows the estimate's", read_only=True)
    )


@dataclass(frozen=True)
class EstimationConfig:
    """The robot's state estimator (estimation.yaml)."""

    contact_on_n: float = field(
        metadata=_num(0.0, 1e4, "N", "a foot above this is in contact", read_only=True)
    )
    contact_off_n: float = field(
        metadata=_num(0.0, 1e4, "N", "a foot below this leaves contact", read_only=True)
    )
    com_velocity_time_constant_s: float = field(
        metadata=_num(0.0, 1.0, "s", "low-pass of the kinematic COM velocity (0: none)", read_only=True)
    )
    ft_force_range_n: float = field(
        metadata=_num(
            1.0, 1e5, "N", "F/T force range (per axis): a reading past it is dropped", read_only=True
        )
    )
    ft_moment_range_nm: float = field(
        metadata=_num(0.1, 1e4, "N m", "F/T moment range (per axis): past it, dropped", read_only=True)
    )
    gyro_range_radps: float = field(
        metadata=_num(0.1, 1e3, "rad/s", "gyro range (per axis): past it, dropped", read_only=True)
    )
    accel_range_mps2: float = field(
        metadata=_num(1.0, 1e4, "m/s^2", "accelerometer range (per axis): past it, dropped", read_only=True)
    )
    encoder_margin_rad: float = field(
        metadata=_num(0.0, 3.0, "rad", "an encoder past its joint's stop by more: dropped", read_only=True)
    )
    max_reading_gap_s: float = field(
        metadata=_num(
            0.004, 10.0, "s", "a reading stamped later after the last estimate: dropped", read_only=True
        )
    )
    restart_after_cycles: int = field(
        metadata=_num(2, 10000, "", "complete cycles in line off the robot's time: a restart", read_only=True)
    )


TERRAIN_BOX_KEYS = ("x", "y", "yaw", "length", "width", "height")
MAX_SLOPE_DEG = 15.0
MAX_BOX_HEIGHT_M = 0.3


@dataclass(frozen=True)
class TerrainBox:
    """A box on the floor (world): centre ``x``, ``y`` (m), ``yaw`` (rad), ``length`` along its
    yaw, ``width`` across it and ``height`` above the floor (m)."""

    x: float
    y: float
    yaw: float
    length: float
    width: float
    height: float

    def covers(self, x: float, y: float) -> bool:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.x, y - self.y
        return abs(c * dx + s * dy) <= 0.5 * self.length and abs(-s * dx + c * dy) <= 0.5 * self.width


@dataclass(frozen=True)
class Terrain:
    """The floor the simulated robot walks on (``--terrain FILE.yaml``, the bridge's ``terrain``):
    the floor plane tilted ``slope_deg`` (about the world x axis, then y; through the origin) and
    boxes standing on it. The simulator builds it; nothing of the robot's own stack reads it."""

    boxes: tuple[TerrainBox, ...] = ()
    slope_deg: tuple[float, float] = (0.0, 0.0)
    name: str = ""

    @property
    def flat(self) -> bool:
        return not self.boxes and self.slope_deg == (0.0, 0.0)

    @property
    def label(self) -> str:
        """What the outputs call this floor: "flat", or its file's name ("custom" without one)."""
        return "flat" if self.flat else self.name or "custom"

    def floor_rotation(self) -> tuple[tuple[float, float, float], ...]:
        """The floor's rotation ``Rx(slope x) Ry(slope y)`` (rows), the world's for a level floor."""
        a, b = (math.radians(v) for v in self.slope_deg)
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        return ((cb, 0.0, sb), (sa * sb, ca, -sa * cb), (-ca * sb, sa, ca * cb))

    def plane_height(self, x: float, y: float) -> float:
        """The tilted floor plane's height (m) at world ``(x, y)``."""
        (_, _, nx), (_, _, ny), (_, _, nz) = self.floor_rotation()  # the floor's normal: R e_z
        return -(nx * x + ny * y) / nz

    def box_pose(self, box: TerrainBox) -> tuple[tuple[float, float, float], tuple[float, ...]]:
        """A box's centre (world, m) and its rotation (rows): standing on the tilted floor at its
        ``(x, y)``, turned ``yaw`` about the floor's normal."""
        r = self.floor_rotation()
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        yawed = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
        rotation = tuple(
            tuple(sum(r[i][k] * yawed[k][j] for k in range(3)) for j in range(3)) for i in range(3)
        )
        lift = 0.5 * box.height
        base = (box.x, box.y, self.plane_height(box.x, box.y))
        centre = tuple(base[i] + r[i][2] * lift for i in range(3))
        return centre, rotation

    def height_at(self, x: float, y: float) -> float:
        """The floor's height (m) at world ``(x, y)``: the plane's, or the top of the highest box there."""
        floor = self.plane_height(x, y)
        tops = [self.plane_height(b.x, b.y) + b.height for b in self.boxes if b.covers(x, y)]
        return max([floor, *tops])


def load_terrain(path: Path | str) -> Terrain:
    """A terrain file (``config/terrain/``): ``boxes:`` a list of ``{x, y, yaw, length, width,
    height}`` (m, rad, world; on the floor) and ``slope_deg: {x, y}``; ConfigError with a one-line
    reason when it is not that."""
    where = f"terrain {path}"
    try:
        raw = yaml.safe_load(read_text_file(Path(path), "terrain"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict) or set(raw) - {"boxes", "slope_deg"}:
        raise ConfigError(f"{where}: expected the keys boxes and slope_deg only")

    def number(value: Any, what: str, lo: float, hi: float, lo_open: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where}: {what} must be a finite number, got {value!r}")
        if (value <= lo if lo_open else value < lo) or value > hi:
            raise ConfigError(f"{where}: {what} must be in {'(' if lo_open else '['}{lo}, {hi}], got {value}")
        return float(value)

    slope = raw.get("slope_deg") or {"x": 0.0, "y": 0.0}
    if not isinstance(slope, dict) or set(slope) != {"x", "y"}:
        raise ConfigError(f"{where}: slope_deg must be {{x: DEG, y: DEG}}")
    tilt = tuple(number(slope[a], f"slope_deg.{a}", -MAX_SLOPE_DEG, MAX_SLOPE_DEG) for a in ("x", "y"))
    boxes = raw.get("boxes") or []
    if not isinstance(boxes, list):
        raise ConfigError(f"{where}: boxes must be a list")
    spans = {"x": (-1e3, 1e3), "y": (-1e3, 1e3), "yaw": (-10.0, 10.0), "length": (0.0, 100.0)}
    spans |= {"width": (0.0, 100.0), "height": (0.0, MAX_BOX_HEIGHT_M)}
    parsed = []
    for i, box in enumerate(boxes):
        if not isinstance(box, dict) or set(box) != set(TERRAIN_BOX_KEYS):
            raise ConfigError(f"{where}: box {i} must give exactly {', '.join(TERRAIN_BOX_KEYS)}")
        values = {
            k: number(box[k], f"box {i} {k}", *spans[k], lo_open=k in ("length", "width", "height"))
            for k in TERRAIN_BOX_KEYS
        }
        parsed.append(TerrainBox(**values))
    return Terrain(tuple(parsed), tilt, Path(path).stem)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Config:
    """Everything the planner and the simulator need; one instance serves every case."""

    robot: RobotConfig
    gait: GaitConfig
    mpc: MpcConfig
    control: ControlConfig
    sim: SimConfig
    estimation: EstimationConfig
    # The simulated floor (not a section of config/: a file given per run, ``--terrain``): the
    # simulator builds it, and the robot's own stack is not told of it.
    terrain: Terrain = Terrain()

    # A Config is hashed and compared as a key of what is made once per plan and configuration
    # (``FootstepPlan.made_once``, momentum.py), and pickled with every walk the planning worker
    # sends back, three times in an answer (planning/worker.py): 45 us to unpickle each, and its
    # hash (all its fields, each time) 30 us. So it pickles as the tuple of its values, and a
    # process takes back the Config it already holds of those values (``_config_of``): one object
    # for one configuration, which every ``is`` check then finds, its hash that of the tuple.
    def _values(self) -> tuple:
        values = self.__dict__.get("_values_cache")
        if values is None:
            sections = tuple(
                tuple(getattr(section, f.name) for f in dataclasses.fields(section))
                for section in (self.robot, self.gait, self.mpc, self.control, self.sim, self.estimation)
            )
            values = (*sections, self.terrain)
            object.__setattr__(self, "_values_cache", values)  # not a field: not compared, not pickled
        return values

    def __hash__(self) -> int:
        return hash(self._values())

    def __reduce__(self) -> tuple:
        values = self._values()
        _INTERNED.setdefault(values, self)  # the one a pickle of these values comes back as, here
        return _config_of, (values,)


_INTERNED: weakref.WeakValueDictionary[tuple, Config] = weakref.WeakValueDictionary()


def _config_of(values: tuple) -> Config:
    """The Config of ``values`` (``Config._values``; unpickling): the one this process holds, if it
    holds one, else a new one."""
    config = _INTERNED.get(values)
    if config is None:
        *sections, terrain = values
        classes = (RobotConfig, GaitConfig, MpcConfig, ControlConfig, SimConfig, EstimationConfig)
        config = Config(*(cls(*fields) for cls, fields in zip(classes, sections, strict=True)), terrain)
        _INTERNED[values] = config
    return config


SECTIONS: dict[str, type] = {
    "robot": RobotConfig,
    "gait": GaitConfig,
    "mpc": MpcConfig,
    "control": ControlConfig,
    "sim": SimConfig,
    "estimation": EstimationConfig,
}


def field_specs(cls: type) -> dict[str, dict[str, Any]]:
    """Name -> metadata (range, unit, doc, type) for each field of a config section."""
    return {f.name: {**f.metadata, "type": f.type} for f in dataclasses.fields(cls)}


def check_value(section: str, name: str, value: Any, spec: dict[str, Any]) -> Any:
    """Validate and coerce one value against its spec; raise ConfigError with a one-line reason."""
    where = f"{section}.{name}"
    if "flag" in spec:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if "choices" in spec:
        if not isinstance(value, str) or value not in spec["choices"]:
            raise ConfigError(f"{where} must be one of {', '.join(spec['choices'])}, got {value!r}")
        return value
    is_int = spec["type"] in (int, "int")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ConfigError(f"{where} must be a number, got {value!r}") from None
        else:
            raise ConfigError(f"{where} must be a number, got {value!r}")
    if math.isnan(value):
        raise ConfigError(f"{where} must be a number, got NaN")
    if math.isinf(value) and not (spec["allow_inf"] and value > 0):
        raise ConfigError(f"{where} must be finite, got {value}")
    if is_int:
        if value != int(value):
            raise ConfigError(f"{where} must be a whole number, got {value}")
        value = int(value)
    lo, hi, unit = spec["lo"], spec["hi"], f" {spec['unit']}" if spec["unit"] else ""
    if lo is not None and (value <= lo if spec["lo_open"] else value < lo):
        op = ">" if spec["lo_open"] else ">="
        raise ConfigError(f"{where} must be {op} {lo}{unit}, got {value}")
    if hi is not None and value > hi:
        raise ConfigError(f"{where} must be <= {hi}{unit}, got {value}")
    return value if is_int else float(value)


def build_section(section: str, values: dict[str, Any]) -> Any:
    """Build one validated section dataclass from a mapping; unknown or missing keys are errors."""
    cls = SECTIONS[section]
    specs = field_specs(cls)
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ConfigError(f"{section}: unknown setting(s) {', '.join(unknown)}")
    missing = sorted(set(specs) - set(values))
    if missing:
        raise ConfigError(f"{section}: missing setting(s) {', '.join(missing)}")
    checked = {name: check_value(section, name, values[name], spec) for name, spec in specs.items()}
    return cls(**checked)


def default_config_dir() -> Path:
    """The config/ folder: $IRF_GAIT_CONFIG_DIR, the source checkout, or the ament share directory."""
    env = os.environ.get("IRF_GAIT_CONFIG_DIR")
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[1] / "config"
    if checkout.is_dir():
        return checkout
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("irf_gait_ros")) / "config"
    except (ImportError, LookupError):
        return checkout


def read_number_rows(
    path: Path, what: str, columns: int, form: str, more_allowed: bool = False, separators: str = ","
) -> list[tuple[int, tuple[float, ...]]]:
    """The rows of numbers of a CSV input (``--path``, ``--twist-schedule``): per line ``columns``
    numbers separated by any of ``separators``, with their line numbers. Blank lines and ``#``
    comments are skipped and a first line that is not numbers is the header; any other such line
    is a ConfigError naming it (``line N is not <form>: '...'``). ``more_allowed``: further columns
    are ignored."""
    rows: list[tuple[int, tuple[float, ...]]] = []
    header_allowed = True
    for number, line in enumerate(read_text_file(path, what).splitlines(), 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        for separator in separators[1:]:
            text = text.replace(separator, separators[0])
        fields = [f.strip() for f in text.split(separators[0])]
        try:
            if len(fields) < columns or (len(fields) > columns and not more_allowed):
                raise ValueError
            values = tuple(float(f) for f in fields[:columns])
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue  # the header
            raise ConfigError(f"{what} {path}: line {number} is not {form}: {line.strip()!r}") from None
        header_allowed = False
        rows.append((number, values))
    return rows


def read_text_file(path: Path, what: str) -> str:
    """The text of an input file (UTF-8), or ConfigError with a one-line reason: missing, a folder,
    not readable, or not text. ``what`` names the input for the message (``--path``, ``config``)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{what} {path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {path}: is a folder, not a file") from None
    except PermissionError:
        raise ConfigError(f"{what} {path}: not readable (permission denied)") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path}: not a UTF-8 text file (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path}: cannot be read ({exc.strerror or exc})") from None


def load_config(config_dir: Path | str | None = None) -> Config:
    """Load robot, gait, mpc, control, sim and estimation .yaml from one folder, validated."""
    folder = Path(config_dir) if config_dir is not None else default_config_dir()
    sections: dict[str, Any] = {}
    for section in SECTIONS:
        path = folder / f"{section}.yaml"
        if not path.exists():
            raise ConfigError(f"config file not found: {path}")
        try:
            raw = yaml.safe_load(read_text_file(path, "config file"))
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(raw, dict) or not isinstance(raw.get(section), dict):
            raise ConfigError(f"{path}: expected a top-level '{section}:' mapping")
        sections[section] = build_section(section, raw[section])
    config = Config(**sections)
    check_consistency(config)
    return config


def check_consistency(config: Config) -> None:
    """Cross-field checks that a single range cannot express."""
    mpc = config.mpc
    if mpc.horizon_sample_s < mpc.control_period_s:
        raise ConfigError("mpc.horizon_sample_s must be >= mpc.control_period_s")
    if 2 * mpc.zmp_margin_m >= min(config.robot.foot_width_m, config.robot.foot_length_m):
        raise ConfigError("mpc.zmp_margin_m leaves no allowable ZMP region inside the foot")
    if (
        mpc.zmp_margin_forward_m < mpc.zmp_margin_m
        or 2 * mpc.zmp_margin_forward_m >= config.robot.foot_length_m
    ):
        raise ConfigError(
            "mpc.zmp_margin_forward_m must be >= mpc.zmp_margin_m and leave room inside the sole"
        )
