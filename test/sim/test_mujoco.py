"""The second physics engine: the same robot on MuJoCo as on PyBullet, standing and walking."""

import dataclasses
from contextlib import contextmanager

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.gait_controller import GaitController
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.robot.description import SIDES
from sim_bridge.engines import make_simulator
from sim_bridge.mujoco_sim import MujocoRobot
from sim_bridge.simulation import SimulatedRobot

CONFIG = load_config()
QUIET = dataclasses.replace(CONFIG, sim=dataclasses.replace(CONFIG.sim, sensor_noise=False))


def _engine(config, engine: str):
    return dataclasses.replace(config, sim=dataclasses.replace(config.sim, engine=engine))


@contextmanager
def _at_rest(engine: str, config=QUIET):
    """The robot on ``engine``, set down and standing 0.2 s more: (the robot, its readings at rest)."""
    config = _engine(config, engine)
    robot = make_simulator(config)
    try:
        sample = robot.place_and_settle(GaitController(config).standing_command().joints)
        for _ in range(50):  # 0.2 s more of standing: the readings at rest
            sample = robot.advance()
        yield robot, sample
    finally:
        robot.close()


def _standing(engine: str, config=QUIET):
    with _at_rest(engine, config) as (robot, sample):
        return robot.masses.sum(), sample


def test_the_engine_is_chosen_by_the_configuration() -> None:
    assert CONFIG.sim.engine == "pybullet"
    for engine, kind in (("pybullet", SimulatedRobot), ("mujoco", MujocoRobot)):
        robot = make_simulator(_engine(CONFIG, engine))
        try:
            assert isinstance(robot, kind)
        finally:
            robot.close()


def test_both_engines_stand_the_same_robot() -> None:
    """Total mass, the COM, the F/T readings and the ZMP at rest, within 1 mm or 1 %: the force
    components within 1 % of the foot's load, the three moments (yaw included) as the
    centre-of-pressure offset they make (moment over load) within 1 mm."""
    (mass_pb, pb), (mass_mj, mj) = _standing("pybullet"), _standing("mujoco")
    assert mass_mj == pytest.approx(mass_pb, rel=1e-9)
    assert mass_mj == pytest.approx(CONFIG.robot.mass_kg, rel=1e-9)
    assert np.linalg.norm(mj.com - pb.com) < 1e-3, (mj.com, pb.com)
    assert np.linalg.norm(mj.zmp - pb.zmp) < 1e-3, (mj.zmp, pb.zmp)
    weight = CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2
    for side in SIDES:
        a, b = mj.wrench_sole[side], pb.wrench_sole[side]
        load = b[2]
        assert load == pytest.approx(weight / 2, rel=0.02)
        assert np.all(np.abs(a[:3] - b[:3]) <= 0.01 * load), (side, a, b)
        assert np.all(np.abs(a[3:] - b[3:]) / load <= 1e-3), (side, a, b)  # the yaw moment too
        assert np.linalg.norm(mj.sole[side] - pb.sole[side]) < 1e-3


def test_irf_walks_the_fast_turn_on_mujoco_and_the_plain_lip_falls() -> None:
    """The paper's claim on the second contact model: at 2 km/h on r 0.67 m the IRF plan walks
    12 steps with ZMP errors within 1.5x of the same walk on PyBullet, and the plain LIP does not
    walk them."""
    from irf_gait_ros.tools.sim_run import run_sim, walk_zmp_errors

    request = WalkRequest.from_defaults(
        CONFIG.gait, steps=12, radius_m=0.67, step_duration_s=0.6, model="irf"
    )
    mujoco = _engine(CONFIG, "mujoco")
    irf = run_sim(mujoco, request)
    assert not irf.fell and irf.steps_completed == 12
    on_mujoco, on_pybullet = walk_zmp_errors(irf), walk_zmp_errors(run_sim(CONFIG, request))
    for key in ("zmp_err_lateral_rms_m", "zmp_err_forward_rms_m"):
        assert on_mujoco[key] <= 1.5 * on_pybullet[key], (key, on_mujoco, on_pybullet)
    lip = run_sim(mujoco, request.replace(model="lip"))
    assert lip.fell and lip.steps_completed < 12


def test_pybullets_spinning_friction_would_make_its_ft_sensors_read_a_load_no_floor_exerts() -> None:
    """Why ``sim.spinning_friction`` is 0 (config/sim.yaml): with a torsional friction of 0.03 m,
    PyBullet's ankle F/T sensors read at rest a yaw moment of ~1.6 N m and a side force of ~1.7 N on
    both feet, of one sign: a net yaw torque and side force on a robot that does not move, while its
    contact points carry no net sideways force. Bullet's joint force feedback leaves the torsional
    rows out. Should a PyBullet release mend it, this test says so."""
    spin = dataclasses.replace(QUIET, sim=dataclasses.replace(QUIET.sim, spinning_friction=0.03))
    with _at_rest("pybullet", spin) as (robot, sample):
        for side in SIDES:
            wrench, load = sample.wrench_sole[side], sample.wrench_sole[side][2]
            assert abs(wrench[5]) / load > 2e-3 and abs(wrench[1]) > 0.005 * load, wrench  # the artefact
            points = robot.client.getContactPoints(robot.robot, linkIndexA=robot.foot[side])
            sideways = sum(p[10] * np.array(p[11]) + p[12] * np.array(p[13]) for p in points)
            assert np.linalg.norm(sideways[:2]) < 1e-3 * load, sideways  # what the floor exerts
