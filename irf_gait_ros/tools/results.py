"""`irf-gait report`: the measured tables of ``docs/results.md`` and the README's headline table,
made from the commands that measure them, so that no figure in them is typed by hand.

Each section runs what its table's command runs (``irf-gait paper``, ``plan``, ``sim``, ``bench``) or
reads what it wrote (``irf-gait envelope --out docs/envelope``), keeps the figures in
``results.json`` with the commit and the date they were measured on, and renders them between the
markers ``<!-- generated: NAME -->`` and ``<!-- /generated -->`` of the Markdown files. Text outside
the markers (how to read a table, the real-time campaigns, which take an hour of one-at-a-time runs)
is left as it is. ``test/tools/test_results.py`` checks that the files are the rendering of the JSON.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import re
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from irf_gait_ros.config import MODEL_NAMES, Config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.planning.request import WalkRequest

RESULTS_JSON = "results.json"
RESULTS_MD = "results.md"
MARKER = re.compile(r"(<!-- generated: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- /generated -->)", re.DOTALL)
PLAN_RADII_M = (0.5, 0.67, 2.0)
# The closed-loop cases of the README since the first round: (label, radius, direction, step time).
CLOSED_LOOP_CASES: tuple[tuple[str, float, str, float], ...] = (
    ("2 km/h, r_c 0.67 m, right", 0.67, "right", 0.6),
    ("2 km/h, r_c 0.67 m, left", 0.67, "left", 0.6),
    ("2 km/h, straight", math.inf, "left", 0.6),
    ("1 km/h, r_c 1.06 m, right", 1.06, "right", 1.2),
    ("1 km/h, r_c 1.06 m, left", 1.06, "left", 1.2),
    ("3 km/h (T 0.4 s), r_c 0.67 m, right", 0.67, "right", 0.4),
)
ENVELOPE_JSON = Path("envelope") / "envelope.json"  # under the report's folder (docs/)
ENVELOPE_MUJOCO_JSON = Path("envelope_mujoco") / "envelope.json"  # irf-gait envelope --engine mujoco


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def _commit(path: Path | None = None) -> str:
    """The commit the figures are measured on (``+`` when the tree had changes), or ``unknown``;
    for figures read from a file, the commit that last changed it."""
    if path is not None:
        return _git("log", "-1", "--format=%h", "--", str(path)) or "unknown"
    head = _git("rev-parse", "--short", "HEAD")
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return (head + ("+" if dirty else "")) if head else "unknown"


def _cm(value_m: float | None, digits: int = 2) -> str:
    return "-" if value_m is None else f"{value_m * 100:.{digits}f}"


# ---- measuring ---------------------------------------------------------------------------------


def measure_paper(config: Config, out: Path) -> dict[str, Any]:
    """``irf-gait paper``: the four Sec. 5 cases (its figures go to ``out/paper``)."""
    from irf_gait_ros.tools.paper import run_paper_cases

    with tempfile.TemporaryDirectory(prefix="irf_gait_paper_") as figures:
        return json.loads(run_paper_cases(config, Path(figures)).read_text())


def measure_plans(config: Config, out: Path) -> dict[str, Any]:
    """``irf-gait plan --model M --radius R --steps 12 [--leg-momentum off]``: each model's
    world-frame LIP residual at three radii, with and without the legs' momentum, and its solve p99."""
    from irf_gait_ros.tools.report import plan_walk, summary

    rows = []
    for model in MODEL_NAMES:
        row: dict[str, Any] = {"model": model}
        for momentum in (True, False):
            planning = dataclasses.replace(config, mpc=dataclasses.replace(config.mpc, leg_momentum=momentum))
            for radius in PLAN_RADII_M:
                request = WalkRequest.from_defaults(config.gait, model=model, radius_m=radius, steps=12)
                s = summary(plan_walk(request, planning))
                key = f"{'legs' if momentum else 'paper'}_{radius}"
                row[f"residual_{key}_m"] = s["world_lip_residual_rms_m"]
                if momentum and radius == 0.67:
                    row["solve_ms_p99"] = s["mpc_solve_ms_p99"]
        rows.append(row)
    return {"radii_m": list(PLAN_RADII_M), "rows": rows}


