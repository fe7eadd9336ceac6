"""The message types a bag of this project holds: Jazzy's typestore (rosbags) plus irf_gait_msgs,
read from their ``.msg`` files (the source checkout, or the installed share). No rclpy: the
offline simulation writes bags with it too (``tools/sim_bag.py``)."""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from irf_gait_ros.errors import ConfigError

MSG_DEFS = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
ACTION_DEFS = MSG_DEFS.parent / "action"


def check_new_bag_folder(path: Path) -> Path:
    """``path`` as the folder of a new bag, or ConfigError when it exists (rosbag2 writes a bag into
    a folder of its own and never over another one)."""
    path = Path(path)
    if path.exists():
        raise ConfigError(f"--bag {path}: already exists (a bag is written to a new folder)")
    return path


def typestore_with_our_messages():
    """Jazzy's typestore with irf_gait_msgs added: their messages and the topics of their actions
    (the .msg and .action files of the checkout, or of the installed share)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    messages = MSG_DEFS if MSG_DEFS.is_dir() else _installed_folder("msg")
    actions = ACTION_DEFS if ACTION_DEFS.is_dir() else _installed_folder("action")
    types = {}
    for path in sorted(messages.glob("*.msg")):
        types |= get_types_from_msg(path.read_text(), f"irf_gait_msgs/msg/{path.stem}")
    for path in sorted(actions.glob("*.action")):
        types |= action_types(path.read_text(), f"irf_gait_msgs/action/{path.stem}")
    typestore.register(types)
    return typestore


def action_types(text: str, name: str) -> dict:
    """The message types an action ``name`` (``pkg/action/Name``) brings, as rosidl generates them:
    its goal, result and feedback, and the feedback topic's message (the goal's id beside the
    feedback), which is the one a bag records (``/<action>/_action/feedback``).

    The feedback inside that message is registered as ``pkg/msg/Name_Feedback`` too, and the
    message refers to it by that name: rosbags writes a bag's schemas (MCAP's ros2msg) only for
    nested types under ``msg/``. The bytes are the same, the topic keeps its rosidl type name, and
    every field reads back by name."""
    parts: list[list[str]] = [[]]
    for line in text.splitlines():
        if line.strip() == "---":
            parts.append([])
        else:
            parts[-1].append(line)
    if len(parts) != 3:
        raise ValueError(f"{name}: an action has goal, result and feedback, separated by ---")
    package, _, action = name.split("/")
    types = {}
    for suffix, lines in zip(("Goal", "Result", "Feedback"), parts, strict=True):
        types |= get_types_from_msg("\n".join(lines), f"{name}_{suffix}")
    nested = f"{package}/msg/{action}_Feedback"
    types |= get_types_from_msg("\n".join(parts[2]), nested)
    feedback_message = f"unique_identifier_msgs/msg/UUID goal_id\n{nested} feedback"
    types |= get_types_from_msg(feedback_message, f"{name}_FeedbackMessage")
    return types


def _installed_folder(kind: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("irf_gait_msgs")) / kind
