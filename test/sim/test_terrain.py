"""Floors that are not flat (``--terrain``, ``config/terrain/``): the file's checks, its geometry,
and the robot standing on it on both engines, where the floor and the boxes carry it."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from irf_gait_ros.config import Terrain, TerrainBox, default_config_dir, load_config, load_terrain
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.robot.description import SIDES
from sim_bridge.engines import make_simulator

CONFIG = load_config()
QUIET = dataclasses.replace(CONFIG, sim=dataclasses.replace(CONFIG.sim, sensor_noise=False))
EXAMPLES = default_config_dir() / "terrain"


def test_the_example_floors_load() -> None:
    names = sorted(p.stem for p in EXAMPLES.glob("*.yaml"))
    assert names == ["slope_2deg", "step_down", "step_up"]
    up, down, slope = (load_terrain(EXAMPLES / f"{n}.yaml") for n in ("step_up", "step_down", "slope_2deg"))
    assert len(up.boxes) == 2 and all(b.height == 0.01 for b in up.boxes) and up.slope_deg == (0.0, 0.0)
    assert down.height_at(0.0, 0.0) == pytest.approx(0.01) and down.height_at(0.6, 0.0) == 0.0
    assert slope.boxes == () and slope.slope_deg == (0.0, -2.0) and not slope.flat and Terrain().flat


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("boxes: []\nslope_deg: {x: 0, y: 0}\nstairs: 3\n", "expected the keys boxes and slope_deg only"),
        ("boxes:\n  - {x: 0, y: 0, yaw: 0, length: 1, width: 1}\n", "box 0 must give exactly"),
        ("boxes:\n  - {x: 0, y: 0, yaw: 0, length: 1, width: 1, height: -0.01}\n", "box 0 height must be in"),
        (
            "boxes:\n  - {x: .nan, y: 0, yaw: 0, length: 1, width: 1, height: 0.01}\n",
            "must be a finite number",
        ),
        ("slope_deg: {x: 40, y: 0}\n", "slope_deg.x must be in [-15.0, 15.0]"),
        ("slope_deg: 2\n", "slope_deg must be {x: DEG, y: DEG}"),
        ("boxes: {x: 1}\n", "boxes must be a list"),
        ("boxes: [\n", "not valid YAML"),
    ],
)
def test_a_bad_terrain_file_is_a_one_line_error(tmp_path: Path, text: str, reason: str) -> None:
    path = tmp_path / "floor.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=None) as caught:
        load_terrain(path)
    assert reason in str(caught.value) and "\n" not in str(caught.value), str(caught.value)


def test_the_geometry_of_a_tilted_floor_and_a_turned_box() -> None:
    tilted = Terrain((TerrainBox(1.0, 0.5, 0.3, 0.4, 0.2, 0.02),), (1.5, -2.0))
    r = np.array(tilted.floor_rotation())
    assert np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    normal = r[:, 2]
    for x, y in ((0.7, -0.3), (-2.0, 1.0)):  # the plane: through the origin, normal R e_z
        assert np.dot(normal, [x, y, tilted.plane_height(x, y)]) == pytest.approx(0.0, abs=1e-12)
    centre, rotation = tilted.box_pose(tilted.boxes[0])
    base = np.array([1.0, 0.5, tilted.plane_height(1.0, 0.5)])
    assert np.allclose(np.array(centre) - base, 0.01 * normal)  # half its height along the normal
    assert np.allclose(np.array(rotation)[:, 2], normal)
    box = tilted.boxes[0]
    assert box.covers(1.0 + 0.19 * math.cos(0.3), 0.5 + 0.19 * math.sin(0.3))  # along its yaw
    assert not box.covers(1.0 + 0.19 * math.cos(0.3 + math.pi / 2), 0.5 + 0.19 * math.sin(0.3 + math.pi / 2))


def _standing(engine: str, terrain: Terrain):
    config = dataclasses.replace(QUIET, sim=dataclasses.replace(QUIET.sim, engine=engine), terrain=terrain)
    robot = make_simulator(config)
    try:
        sample = robot.place_and_settle(GaitController(config).standing_command().joints)
        for _ in range(50):
            sample = robot.advance()
        return sample
    finally:
        robot.close()


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_the_robot_stands_on_the_floor_it_is_given(engine: str) -> None:
    """On the 1 cm platform the robot stands 1 cm higher, as on the floor; on the 2-degree slope its
    soles lie on the tilted plane. Both feet carry the weight and the ZMP stays in the support. (On
    the slope the standing robot leans back with the floor and rocks on its heels, the ZMP 1-7 cm
    behind the feet's middle: standing, the controller holds its pose without balance feedback.)"""
    flat = _standing(engine, Terrain())
    weight = CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2
    for name in ("step_down", "slope_2deg"):
        terrain = load_terrain(EXAMPLES / f"{name}.yaml")
        sample = _standing(engine, terrain)
        for side in SIDES:
            x, y, z = sample.sole[side]
            assert z == pytest.approx(terrain.height_at(x, y), abs=1.5e-3), (name, side, z)
            normal = sample.sole_rotation[side][:, 2]
            floor_normal = np.array(terrain.floor_rotation())[:, 2]
            assert np.degrees(np.arccos(min(1.0, float(normal @ floor_normal)))) < 0.3, (name, side)
        total = sum(sample.wrench[s][2] for s in SIDES)
        assert total == pytest.approx(weight, rel=0.03), (name, total)
        middle = 0.5 * (sample.sole["left"][:2] + sample.sole["right"][:2])
        offset = sample.zmp - middle
        inside = 0.5 * CONFIG.robot.foot_length_m - 0.01, 0.5 * CONFIG.robot.hip_width_m
        assert abs(offset[0]) < inside[0] and abs(offset[1]) < inside[1], (name, sample.zmp, middle)
        assert sample.pelvis.tilt_rad < CONFIG.sim.upright_tilt_rad, (name, sample.pelvis.tilt_rad)
        if name == "step_down":
            assert sample.com[2] - flat.com[2] == pytest.approx(0.01, abs=1e-3)
            assert np.linalg.norm(offset) < 0.005 and sample.pelvis.tilt_rad < 0.005


def test_on_a_flat_floor_pybullet_reads_the_same_contacts_as_before() -> None:
    """The contacts are taken with the floor and every box (``_floor_contacts``): on the flat floor
    they are exactly the robot's contacts with the plane."""
    robot = make_simulator(QUIET)
    try:
        robot.place_and_settle(GaitController(QUIET).standing_command().joints)
        mine = robot._floor_contacts()
        plane = robot.client.getContactPoints(robot.robot, robot.floor)
        assert len(mine) == len(plane) >= 4
        assert [(p[6], p[9]) for p in mine] == [(p[6], p[9]) for p in plane]
    finally:
        robot.close()


def test_sim_walks_onto_the_step_and_says_where_it_met_it(tmp_path: Path) -> None:
    """`irf-gait sim --terrain`: the walk is told nothing of the 1 cm step under its third swing's
    foothold; ``sim.json`` names the floor and the step that meets it, and the robot walks on."""
    import json

    from irf_gait_ros.tools.cli import main

    assert (
        main(["sim", "--steps", "4", "--terrain", str(EXAMPLES / "step_up.yaml"), "--out", str(tmp_path)])
        == 0
    )
    summary = json.loads((tmp_path / "sim.json").read_text())["summary"]
    assert summary["terrain"] == "step_up" and summary["terrain_met_at_step"] == 3
    assert summary["fell"] is False and summary["steps_completed"] == 4


def test_a_terrain_flag_naming_a_bad_file_is_one_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = tmp_path / "floor.yaml"
    bad.write_text("boxes: [{x: 1}]\n")
    binary = Path(sys.executable).parent / "irf-gait"
    for path, reason in ((bad, "box 0 must give exactly"), (tmp_path / "none.yaml", "no such file")):
        proc = subprocess.run(
            [str(binary), "sim", "--terrain", str(path), "--out", str(tmp_path / "out")],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and reason in proc.stderr, proc.stderr