def measure_closed_loop(config: Config, out: Path) -> dict[str, Any]:
    """``irf-gait sim --steps 12 [--radius R --direction D --step-time T] [--engine E]``: `irf` and
    `lip` on the simulated robot, estimator, sensor noise and stabilizer on (the defaults)."""
    from irf_gait_ros.tools.sim_report import sim_summary
    from irf_gait_ros.tools.sim_run import run_sim

    rows = []
    for label, radius, direction, step_s in CLOSED_LOOP_CASES:
        request = WalkRequest.from_defaults(
            config.gait, radius_m=radius, direction=direction, step_duration_s=step_s, steps=12
        )
        irf = sim_summary(run_sim(config, request.replace(model="irf")))
        lip = sim_summary(run_sim(config, request.replace(model="lip")))
        rows.append({"case": label, "irf": irf, "lip": lip})
    return {"rows": rows}


def measure_mujoco(config: Config, out: Path) -> dict[str, Any]:
    """The closed-loop cases on the second engine (``irf-gait sim --engine mujoco``)."""
    return measure_closed_loop(
        dataclasses.replace(config, sim=dataclasses.replace(config.sim, engine="mujoco")), out
    )


def measure_bench(config: Config, out: Path) -> dict[str, Any]:
    """``irf-gait bench``: the controller cycle and its split per model, the estimator and physics."""
    from irf_gait_ros.tools.bench import run_bench

    return run_bench(WalkRequest.from_defaults(config.gait), config)


