"""`irf-gait`: the command-line tool.

Subcommands (see the contract): ``plan`` (offline plan and the paper's figures for one walk),
``paper`` (the four cases of Sec. 5 and a table beside the paper's values), ``bench`` (the three
planners timed on the same walk), ``sim`` (closed loop in PyBullet). Every subcommand takes
``--out DIR``, writes its JSON there, prints where, and exits 2 with a one-line reason on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from irf_gait_ros.config import (
    BRIDGE_MODES,
    ENGINES,
    MODEL_NAMES,
    Config,
    load_config,
    load_terrain,
    read_number_rows,
)
from irf_gait_ros.errors import ConfigError, IrfGaitError
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.planning.twist import Twist
from irf_gait_ros.tools.campaign import CellRunner
from irf_gait_ros.tools.disturbances import PUSH_DIRECTIONS, PUSH_PHASES
from irf_gait_ros.tools.twist_walk import TwistCommands, read_schedule


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error instead of usage + message."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_gait_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=MODEL_NAMES, default=None, help="planner model (default irf)")
    p.add_argument("--radius", type=float, default=None, help="COM turning radius in m (inf = straight)")
    p.add_argument("--direction", choices=("left", "right"), default=None)
    p.add_argument("--step-length", type=float, default=None, help="m of COM arc per step")
    p.add_argument("--step-time", type=float, default=None, help="s per step")
    p.add_argument("--steps", type=float, default=None, help="number of steps")
    p.add_argument(
        "--path", type=Path, default=None, help="CSV of x,y waypoints (world, m): walk along it; --steps caps"
    )
    p.add_argument(
        "--twist",
        default=None,
        help="VX,VY,WZ: walk at this body-frame velocity (m/s, m/s, rad/s); --twist=-0.15,0,0 backward",
    )
    p.add_argument(
        "--twist-schedule", type=Path, default=None, help="CSV of t_s,vx,vy,wz: each holds until the next"
    )
    p.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="irf-gait", description="Turning-walk planning in the involute reference frame.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    plan = sub.add_parser("plan", help="offline plan of a walk (no simulator, no ROS)")
    _add_gait_flags(plan)
    _add_leg_momentum_flag(plan)
    paper = sub.add_parser("paper", help="the paper's four Sec. 5 cases, figures and table")
    paper.add_argument("--out", type=Path, required=True)
    bench = sub.add_parser(
        "bench", help="time the planners on one walk, and the controller cycle on the simulated robot"
    )
    _add_gait_flags(bench)
    bench.add_argument(
        "--closed-loop", choices=("on", "off"), default="on",
        help="also time the controller, the estimator and the physics on the simulated robot",
    )  # fmt: skip
    soak = sub.add_parser("soak", help="a long walk through the planner session: memory over the steps")
    _add_gait_flags(soak)
    envelope = sub.add_parser(
        "envelope", help="falls, ZMP errors, torque, slip and friction over radius x speed"
    )
    envelope.add_argument("--models", type=_names, default=None, help="comma-separated (default: all four)")
    envelope.add_argument("--radii", type=_floats, default=None, help="m, comma-separated, inf = straight")
    envelope.add_argument("--step-times", type=_floats, default=None, help="s, comma-separated")
    envelope.add_argument("--step-length", type=float, default=0.33, help="m of COM arc per step")
    envelope.add_argument("--steps", type=int, default=8, help="per cell (8: steady walking from the third)")
    _add_campaign_flags(envelope)
    _add_world_flags(envelope)
    envelope.add_argument("--out", type=Path, required=True)
    demo = sub.add_parser("demo", help="the ROS 2 demo: planner and bridge nodes, a scripted walk")
    demo.add_argument("--out", type=Path, required=True)
    demo.add_argument("--bag", type=Path, help="also record every topic into this new rosbag2 folder (MCAP)")
    demo.add_argument(
        "--layout",
        choices=("stack", "three-processes"),
        default="stack",
        help="stack: the bridge, then the estimator and planner composed in one process (irf_robot_stack);"
        " three-processes: each node in its own (default stack)",
    )
    demo.add_argument(
        "--mode",
        choices=BRIDGE_MODES,
        default="lockstep",
        help="the bridge's: lockstep (it waits for each command: the walks' figures whatever the load) or"
        " realtime (its steady 4 ms clock, as hardware; make demo's) (default lockstep)",
    )
    sim = sub.add_parser("sim", help="closed-loop walk of the simulated robot in PyBullet")
    _add_gait_flags(sim)
    _add_loop_flags(sim)
    sim.add_argument(
        "--push-impulse", type=float, default=None, help="N s: push the pelvis (see the contract)"
    )
    sim.add_argument(
        "--push-dir", choices=PUSH_DIRECTIONS, default="left", help="in the robot's heading frame"
    )
    sim.add_argument("--push-step", type=int, default=4, help="in this step's single support")
    sim.add_argument(
        "--push-phase",
        choices=PUSH_PHASES,
        default="middle",
        help="from the single support's middle (default), its start, or ending at its end",
    )
    sim.add_argument(
        "--push-duration", type=float, default=0.1, help="s (a constant force impulse / duration)"
    )
    sim.add_argument(
        "--command-hold-at", type=float, default=None, help="s of the walk: no new command from then on"
    )
    sim.add_argument(
        "--command-hold-s", type=float, default=0.1, help="s without a new command (a late controller)"
    )
    sim.add_argument(
        "--preview",
        choices=("on", "off"),
        default="on",
        help="during a hold, the robot plays the last preview",
    )
    sim.add_argument("--gui", action="store_true", help="open the PyBullet window")
    sim.add_argument("--bag", type=Path, help="also write the walk as a rosbag2 (MCAP) into this new folder")
    push = sub.add_parser("push", help="the largest push survived in each direction, stabilizer on and off")
    _add_gait_flags(push)
    push.add_argument("--estimator", choices=("on", "off"), default="on")
    _add_step_adjustment_flag(push)
    _add_world_flags(push)
    push.add_argument("--push-step", type=int, default=4)
    push.add_argument("--push-phase", choices=PUSH_PHASES, default="middle")
    push.add_argument("--push-duration", type=float, default=0.1)
    push.add_argument("--max-impulse", type=float, default=60.0, help="N s: the bisection's upper end")
    push.add_argument("--tolerance", type=float, default=1.0, help="N s: the bisection stops this close")
    push.add_argument(
        "--directions",
        default=",".join(PUSH_DIRECTIONS),
        help="comma-separated subset of the push directions",
    )
    _add_campaign_flags(push)
    report = sub.add_parser(
        "report", help="measure the tables of docs/results.md (and the README's headline) anew"
    )
    report.add_argument(
        "--sections",
        type=_words,
        default=None,
        help="comma-separated: paper, plans, closed_loop, bench, envelope (default: all; the others kept)",
    )
    report.add_argument(
        "--readme",
        type=Path,
        default=Path("README.md"),
        help="whose headline table to refresh (if it exists)",
    )
    report.add_argument(
        "--render-only", action="store_true", help="measure nothing: render the files from results.json"
    )
    report.add_argument("--out", type=Path, required=True, help="the results folder (docs/)")
    return parser


def _add_leg_momentum_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--leg-momentum",
        choices=("on", "off"),
        default="on",
        help="plan with the legs' momentum (off: Eq 6 as is)",
    )


def _add_campaign_flags(p: argparse.ArgumentParser) -> None:
    """Where a campaign's cells run (``tools/campaign.py``): local processes, or Dask."""
    p.add_argument(
        "--jobs", type=int, default=None, help="parallel processes or local Dask workers (default: the cores)"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, help="a running Dask scheduler, e.g. tcp://host:8786")
    where.add_argument(
        "--cluster", choices=("local",), default=None, help="a Dask LocalCluster of --jobs workers"
    )


