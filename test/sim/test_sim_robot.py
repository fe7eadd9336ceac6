"""The simulated BHR-6: Table 1 figures, ankle F/T sensing against the contact points, and the IK."""

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.control.whole_body import WholeBodyController, make_ik
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.robot.description import actuated_joint_names
from sim_bridge.sensors import zmp_from_wrenches
from sim_bridge.simulation import SimulatedRobot

CONFIG = load_config()
SOLES = {"left": (np.array([0.0, 0.075, 0.0]), 0.0), "right": (np.array([0.0, -0.075, 0.0]), 0.0)}


def _request(**gait) -> WalkRequest:
    return WalkRequest.from_defaults(CONFIG.gait, **gait)


@pytest.fixture(scope="module")
def ik():
    return make_ik(CONFIG)


def test_model_matches_table1(ik) -> None:
    model = ik.model
    assert model.nv - 6 == len(actuated_joint_names()) == 23
    assert pin.computeTotalMass(model) == pytest.approx(50.0, abs=1e-9)
    data = model.createData()
    q = pin.neutral(model)  # straight legs, arms down
    pin.framesForwardKinematics(model, data, q)
    head = (
        data.oMf[model.getFrameId("head")].translation[2]
        + CONFIG.sim.head_offset_m
        + CONFIG.sim.head_radius_m
    )
    sole = ik.sole_pose(q, "left").translation
    assert head - sole[2] == pytest.approx(1.65, abs=1e-9)
    right = ik.sole_pose(q, "right").translation
    assert np.linalg.norm(sole - right) == pytest.approx(0.15, abs=1e-12)  # feet 15 cm apart
    assert all(i.mass > 0 for i in model.inertias[1:])  # every link has mass and inertia
    assert all(np.all(np.linalg.eigvalsh(i.inertia) > 0) for i in model.inertias[1:])


def test_stance_at_the_com_height_with_bent_knees(ik) -> None:
    result = ik.solve(np.array([0.0, 0.0, CONFIG.robot.com_height_m]), 0.0, SOLES, max_iterations=100)
    assert result.position_error_m < 1e-3 and result.orientation_error_rad < 0.01
    assert ik.com(result.q)[2] == pytest.approx(0.80, abs=1e-3)
    names = actuated_joint_names()
    assert result.joints[names.index("left_knee")] > 0.3  # the knees are bent


def test_ik_round_trip_on_a_turning_step(ik) -> None:
    stand = ik.solve(np.array([0.0, 0.0, 0.8]), 0.0, SOLES, max_iterations=100)
    soles = {"left": (np.array([0.2, 0.1, 0.04]), 0.35), "right": (np.array([-0.02, -0.07, 0.0]), -0.05)}
    com, yaw = np.array([0.06, -0.02, 0.8]), 0.15
    result = ik.solve(com, yaw, soles, q_start=stand.q, max_iterations=50)
    assert result.position_error_m < 1e-3 and result.orientation_error_rad < 0.01
    assert np.linalg.norm(ik.com(result.q) - com) < 1e-3
    for side, (p, y) in soles.items():
        pose = ik.sole_pose(result.q, side)
        assert np.linalg.norm(pose.translation - p) < 1e-3
        assert abs(np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0]) - y) < 0.01


@pytest.fixture(scope="module")
def standing_robot():
    controller = WholeBodyController(CONFIG)
    stand = controller.stand(np.array([0.0, 0.0, 0.8]), 0.0, SOLES)
    robot = SimulatedRobot(CONFIG)
    robot.place_and_settle(stand.joints)
    yield robot, stand.joints, controller
    robot.close()


def test_force_sensor_zmp_matches_contact_cop_standing_and_shifting(standing_robot) -> None:
    robot, stand, controller = standing_robot
    for _ in range(300):  # let the contact settle
        robot.command(stand)
        sample = robot.advance()
    total = sample.wrench["left"][2] + sample.wrench["right"][2]
    assert total == pytest.approx(
        CONFIG.robot.mass_kg * CONFIG.robot.gravity_mps2, rel=0.03
    )  # all the weight
    assert abs(sample.joint_pos - stand.positions).max() < 0.01  # the feedforward carries the weight
    errors, lateral = [], []
    for k in range(500):  # shift the weight slowly over the left foot and back
        com = np.array([0.0, 0.06 * np.sin(np.pi * k / 500) ** 2, 0.8])
        pending = controller.prepare(com, com[:2], 0.0, SOLES, None)
        robot.command(controller.finish(pending, sample.pelvis).joints)
        sample = robot.advance()
        recomputed = zmp_from_wrenches([sample.wrench["left"], sample.wrench["right"]],
                                       [sample.sole["left"], sample.sole["right"]])  # fmt: skip
        assert np.allclose(recomputed, sample.zmp)
        errors.append(sample.zmp - sample.cop_contact)
        lateral.append(sample.zmp[1])
    rms = np.sqrt(np.mean(np.sum(np.array(errors) ** 2, axis=1)))
    assert rms < 0.01, rms
    assert max(lateral) > 0.03  # the weight did move over the left foot


