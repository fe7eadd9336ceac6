"""Config sections as ROS 2 parameters: declared with descriptors, validated when set.

The ranges and units come from the dataclass metadata in ``config.py``, so a parameter is refused
by the same check (and with the same message) as a bad YAML value or CLI flag.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from irf_gait_ros.config import SECTIONS, Config, build_section, check_consistency, field_specs, load_config
from irf_gait_ros.errors import ConfigError


def _descriptor(name: str, spec: dict[str, Any]) -> ParameterDescriptor:
    unit = f" [{spec['unit']}]" if spec.get("unit") else ""
    descriptor = ParameterDescriptor(
        name=name, description=f"{spec['doc']}{unit}", read_only=bool(spec.get("read_only"))
    )
    if "flag" in spec:
        return descriptor
    if "choices" in spec:
        descriptor.additional_constraints = "one of: " + ", ".join(spec["choices"])
        return descriptor
    lo, hi = spec["lo"], spec["hi"]
    if spec["type"] in (int, "int"):
        descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif not spec.get("allow_inf") and lo is not None and hi is not None:
        # Open lower bounds are enforced by the validator; the descriptor states the closed range.
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
    else:
        descriptor.additional_constraints = f">{'' if spec['lo_open'] else '='} {lo}" + (
            ", inf allowed" if spec.get("allow_inf") else ""
        )
    return descriptor


def node_config(node: Node, sections: tuple[str, ...]) -> Config:
    """A node's configuration: the ``config/`` defaults of ``sections``, declared as its parameters
    and read back with any command-line overrides, validated."""
    defaults = load_config()
    declare_config(node, defaults, sections)
    return read_config(node, defaults, sections)


def declare_config(node: Node, config: Config, sections: tuple[str, ...]) -> None:
    """Declare every field of ``sections`` as `section.name` with its descriptor and YAML default.

    Overrides given on the command line (``--ros-args -p gait.steps:=6``) win over the defaults and
    are validated: an invalid override raises ConfigError before the node starts its work.
    """
    for section in sections:
        values = dataclasses.asdict(getattr(config, section))
        for name, spec in field_specs(SECTIONS[section]).items():
            value = values[name]
            if isinstance(value, float) and math.isinf(value):
                value = float("inf")
            node.declare_parameter(f"{section}.{name}", value, _descriptor(f"{section}.{name}", spec))
    read_config(node, config, sections)  # validates command-line overrides
    node.add_on_set_parameters_callback(lambda params: _validate_update(node, config, sections, params))


def read_config(
    node: Node, defaults: Config, sections: tuple[str, ...], updates: dict[str, Any] | None = None
) -> Config:
    """The node's parameters of ``sections`` (with optional pending updates) over ``defaults``
    (the sections the node does not declare), as a validated Config."""
    updates = updates or {}
    built = {}
    for section, cls in SECTIONS.items():
        if section not in sections:
            built[section] = getattr(defaults, section)
            continue
        values = {}
        for name in field_specs(cls):
            full = f"{section}.{name}"
            values[name] = updates[full] if full in updates else node.get_parameter(full).value
        built[section] = build_section(section, values)
    config = Config(**built)
    check_consistency(config)
    return config


def _validate_update(
    node: Node, defaults: Config, sections: tuple[str, ...], params: list[Parameter]
) -> SetParametersResult:
    try:
        read_config(node, defaults, sections, {p.name: p.value for p in params})
    except ConfigError as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


def describe(config: Config, sections: tuple[str, ...]) -> str:
    """One log line per section with the values that were loaded."""
    lines = []
    for section in sections:
        values = dataclasses.asdict(getattr(config, section))
        lines.append(f"{section}: " + ", ".join(f"{k}={v}" for k, v in values.items()))
    return "\n".join(lines)