def campaign_runner(args: argparse.Namespace) -> CellRunner:
    """The campaign's runner from ``--jobs``, ``--scheduler`` and ``--cluster`` (checked here, before
    any simulator loads)."""
    return CellRunner(jobs=args.jobs, scheduler=args.scheduler, cluster=args.cluster)


def _add_world_flags(p: argparse.ArgumentParser) -> None:
    """The simulated world: its physics engine and its floor."""
    p.add_argument(
        "--engine", choices=ENGINES, default=None, help="physics engine (default: sim.yaml's, pybullet)"
    )
    p.add_argument(
        "--terrain", type=Path, default=None, help="a floor that is not flat (config/terrain/*.yaml)"
    )


def with_world(args: argparse.Namespace, config: Config) -> Config:
    """The configuration on the engine ``--engine`` asks for (sim.yaml's when not given) and on the
    floor of ``--terrain`` (flat when not given)."""
    if args.engine is not None:
        config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, engine=args.engine))
    if args.terrain is not None:
        config = dataclasses.replace(config, terrain=load_terrain(args.terrain))
    return config


def _add_loop_flags(p: argparse.ArgumentParser) -> None:
    _add_world_flags(p)
    p.add_argument("--stabilizer", choices=("on", "off"), default="on", help="DCM stabilizer (default on)")
    _add_step_adjustment_flag(p)
    _add_leg_momentum_flag(p)
    p.add_argument(
        "--estimator",
        choices=("on", "off"),
        default="on",
        help="state estimator (off: the simulator's truth)",
    )


