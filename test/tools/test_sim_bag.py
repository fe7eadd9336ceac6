"""`irf-gait sim --bag`: the offline walk as a rosbag2 (MCAP) that reads back with rosbags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.ros.bag_types import typestore_with_our_messages
from irf_gait_ros.tools.sim_bag import write_sim_bag
from irf_gait_ros.tools.sim_run import run_sim


def test_sim_bag_holds_the_log_as_the_nodes_topics(tmp_path: Path) -> None:
    config = load_config()
    result = run_sim(config, WalkRequest.from_defaults(config.gait, steps=2))
    counts = write_sim_bag(result, tmp_path / "bag")
    cycles = len(result.log.t)
    with AnyReader([tmp_path / "bag"], default_typestore=typestore_with_our_messages()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        setpoints = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages([c for c in reader.connections if c.topic == "/gait_setpoint"])
        ]
    assert types["/gait_setpoint"] == "irf_gait_msgs/msg/GaitSetpoint"
    assert types["/ground_truth/com_state"] == "irf_gait_msgs/msg/ComState"
    assert types["/foot_wrench/left"] == "geometry_msgs/msg/WrenchStamped"
    assert counts["/gait_setpoint"] == counts["/foot_wrench/left"] == cycles
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in setpoints])
    assert np.allclose(np.diff(stamps), config.mpc.control_period_s)
    zmp = np.array([[m.zmp.x, m.zmp.y] for m in setpoints])
    assert np.allclose(zmp, np.array(result.log.zmp_ref))