def test_closed_loop_turning_walk_stands_and_its_log_is_self_consistent() -> None:
    """A short closed-loop 2 km/h turn (r 0.67 m) that does not fall; the logged wrenches give
    zmp_meas, and it agrees with the contact points in single support."""
    from irf_gait_ros.tools.sim_report import sim_json
    from irf_gait_ros.tools.sim_run import run_sim

    data = sim_json(run_sim(CONFIG, _request(steps=4, step_duration_s=0.6, radius_m=0.67, model="irf")))
    assert not data["summary"]["fell"] and data["summary"]["steps_completed"] == 4
    assert min(p[2] for p in data["base_pos"]) > 0.65  # upright the whole walk
    assert {"model", "fell", "steps_completed", "zmp_err_lateral_rms_m", "zmp_err_forward_rms_m",
            "realtime_factor"} <= set(data["summary"])  # fmt: skip
    n = len(data["t"])
    assert n > 500 and all(len(data[k]) == n for k in ("zmp_ref", "zmp_meas", "cop_contact", "wrench_left"))
    errors = []
    for i in range(n):
        meas = data["zmp_meas"][i]
        if meas is None:
            continue
        wrenches = [data["wrench_left"][i], data["wrench_right"][i]]
        soles = [data["sole_left"][i], data["sole_right"][i]]
        assert np.allclose(zmp_from_wrenches(wrenches, soles), meas, atol=1e-5)  # rounding of the log
        single = sum(1 for w in wrenches if w[2] > 10.0) == 1
        if single and data["cop_contact"][i] is not None and data["base_pos"][i][2] > 0.65:
            errors.append(np.subtract(meas, data["cop_contact"][i]))
    rms = np.sqrt(np.mean(np.sum(np.array(errors) ** 2, axis=1)))
    assert len(errors) > 100 and rms < 0.01, (len(errors), rms)


def test_plain_lip_strays_at_least_twice_as_far_laterally_on_the_fast_turn() -> None:
    """The paper's Figs 18/19 on the simulated robot: at 2 km/h, r 0.67 m, the measured lateral ZMP
    follows the IRF plan, and strays from the LIP plan by about v^2 h / (g r)."""
    from irf_gait_ros.tools.sim_run import compare_lateral, run_sim

    # Five steps: the walk reaches its full speed (a shorter one slows down for its end).
    request = _request(steps=5, step_duration_s=0.6, radius_m=0.67, model="irf")
    irf, lip = run_sim(CONFIG, request), run_sim(CONFIG, request.replace(model="lip"))
    assert not irf.fell
    comparison = compare_lateral(irf, lip)
    assert comparison["window_end_s"] > 2.5
    assert comparison["ratio"] >= 2.0, comparison


@pytest.mark.parametrize(
    ("radius_m", "direction", "step_duration_s"),
    [
        (1.06, "right", 1.2),
        (1.06, "left", 1.2),
        (0.67, "right", 0.6),
        (0.67, "left", 0.6),
        (math.inf, "right", 0.6),
    ],
    ids=["1kmh-r1.06-right", "1kmh-r1.06-left", "2kmh-r0.67-right", "2kmh-r0.67-left", "2kmh-straight"],
)
def test_irf_walks_twelve_steps_upright(radius_m: float, direction: str, step_duration_s: float) -> None:
    """The acceptance walks: 12 steps of 0.33 m, closed loop on the estimator (sensor noise on) with
    the stabilizer, without falling or tipping; the measured ZMP follows the plan, the DCM follows
    its plan, and the estimate follows the ground truth (figures of the closed-loop issue; the
    README has the measured values)."""
    from irf_gait_ros.tools.sim_run import closed_loop_errors, run_sim, walk_zmp_errors

    request = _request(
        steps=12, step_length_m=0.33, step_duration_s=step_duration_s, radius_m=radius_m,
        direction=direction, model="irf",
    )  # fmt: skip
    result = run_sim(CONFIG, request)
    assert not result.fell and not result.planner_error and result.steps_completed == 12
    assert max(result.log.pelvis_tilt) < CONFIG.sim.upright_tilt_rad
    zmp, loop = walk_zmp_errors(result), closed_loop_errors(result)
    assert zmp["zmp_err_lateral_rms_m"] <= 0.015 and zmp["zmp_err_forward_rms_m"] <= 0.02, zmp
    assert loop["dcm_err_rms_m"] <= 0.015, loop
    assert loop["estimator_com_err_rms_m"] <= 0.005 and loop["estimator_com_vel_err_rms_mps"] <= 0.03, loop