def _add_step_adjustment_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--step-adjustment",
        choices=("on", "off"),
        default=None,
        help="move the swing foot's foothold from the measured DCM (default: control.step_adjustment)",
    )


def with_step_adjustment(args: argparse.Namespace, config: Config) -> Config:
    """``config`` with ``--step-adjustment`` applied, when given."""
    if args.step_adjustment is None:
        return config
    control = dataclasses.replace(config.control, step_adjustment=args.step_adjustment == "on")
    return dataclasses.replace(config, control=control)


def loop_config(args: argparse.Namespace, config: Config) -> Config:
    """The configuration with the closed-loop flags applied (``--stabilizer``, ``--step-adjustment``,
    ``--leg-momentum``)."""
    config = with_step_adjustment(args, config)
    control = dataclasses.replace(config.control, stabilizer=args.stabilizer == "on")
    config = with_world(args, config)
    mpc = dataclasses.replace(config.mpc, leg_momentum=args.leg_momentum == "on")
    return dataclasses.replace(config, control=control, mpc=mpc)


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}") from None


def _words(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def _names(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    unknown = [n for n in names if n not in MODEL_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown model {unknown[0] if unknown else text!r}: use {', '.join(MODEL_NAMES)}"
        )
    return names


def cmd_envelope(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools import envelope

    config = with_world(args, load_config())
    radii = args.radii or envelope.DEFAULT_RADII
    step_times = args.step_times or envelope.default_step_times(args.step_length)
    if any(not (r > 0.0) for r in radii) or any(not (0.0 < t < math.inf) for t in step_times):
        raise ConfigError("--radii must be > 0 (inf = straight) and --step-times finite and > 0")
    if (args.jobs is not None and args.jobs < 1) or args.steps < 1:
        raise ConfigError("--jobs and --steps must be >= 1")
    runner = campaign_runner(args)
    data = envelope.run_envelope(
        config, args.models or envelope.DEFAULT_MODELS, tuple(radii), tuple(step_times), args.step_length,
        args.steps, args.out, runner=runner,
    )  # fmt: skip
    walked = sum(1 for c in data["cells"] if c["fell"] is False)
    print(
        f"envelope: {walked}/{len(data['cells'])} cells walked; "
        f"wrote {args.out / 'envelope.json'}, envelope.md and heatmaps"
    )
    return 0


def twist_commands(args: argparse.Namespace, config: Config) -> TwistCommands | None:
    """The velocity commands of ``--twist`` or ``--twist-schedule`` (None without them)."""
    twist, schedule = getattr(args, "twist", None), getattr(args, "twist_schedule", None)
    if twist is None and schedule is None:
        return None
    if twist is not None and schedule is not None:
        raise ConfigError("give --twist or --twist-schedule, not both")
    for flag in ("radius", "direction", "step_length", "path"):
        if getattr(args, flag, None) is not None:
            raise ConfigError(f"--{flag.replace('_', '-')} does not go with a velocity command")
    rows = [(0.0, Twist.parse(twist).checked())] if twist is not None else read_schedule(schedule)
    if args.step_time is not None:  # the steps of every command last this long
        checked = WalkRequest.from_defaults(config.gait, step_duration_s=args.step_time).step_duration_s
        config = dataclasses.replace(config, gait=dataclasses.replace(config.gait, step_duration_s=checked))
    steps = int(args.steps) if args.steps is not None else config.gait.steps
    model = args.model or config.gait.model
    return TwistCommands(config, rows, steps, model)


def walk_request(args: argparse.Namespace, config: Config) -> WalkRequest:
    """The walk the gait flags ask for, over gait.yaml's defaults (each validated like the YAML)."""
    commands = twist_commands(args, config)
    if commands is not None:
        return commands.first_request()
    changes: dict[str, Any] = {}
    for flag, name in (
        ("model", "model"),
        ("radius", "radius_m"),
        ("direction", "direction"),
        ("step_length", "step_length_m"),
        ("step_time", "step_duration_s"),
        ("steps", "steps"),
    ):
        value = getattr(args, flag, None)
        if value is not None:
            changes[name] = value
    path = getattr(args, "path", None)
    if path is not None and args.steps is None:
        changes["steps"] = PATH_MAX_STEPS  # as many as the path is long
    request = WalkRequest.from_defaults(config.gait, **changes)
    return request.along(read_waypoints(path)) if path is not None else request


PATH_MAX_STEPS = 10000  # --path without --steps: the path's length decides


def read_waypoints(path: Path) -> list[tuple[float, float]]:
    """``x,y`` per line (m, world); a header line, blank lines and ``#`` comments are skipped."""
    rows = read_number_rows(path, "--path", 2, "'x,y' in metres", more_allowed=True, separators=",;")
    points = [(x, y) for _, (x, y) in rows]
    if len(points) < 2:
        raise ConfigError(f"--path {path}: needs at least two x,y waypoints, found {len(points)}")
    return points


def _write_json(out: Path, name: str, data: dict[str, Any]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    path.write_text(json.dumps(data, indent=1, allow_nan=False))
    return path


def cmd_plan(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.plots import plan_figures
    from irf_gait_ros.tools.report import plan_json, plan_walk

    config = load_config()
    config = dataclasses.replace(
        config, mpc=dataclasses.replace(config.mpc, leg_momentum=args.leg_momentum == "on")
    )
    commands = twist_commands(args, config)
    if commands is not None and len(commands.rows) > 1:
        return _plan_schedule(args, commands)
    walk = plan_walk(walk_request(args, config), config)
    data = plan_json(walk)
    path = _write_json(args.out, "plan.json", data)
    plan_figures(walk, args.out)
    s = data["summary"]
    print(
        f"plan ({s['model']}): {s['speed_kmh']:.2f} km/h, radius {s['radius_m']} m, "
        f"COM shift mean {s['com_shift_mean_m'] * 100:.2f} cm / max {s['com_shift_max_m'] * 100:.2f} cm, "
        f"dzmp max {s['dzmp_max_m'] * 100:.2f} cm"
    )
    print(f"wrote {path} and figures in {args.out}")
    return 0


def _plan_schedule(args: argparse.Namespace, commands: TwistCommands) -> int:
    """``plan --twist-schedule``: the commands planned open loop, one walk after the other."""
    from irf_gait_ros.tools.plots import schedule_top_view
    from irf_gait_ros.tools.twist_walk import plan_schedule

    data = plan_schedule(commands)
    path = _write_json(args.out, "plan.json", data)
    schedule_top_view(data, args.out / "plan_top_view.png")
    s = data["summary"]
    print(f"plan ({s['model']}): {len(commands.rows)} commands, {s['steps']} steps in {s['walks']} plans")
    print(f"wrote {path} and figures in {args.out}")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.paper import run_paper_cases

    path = run_paper_cases(load_config(), args.out)
    print(f"wrote {path} (table: {args.out / 'paper.md'}) and figures in {args.out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.bench import run_bench

    config = load_config()
    data = run_bench(walk_request(args, config), config, closed_loop=args.closed_loop == "on")
    path = _write_json(args.out, "bench.json", data)
    for model in MODEL_NAMES:
        m = data[model]
        print(
            f"{model:8s} mpc solve p50 {m['mpc_solve_ms']['p50']:.3f} / "
            f"p99 {m['mpc_solve_ms']['p99']:.3f} ms, "
            f"plan cycle p50 {m['cycle_ms']['p50']:.3f} / p99 {m['cycle_ms']['p99']:.3f} ms"
        )
        if "controller_cycle_ms" in m:
            c, split = m["controller_cycle_ms"], m["controller_split_ms"]
            parts = ", ".join(f"{k} {v['p50']:.3f}/{v['p99']:.3f}" for k, v in split.items())
            fell = f" (fell: {m['fell']})" if m["fell"] else ""
            print(
                f"{'':8s} controller cycle p50 {c['p50']:.3f} / p99 {c['p99']:.3f} / max {c['max']:.3f} ms "
                f"({parts} ms p50/p99){fell}"
            )
    if "estimator_ms" in data:
        e, p = data["estimator_ms"], data["physics_step_ms"]
        print(
            f"estimator {e['p50']:.3f} / {e['p99']:.3f} ms per reading, physics step {p['p50']:.3f} / "
            f"{p['p99']:.3f} ms (p50/p99)"
        )
    print(f"{data['cycles']} cycles per model, horizon {data['horizon_s']:.3f} s; wrote {path}")
    return 0


def cmd_soak(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.bench import run_soak

    config = load_config()
    data = run_soak(walk_request(args, config), config)
    path = _write_json(args.out, "soak.json", data)
    print(
        f"soak: {data['steps']} steps ({data['cycles']} cycles) in {data['wall_s']:.0f} s; RSS "
        f"{data['rss_mb_after_warmup']:.1f} MB after warm-up, {data['rss_mb_last']:.1f} MB at the end "
        f"(growth {data['growth_after_warmup_mb']:+.1f} MB); wrote {path}"
    )
    return 0


def cmd_sim(args: argparse.Namespace) -> int:
    if args.command_hold_at is not None:  # before the simulator is loaded (it prints on stderr)
        if not (math.isfinite(args.command_hold_at) and args.command_hold_at >= 0.0):
            raise IrfGaitError("--command-hold-at must be a time >= 0 s of the walk")
        if not (0.0 < args.command_hold_s <= 10.0):
            raise IrfGaitError("--command-hold-s must be > 0 and at most 10 s")
    if args.bag is not None:  # before the simulator is loaded
        from irf_gait_ros.ros.bag_types import check_new_bag_folder

        check_new_bag_folder(args.bag)
    from irf_gait_ros.tools.disturbances import CommandHold, Push

    config = loop_config(args, load_config())
    request = walk_request(args, config)  # a bad --path too, before the simulator is loaded
    from irf_gait_ros.tools.report import plan_walk
    from irf_gait_ros.tools.sim_report import (
        closed_loop_figure,
        phase_figure,
        sim_json,
        top_view_figure,
        wrench_figure,
        zmp_tracking_figure,
    )
    from irf_gait_ros.tools.sim_run import compare_lateral, run_sim

    push = None
    if args.push_impulse is not None:
        if not (args.push_impulse >= 0.0 and args.push_duration > 0.0):
            raise IrfGaitError("--push-impulse must be >= 0 and --push-duration > 0")
        push = Push(args.push_impulse, args.push_dir, args.push_step, args.push_duration, args.push_phase)
    estimator = args.estimator == "on"
    hold = None
    if args.command_hold_at is not None:
        hold = CommandHold(args.command_hold_at, args.command_hold_s, args.preview == "on")
    commands = twist_commands(args, config)
    if commands is not None:
        request = commands.first_request()
    result = run_sim(
        config, request, gui=args.gui, push=push, estimator=estimator, hold=hold, commands=commands
    )
    results = [result]
    if result.model != "lip":  # Figs 18/19 side by side: the same walk planned by the plain LIP
        lip_commands = twist_commands(args, config)
        lip = request.replace(model="lip")
        if lip_commands is not None:
            lip_commands.model = "lip"
            lip = lip_commands.first_request()
        results.append(run_sim(config, lip, push=push, estimator=estimator, commands=lip_commands))
    data = sim_json(result)
    if len(results) > 1:  # the paper's claim, measured: how much further the plain LIP's ZMP strays
        data["summary"]["comparison_with_lip"] = compare_lateral(result, results[1])
    path = _write_json(args.out, "sim.json", data)
    if len(results) > 1:
        _write_json(args.out, "sim_lip.json", sim_json(results[1]))
    zmp_tracking_figure(results, args.out / "fig18_19_zmp_tracking.png")
    top_view_figure(result, plan_walk(request, config), args.out / "sim_top_view.png")
    wrench_figure(result, args.out / "sim_wrenches.png")
    closed_loop_figure(result, args.out / "sim_dcm_estimator.png")
    phase_figure(result, args.out / "sim_phase_errors.png")
    if args.bag is not None:
        from irf_gait_ros.tools.sim_bag import write_sim_bag

        counts = write_sim_bag(result, args.bag)
        print(
            f"sim: wrote the rosbag2 (MCAP) {args.bag}: {len(counts)} topics, {sum(counts.values())} messages"
        )
    for r in results:
        s = sim_json(r)["summary"]
        print(
            f"sim ({s['model']}): fell {s['fell']}{' (' + s['fall_reason'] + ')' if s['fell'] else ''}, "
            f"{s['steps_completed']}/{s['steps']} steps, ZMP error RMS lateral "
            f"{s['zmp_err_lateral_rms_m'] * 100:.2f} cm, forward {s['zmp_err_forward_rms_m'] * 100:.2f} cm; "
            f"DCM {_figure(s['dcm_err_rms_m'], 100, 'cm')}, measured - commanded ZMP "
            f"{_figure(s['zmp_cmd_err_rms_m'], 100, 'cm')}, stabilizer effort "
            f"{_figure(s['stabilizer_effort_rms_m'], 100, 'cm')}; estimator COM "
            f"{_figure(s['estimator_com_err_rms_m'], 1000, 'mm', 1)}, velocity "
            f"{_figure(s['estimator_com_vel_err_rms_mps'], 100, 'cm/s')}; "
            f"realtime factor {s['realtime_factor']:.2f}"
            + (f"; planner stopped: {s['planner_error']}" if s["planner_error"] else "")
        )
    if "comparison_with_lip" in data["summary"]:
        c = data["summary"]["comparison_with_lip"]
        print(
            f"lateral ZMP error RMS over the first {c['window_end_s']:.2f} s (both walks): "
            f"{result.model} {c[result.model + '_lateral_rms_m'] * 100:.2f} cm, "
            f"lip {c['lip_lateral_rms_m'] * 100:.2f} cm, ratio {c['ratio']:.2f}; stabilizer effort "
            f"{result.model} {c[result.model + '_stabilizer_effort_rms_m'] * 100:.2f} cm, "
            f"lip {c['lip_stabilizer_effort_rms_m'] * 100:.2f} cm"
        )
    print(f"wrote {path} and figures in {args.out}")
    return 0


def _figure(value: float | None, scale: float, unit: str, digits: int = 2) -> str:
    """A figure of the summary for the console; "-" when it was not measured (null in the JSON)."""
    return "-" if value is None else f"{value * scale:.{digits}f} {unit}"


def cmd_push(args: argparse.Namespace) -> int:
    config = with_step_adjustment(args, with_world(args, load_config()))
    request = walk_request(args, config)
    if not (args.max_impulse > 0 and args.tolerance > 0 and args.push_duration > 0):
        raise IrfGaitError("--max-impulse, --tolerance and --push-duration must be > 0")
    directions = tuple(d.strip() for d in args.directions.split(",") if d.strip())
    unknown = sorted(set(directions) - set(PUSH_DIRECTIONS))
    if unknown or not directions:
        raise IrfGaitError(f"--directions takes {', '.join(PUSH_DIRECTIONS)}; got {args.directions!r}")
    runner = campaign_runner(args)
    from irf_gait_ros.tools.push import run_push_search  # the simulator: after the checks

    path = run_push_search(
        config, request, args.out, args.push_step, args.push_duration, args.max_impulse, args.tolerance,
        args.estimator == "on", directions, runner, args.push_phase,
    )  # fmt: skip
    print((args.out / "push.md").read_text())
    print(f"wrote {path}, push.md and push.png in {args.out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.demo import run_demo

    if args.bag is not None:
        from irf_gait_ros.ros.bag_types import check_new_bag_folder

        check_new_bag_folder(args.bag)
    summary = run_demo(args.out, bag=args.bag, layout=args.layout, mode=args.mode)
    print(
        f"demo: {summary['steps_total']} steps, {summary['falls']} falls, realtime factor "
        f"{summary['realtime_factor']:.2f}; wrote {args.out / 'summary.md'}, summary.json and demo.png"
    )
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from irf_gait_ros.tools.results import SECTIONS, write_report

    sections = list(SECTIONS) if args.sections is None else args.sections
    unknown = sorted(set(sections) - set(SECTIONS))
    if args.render_only:
        sections = []
    elif unknown or not sections:
        raise IrfGaitError(f"--sections takes {', '.join(SECTIONS)}; got {','.join(sections)!r}")
    path = write_report(load_config(), args.out, sections, args.readme)
    measured = ", ".join(sections) or "nothing (rendered)"
    print(f"report: measured {measured}; wrote {path} and {path.with_suffix('.json')}")
    return 0


COMMANDS = {
    "report": cmd_report,
    "plan": cmd_plan,
    "paper": cmd_paper,
    "push": cmd_push,
    "bench": cmd_bench,
    "sim": cmd_sim,
    "demo": cmd_demo,
    "envelope": cmd_envelope,
    "soak": cmd_soak,
}


def _joined_values(argv: Sequence[str]) -> list[str]:
    """``--twist -0.15,0,0`` as ``--twist=-0.15,0,0``: argparse takes a value that starts with a
    minus sign (and is not one plain number) for an option."""
    out: list[str] = []
    for arg in argv:
        if out and out[-1] == "--twist" and arg.startswith("-") and (arg[1:2].isdigit() or arg[1:2] == "."):
            out[-1] = f"--twist={arg}"
        else:
            out.append(arg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(_joined_values(sys.argv[1:] if argv is None else argv))
    try:
        return COMMANDS[args.command](args)
    except (IrfGaitError, OSError) as exc:
        print(f"irf-gait {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