def _envelope_cells(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        raise IrfGaitError(f"{path}: no envelope to report; run irf-gait envelope --out {path.parent} first")
    return json.loads(path.read_text())["cells"]


def _walked(cells: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    walked: dict[str, dict[str, int]] = {}
    for c in cells:
        counts = walked.setdefault(c["model"], {"cells": 0, "walked": 0})
        counts["cells"] += 1
        counts["walked"] += 0 if c["fell"] else 1
    return walked


def measure_envelope(config: Config, out: Path) -> dict[str, Any]:
    """What ``irf-gait envelope --out docs/envelope`` wrote (six minutes: run it on its own)."""
    path = out / ENVELOPE_JSON
    return {"walked": _walked(_envelope_cells(path)), "commit": _commit(path)}


def measure_envelope_mujoco(config: Config, out: Path) -> dict[str, Any]:
    """What ``irf-gait envelope --engine mujoco --out docs/envelope_mujoco`` wrote, and the cells
    whose outcome (walked or fell) differs from PyBullet's envelope."""
    path = out / ENVELOPE_MUJOCO_JSON
    cells = _envelope_cells(path)
    key = ("model", "radius_m", "step_time_s")
    pybullet = {tuple(c[k] for k in key): c for c in _envelope_cells(out / ENVELOPE_JSON)}
    changed = [
        {"model": c["model"], "radius_m": c["radius_m"], "step_time_s": c["step_time_s"],
         "mujoco": _outcome(c), "pybullet": _outcome(pybullet[tuple(c[k] for k in key)])}
        for c in cells
        if tuple(c[k] for k in key) in pybullet and c["fell"] != pybullet[tuple(c[k] for k in key)]["fell"]
    ]  # fmt: skip
    return {"walked": _walked(cells), "changed": changed, "commit": _commit(path)}


def _outcome(cell: dict[str, Any]) -> str:
    if cell["fell"]:
        return f"fell after {cell['steps_completed']} steps"
    return f"walked ({_cm(cell['zmp_err_lateral_rms_m'], 1)} / {_cm(cell['zmp_err_forward_rms_m'], 1)} cm)"


MEASURES: dict[str, Callable[[Config, Path], dict[str, Any]]] = {
    "paper": measure_paper,
    "plans": measure_plans,
    "closed_loop": measure_closed_loop,
    "mujoco": measure_mujoco,
    "bench": measure_bench,
    "envelope": measure_envelope,
    "envelope_mujoco": measure_envelope_mujoco,
}
SECTIONS = tuple(MEASURES)


def measure(
    config: Config, out: Path, sections: list[str], previous: dict[str, Any], save: Callable[[dict], None]
) -> dict[str, Any]:
    """The sections asked measured anew (with the commit and date), the others kept from ``previous``;
    ``save`` is called after each (a long report keeps what it has measured)."""
    data = dict(previous)
    for name in sections:
        figures = MEASURES[name](config, out)
        commit = figures.pop("commit", None) or _commit()
        data[name] = {"commit": commit, "date": datetime.date.today().isoformat(), "figures": figures}
        save(data)
    return data


# ---- rendering ---------------------------------------------------------------------------------


def _measured_on(section: dict[str, Any]) -> str:
    return f"(measured on `{section['commit']}`, {section['date']})"


def render_paper(section: dict[str, Any]) -> list[str]:
    lines = [
        "| case | r_c [m] | T_step [s] | v [km/h] | COM shift mean / max [cm] | paper [cm] "
        "| dzmp mean / max [cm] | paper peak [cm] | v^2 h/(g r) [cm] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in section["figures"]["cases"]:
        lines.append(
            f"| {r['case']} | {r['radius_m']} | {r['step_duration_s']} | {r['speed_kmh']:.2f} "
            f"| {_cm(r['com_shift_mean_m'])} / {_cm(r['com_shift_max_m'])} "
            f"| {r['paper_com_shift_cm'] or '-'} "
            f"| {_cm(r['dzmp_mean_m'])} / {_cm(r['dzmp_max_m'])} | {r['paper_dzmp_max_cm'] or '-'} "
            f"| {_cm(r['dzmp_formula_mean_m'])} |"
        )
    return lines


def render_plans(section: dict[str, Any]) -> list[str]:
    radii = section["figures"]["radii_m"]
    span = " / ".join(str(r) for r in radii)
    lines = [
        f"| model | residual r {span} m [mm] | paper's LIP (`--leg-momentum off`) [mm] | solve p99 [ms] |",
        "| --- | --- | --- | --- |",
    ]
    for row in section["figures"]["rows"]:
        legs = " / ".join(f"{row[f'residual_legs_{r}_m'] * 1e3:.2f}" for r in radii)
        paper = " / ".join(f"{row[f'residual_paper_{r}_m'] * 1e3:.2f}" for r in radii)
        lines.append(f"| `{row['model']}` | {legs} | {paper} | {row['solve_ms_p99']:.2f} |")
    return lines


def _lip_outcome(lip: dict[str, Any], irf: dict[str, Any]) -> str:
    if lip["fell"]:
        return f"fell after {lip['steps_completed']} of {lip['steps']} steps"
    return f"{lip['steps_completed']} steps, {_cm(lip['zmp_err_lateral_rms_m'])} cm lateral"


def render_closed_loop(section: dict[str, Any]) -> list[str]:
    lines = [
        "| case | irf: steps | ZMP err lateral / forward [cm] | DCM err [cm] | measured - commanded ZMP [cm] "
        "| stabilizer effort irf / lip [cm] | estimator COM [mm] / velocity [cm/s] | realtime factor | lip |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in section["figures"]["rows"]:
        irf, lip = row["irf"], row["lip"]
        fell = " (fell)" if irf["fell"] else ""
        lines.append(
            f"| {row['case']} | {irf['steps_completed']}{fell} "
            f"| {_cm(irf['zmp_err_lateral_rms_m'])} / {_cm(irf['zmp_err_forward_rms_m'])} "
            f"| {_cm(irf['dcm_err_rms_m'])} | {_cm(irf['zmp_cmd_err_rms_m'])} "
            f"| {_cm(irf['stabilizer_effort_rms_m'])} / {_cm(lip['stabilizer_effort_rms_m'])} "
            f"| {_cm(irf['estimator_com_err_rms_m'] and irf['estimator_com_err_rms_m'] * 10, 1)} "
            f"/ {_cm(irf['estimator_com_vel_err_rms_mps'])} | {irf['realtime_factor']:.2f} "
            f"| {_lip_outcome(lip, irf)} |"
        )
    return lines


def render_bench(section: dict[str, Any]) -> list[str]:
    figures = section["figures"]
    lines = [
        "| model | MPC solve p50 / p99 [ms] | controller cycle p50 / p99 / max [ms] "
        "| plan / IK / feedforward / feedback p50 [ms] |",
        "| --- | --- | --- | --- |",
    ]
    for model in MODEL_NAMES:
        m = figures[model]
        solve, cycle, split = m["mpc_solve_ms"], m["controller_cycle_ms"], m["controller_split_ms"]
        parts = " / ".join(f"{split[k]['p50']:.3f}" for k in ("plan", "ik", "feedforward", "feedback"))
        lines.append(
            f"| `{model}` | {solve['p50']:.3f} / {solve['p99']:.3f} "
            f"| {cycle['p50']:.3f} / {cycle['p99']:.3f} / {cycle['max']:.2f} | {parts} |"
        )
    e, p = figures["estimator_ms"], figures["physics_step_ms"]
    lines += [
        "",
        f"The estimator: {e['p50']:.3f} / {e['p99']:.3f} ms per reading; the physics step (PyBullet, "
        f"with sensing): {p['p50']:.3f} / {p['p99']:.3f} ms (p50 / p99); "
        f"{figures['cycles']} cycles per model.",
    ]
    return lines


def render_envelope(section: dict[str, Any]) -> list[str]:
    walked = section["figures"]["walked"]
    lines = ["| model | cells walked (no fall) |", "| --- | --- |"]
    lines += [f"| `{m}` | {c['walked']} of {c['cells']} |" for m, c in walked.items()]
    return lines


def render_envelope_mujoco(section: dict[str, Any]) -> list[str]:
    lines = render_envelope(section)
    changed = section["figures"]["changed"]
    lines += ["", f"Cells whose outcome differs from PyBullet's: {len(changed)}."]
    if changed:
        lines += ["", "| model | r [m] | T_step [s] | MuJoCo | PyBullet |", "| --- | --- | --- | --- | --- |"]
        for c in changed:
            radius = "straight" if c["radius_m"] is None else c["radius_m"]
            lines.append(
                f"| `{c['model']}` | {radius} | {c['step_time_s']:.3f} | {c['mujoco']} | {c['pybullet']} |"
            )
    return lines


def headline(data: dict[str, Any]) -> list[str]:
    """The README's headline table: a few figures of the sections, each with its command."""
    paper = {r["case"]: r for r in data["paper"]["figures"]["cases"]}["d"]
    plans = {r["model"]: r for r in data["plans"]["figures"]["rows"]}
    fast = data["closed_loop"]["figures"]["rows"][0]
    irf, lip = fast["irf"], fast["lip"]
    mj_fast = data["mujoco"]["figures"]["rows"][0]
    mj_irf, mj_lip = mj_fast["irf"], mj_fast["lip"]
    cycle = data["bench"]["figures"]["irf"]["controller_cycle_ms"]
    walked = data["envelope"]["figures"]["walked"]
    return [
        "| what | figure | command |",
        "| --- | --- | --- |",
        f"| Sec. 5 case (d), 2 km/h, r_c 0.67 m: the COM's shift towards the centre, max | "
        f"{_cm(paper['com_shift_max_m'])} cm (paper: {paper['paper_com_shift_cm']} cm) | `irf-gait paper` |",
        "| the plan's world-frame LIP residual at r 0.67 m, `irf` / `irf_full` / `lip` | "
        + " / ".join(f"{plans[m]['residual_legs_0.67_m'] * 1e3:.1f}" for m in ("irf", "irf_full", "lip"))
        + " mm | `irf-gait plan --model M --radius 0.67` |",
        f"| the simulated BHR-6 at 2 km/h on r_c 0.67 m (12 steps), `irf`: ZMP error lateral / forward | "
        f"{_cm(irf['zmp_err_lateral_rms_m'])} / {_cm(irf['zmp_err_forward_rms_m'])} cm RMS, "
        f"{irf['steps_completed']} steps | `irf-gait sim` |",
        f"| the same walk planned by the plain LIP | {_lip_outcome(lip, irf)} | `irf-gait sim --model lip` |",
        f"| the same two walks on MuJoCo, the second contact model: `irf` / `lip` | "
        f"{_cm(mj_irf['zmp_err_lateral_rms_m'])} / {_cm(mj_irf['zmp_err_forward_rms_m'])} cm, "
        f"{mj_irf['steps_completed']} steps / {_lip_outcome(mj_lip, mj_irf)} "
        "| `irf-gait sim --engine mujoco` |",
        f"| turning envelope (radius x speed, 30 cells), walked by `irf` / `lip` | "
        f"{walked['irf']['walked']} / {walked['lip']['walked']} of {walked['irf']['cells']} "
        f"| `irf-gait envelope` |",
        f"| the controller cycle per 4 ms state (`irf`: plan, IK, feedforward, feedback) p50 / p99 | "
        f"{cycle['p50']:.2f} / {cycle['p99']:.2f} ms | `irf-gait bench` |",
    ]


RENDERERS: dict[str, Callable[[dict[str, Any]], list[str]]] = {
    "paper": render_paper,
    "plans": render_plans,
    "closed_loop": render_closed_loop,
    "mujoco": render_closed_loop,  # the same table, on the second engine
    "bench": render_bench,
    "envelope": render_envelope,
    "envelope_mujoco": render_envelope_mujoco,
}


def render_block(name: str, data: dict[str, Any]) -> str:
    """The Markdown between the markers of ``name``."""
    if name == "headline":
        return "\n".join(headline(data)) + "\n"
    section = data[name]
    return "\n".join([*RENDERERS[name](section), "", _measured_on(section)]) + "\n"


def fill(text: str, data: dict[str, Any]) -> str:
    """``text`` with every generated block rendered anew from ``data``."""
    return MARKER.sub(lambda m: m.group(1) + render_block(m.group("name"), data) + m.group(4), text)


def blocks(text: str) -> dict[str, str]:
    """The generated blocks of a Markdown text, by name."""
    return {m.group("name"): m.group("body") for m in MARKER.finditer(text)}


def write_report(config: Config, out: Path, sections: list[str], readme: Path | None) -> Path:
    """Measure ``sections`` into ``out/results.json`` and render ``out/results.md`` (and the README's
    headline) from it. A results.md without markers yet gets one block per section."""
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / RESULTS_JSON, out / RESULTS_MD
    previous = json.loads(json_path.read_text()) if json_path.is_file() else {}
    data = measure(
        config, out, sections, previous, lambda d: json_path.write_text(json.dumps(d, indent=1) + "\n")
    )
    missing = [name for name in SECTIONS if name not in data]
    if md_path.is_file():
        text = md_path.read_text()
    else:
        text = "# Results\n\n" + "".join(
            f"## {n}\n\n<!-- generated: {n} -->\n<!-- /generated -->\n\n" for n in data
        )
    md_path.write_text(fill(text, data))
    if readme is not None and readme.is_file() and not missing:
        readme.write_text(fill(readme.read_text(), data))
    return md_path