def test_physics_in_its_own_process_gives_the_same_walk() -> None:
    """The pipelined loop (physics beside the controller) does the serial loop's work, in its order:
    the walks are the same to the last bit (proxsuite's baseline build answers a QP the same way
    wherever its buffers land, ``planning/qp_solver.py``), and so are two serial runs."""
    from irf_gait_ros.tools.sim_run import run_sim

    request = _request(steps=2, step_duration_s=0.6, radius_m=0.67, model="irf")
    sims = [dataclasses.replace(CONFIG.sim, parallel_physics=flag) for flag in (True, False, False)]
    parallel, serial, again = (run_sim(dataclasses.replace(CONFIG, sim=sim), request).log for sim in sims)
    assert len(parallel.t) == len(serial.t) > 500
    for name in ("zmp_meas", "com", "wrench_left", "wrench_right", "joint_torque"):
        a, b, c = (np.array(getattr(log, name)) for log in (parallel, serial, again))
        assert np.array_equal(a, b, equal_nan=True) and np.array_equal(b, c, equal_nan=True), name


@pytest.mark.parametrize(("direction", "impulse_ns"), [("left", 15.0), ("forward", 20.0)])
def test_the_fast_turn_walks_on_after_the_issue_pushes(direction: str, impulse_ns: float) -> None:
    """Pushed for 0.1 s from the middle of step 4's single support, 2 km/h r 0.67 m right: 15 N s
    outward (left) and 20 N s forward, and the robot walks all 12 steps."""
    from irf_gait_ros.tools.disturbances import Push
    from irf_gait_ros.tools.sim_run import run_sim

    request = _request(steps=12, step_length_m=0.33, step_duration_s=0.6, radius_m=0.67, direction="right")
    result = run_sim(CONFIG, request, push=Push(impulse_ns, direction, step=4, duration_s=0.1))
    assert result.push is not None and result.push["impulse_ns"] == impulse_ns
    assert not result.fell and result.steps_completed == 12
    # The push did move the robot: its DCM left the plan by several centimetres.
    assert np.nanmax(np.linalg.norm(np.array(result.log.dcm_error), axis=1)) > 0.04


@pytest.mark.parametrize(
    ("radius_m", "direction", "impulse_ns"), [(0.67, "right", 26.25), (math.inf, "left", 22.5)]
)
def test_step_adjustment_walks_on_after_a_sideways_push_the_walk_without_it_falls_to(
    radius_m: float, direction: str, impulse_ns: float
) -> None:
    """2 km/h, pushed 0.1 s from the middle of step 4's single support: the r 0.67 m right turn
    26.25 N s inward, the straight walk 22.5 N s to the left (points of the bisections in
    docs/results.md, "Pushes"). With the step adjusted it walks its 12 steps, having moved the
    swing foot out by more than 5 cm; without, it falls."""
    from irf_gait_ros.tools.disturbances import Push
    from irf_gait_ros.tools.sim_run import run_sim

    request = _request(
        steps=12, step_length_m=0.33, step_duration_s=0.6, radius_m=radius_m, direction="right"
    )
    push = Push(impulse_ns, direction, step=4, duration_s=0.1)
    results = {}
    for on in (True, False):
        config = dataclasses.replace(CONFIG, control=dataclasses.replace(CONFIG.control, step_adjustment=on))
        results[on] = run_sim(config, request, push=push)
    adjusted, plain = results[True], results[False]
    assert not adjusted.fell and adjusted.steps_completed == 12
    assert np.nanmax(np.abs(np.array(adjusted.log.step_offset_irf)[:, 0])) > 0.05
    assert plain.fell


def test_the_preview_carries_the_robot_through_a_hold_that_the_last_command_does_not() -> None:
    """No new command for 0.4 s from mid single support of step 5 (2 km/h, r 0.67 m right): the
    robot playing the last preview walks on to the end; holding the last command, it falls.
    Bisected at four moments of the step (README, "Real time"): the preview carries it 0.30-1.0 s,
    the held command 0.17-0.27 s."""
    from irf_gait_ros.tools.disturbances import CommandHold
    from irf_gait_ros.tools.sim_run import run_sim

    request = _request(steps=8, step_length_m=0.33, step_duration_s=0.6, radius_m=0.67, direction="right")
    played = run_sim(CONFIG, request, hold=CommandHold(3.64, 0.4, preview=True))
    assert not played.fell and played.steps_completed == 8 and played.command_hold.duration_s == 0.4
    held = run_sim(CONFIG, request, hold=CommandHold(3.64, 0.4, preview=False))
    assert held.fell


def test_a_closed_loop_walk_leaves_nothing_in_the_temp_dir(tmp_path) -> None:
    """`irf-gait sim` (the simulator, its physics process, the controller) writes its URDF to a
    temporary folder and removes it: a temp dir of its own is empty after the walk."""
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = {**os.environ, "TMPDIR": str(temp)}
    command = [
        str(Path(sys.executable).parent / "irf-gait"),
        "sim",
        "--steps",
        "2",
        "--out",
        str(tmp_path / "out"),
    ]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "sim.json").is_file()
    assert sorted(p.name for p in temp.iterdir()) == []
