"""The message types a bag of this project holds: Jazzy's typestore (rosbags) plus irf_gait_msgs,
read from their ``.msg`` files (the source checkout, or the installed share). No rclpy: the
offline simulation writes bags with it too (``tools/sim_bag.py``)."""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from irf_gait_ros.errors import ConfigError

MSG_DEFS = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def check_new_bag_folder(path: Path) -> Path:
    """``path`` as the folder of a new bag, or ConfigError when it exists (rosbag2 writes a bag into
    a folder of its own and never over another one)."""
    path = Path(path)
    if path.exists():
        raise ConfigError(f"--bag {path}: already exists (a bag is written to a new folder)")
    return path


def typestore_with_our_messages():
    """Jazzy's typestore with irf_gait_msgs added (their .msg files, or the installed share)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    folder = MSG_DEFS if MSG_DEFS.is_dir() else _installed_msg_folder()
    types = {}
    for path in sorted(folder.glob("*.msg")):
        types |= get_types_from_msg(path.read_text(), f"irf_gait_msgs/msg/{path.stem}")
    typestore.register(types)
    return typestore


def _installed_msg_folder() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("irf_gait_msgs")) / "msg"
