"""Velocity commands offline: the schedule file, the closed loop walking them (tracking, a change of
walk angle without a stop), and the CLI's --twist flags (a leading minus sign, one-line errors)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from irf_gait_ros.config import load_config
from irf_gait_ros.errors import ConfigError
from irf_gait_ros.planning.twist import Twist
from irf_gait_ros.tools.cli import _joined_values, main
from irf_gait_ros.tools.sim_run import run_sim
from irf_gait_ros.tools.twist_walk import TwistCommands, read_schedule, tracking_error

CONFIG = load_config()


def test_a_schedule_reads_rows_and_refuses_garbage_in_one_line(tmp_path: Path) -> None:
    good = tmp_path / "good.csv"
    good.write_text("# a comment\nt_s,vx,vy,wz\n0,0.1,0,0\n\n2.5,0,0,-0.3  # turn\n")
    assert read_schedule(good) == [(0.0, Twist(0.1, 0.0, 0.0)), (2.5, Twist(0.0, 0.0, -0.3))]
    for text, reason in (
        ("0,0.1,0,0\n1,0.1,0\n", "not 't_s,vx,vy,wz'"),
        ("0,0.1,0,0\n1,a,0,0\n", "line 2"),
        ("0,0.1,0,0\n0,0.2,0,0\n", "times must increase"),
        ("1,0.1,0,0\n", "first row must be at t = 0"),
        ("0,nan,0,0\n", "not finite"),
        ("t_s,vx,vy,wz\n", "no t_s,vx,vy,wz row"),
    ):
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(ConfigError, match=reason) as err:
            read_schedule(bad)
        assert "\n" not in str(err.value)


def test_the_closed_loop_walks_a_sideways_command_and_changes_walk_angle_without_stopping() -> None:
    rows = [(0.0, Twist(0.0, -0.12, 0.0)), (4.5, Twist(0.2, 0.0, 0.25)), (8.6, Twist(0.0, 0.0, 0.0))]
    commands = TwistCommands(CONFIG, rows, steps=40, model="irf")
    result = run_sim(CONFIG, commands.first_request(), commands=commands)
    assert not result.fell and not result.planner_error, result.fall_reason
    # The zero command closed the feet with the next step: the walk ended long before 40 steps.
    assert 10 <= result.steps_completed <= 16
    last, partner = result.plans[-1].footholds[-1], result.plans[-1].footholds[-2]
    assert last.beside(partner)
    t = np.array(result.log.t)
    assert np.all(np.diff(t) > 0)  # one clock over the two walks
    support = result.log.support
    # Never standing still between the two commands: some foot is in the air every step time.
    changed = t >= rows[1][0]
    single = np.array([s != "double" for s in support])
    first_new_lift = np.flatnonzero(changed & single)[0]
    assert t[first_new_lift] - rows[1][0] < 2 * CONFIG.gait.step_duration_s + 0.2
    from irf_gait_ros.tools.twist_walk import twist_tracking

    tracking = twist_tracking(
        t, np.array(result.log.base_pos), np.array(result.log.base_yaw), support, commands
    )
    assert len(tracking) == 3 and tracking[2]["measured"] is None  # the zero command walks no steady step
    for entry in tracking[:2]:
        error = tracking_error(entry)
        assert error is not None, entry
        for axis, (e, cmd) in enumerate(zip(error, entry["cmd"], strict=True)):
            floor = 0.05 if axis == 2 else 0.03
            assert abs(e) <= max(0.15 * abs(cmd), floor), (entry, axis)


def test_an_arc_turns_in_place_at_its_rate_a_step_after_the_command_without_a_stop() -> None:
    """From an arc at the forward limit of the turns (0.3 m/s) into a turn in place: the arc closes
    its feet and the turn takes over from them without coming to rest (its first lift-off a longer
    double support after, when the COM arrives too fast for one), turning at its rate from its
    first step. ``steps_to_velocity``: from the command to the first two steps at its velocity."""
    from irf_gait_ros.tools.twist_walk import twist_tracking

    rows = [(0.0, Twist(0.3, 0.0, 0.3)), (5.0, Twist(0.0, 0.0, 0.5)), (10.0, Twist(0.0, 0.0, 0.0))]
    commands = TwistCommands(CONFIG, rows, steps=60, model="irf")
    result = run_sim(CONFIG, commands.first_request(), commands=commands)
    assert not result.fell and not result.planner_error, result.fall_reason
    t, support = np.array(result.log.t), result.log.support
    lifts = [t[i] for i in range(1, len(t)) if support[i] != "double" and support[i - 1] == "double"]
    gaps = np.diff(lifts)
    assert gaps.max() < 2 * CONFIG.gait.step_duration_s, gaps  # no standstill between the walks
    log = result.log
    tracking = twist_tracking(t, np.array(log.base_pos), np.array(log.base_yaw), support, commands)
    in_place = tracking[1]
    assert in_place["measured"] is not None and abs(in_place["measured"][2] - 0.5) <= 0.15 * 0.5, in_place
    # The closing step of the arc, then the turn at its rate: the command's step, plus one.
    assert in_place["steps_to_velocity"] is not None and in_place["steps_to_velocity"] < 1.5, in_place
    assert tracking[2]["steps_to_velocity"] is None  # a still command has no velocity to reach


def test_twist_flags_take_a_leading_minus_and_refuse_garbage_in_one_line(tmp_path: Path, capsys) -> None:
    assert _joined_values(["sim", "--twist", "-0.15,0,0"]) == ["sim", "--twist=-0.15,0,0"]
    assert _joined_values(["sim", "--twist", "0.1,0,0"]) == ["sim", "--twist", "0.1,0,0"]
    out = tmp_path / "plan"
    assert main(["plan", "--twist", "-0.15,0,0.2", "--steps", "4", "--out", str(out)]) == 0
    data = json.loads((out / "plan.json").read_text())
    assert data["summary"]["radius_m"] == pytest.approx(0.75)
    schedule = tmp_path / "turns.csv"
    schedule.write_text("t_s,vx,vy,wz\n0,0.2,0,0\n3,0,0,0.4\n6,0,0,0\n")
    out = tmp_path / "schedule"
    assert main(["plan", "--twist-schedule", str(schedule), "--steps", "30", "--out", str(out)]) == 0
    planned = json.loads((out / "plan.json").read_text())
    assert planned["summary"]["walks"] >= 2 and len(planned["twist_cmd"]) == len(planned["t"])
    assert planned["twist_cmd"][-1] == [0.0, 0.0, 0.0] and (out / "plan_top_view.png").exists()
    # Planned open loop the turn in place ends at the yaw its 3 s of 0.4 rad/s asked for.
    assert planned["yaw"][-1] == pytest.approx(1.2, abs=0.02)
    capsys.readouterr()
    for args, reason in (
        (["--twist=1,2"], "VX,VY,WZ"),
        (["--twist=nan,0,0"], "not finite"),
        (["--twist=0.1,0,0", "--radius", "1"], "does not go with"),
        (["--twist=0,0,0"], "zero"),
    ):
        assert main(["plan", *args, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert reason in err and err.count("\n") == 1, err
    assert math.isfinite(CONFIG.gait.cmd_vel_timeout_s)
