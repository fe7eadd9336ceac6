"""The four cases of the paper's Sec. 5, from one configuration, beside the paper's values."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from irf_gait_ros.config import Config
from irf_gait_ros.planning.planner import TurningWalkPlanner
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.plots import (
    fig11_zmp_footprints,
    fig12_com_world,
    fig13_com_irf,
    fig14_dzmp,
    fig15_16_angles,
)
from irf_gait_ros.tools.report import PlannedWalk, plan_walk, summary

# Sec. 5: D_step = 0.33 m; T_step 1.2 s is 1 km/h, 0.6 s is 2 km/h (method notes). Fig. 12 order (a)-(d).
PAPER_CASES: list[dict[str, Any]] = [
    {
        "case": "a",
        "radius_m": 1.06,
        "step_duration_s": 1.2,
        "paper_com_shift_cm": None,
        "paper_dzmp_max_cm": None,
    },
    {
        "case": "b",
        "radius_m": 0.67,
        "step_duration_s": 1.2,
        "paper_com_shift_cm": 0.8,
        "paper_dzmp_max_cm": None,
    },
    {
        "case": "c",
        "radius_m": 1.06,
        "step_duration_s": 0.6,
        "paper_com_shift_cm": 2.5,
        "paper_dzmp_max_cm": None,
    },
    {
        "case": "d",
        "radius_m": 0.67,
        "step_duration_s": 0.6,
        "paper_com_shift_cm": 4.5,
        "paper_dzmp_max_cm": 6.2,
    },
]
TOLERANCE = 0.35  # the acceptance band around the paper's figures


def _within(value_cm: float, paper_cm: float | None) -> str:
    if paper_cm is None:
        return "-"
    return "yes" if abs(value_cm - paper_cm) <= TOLERANCE * paper_cm else "NO"


def run_paper_cases(config: Config, out: Path) -> Path:
    """Plan the four cases (irf and lip, right turns, 12 steps), write figures, paper.json and paper.md.

    The paper's own model: the plain LIP of Eqs 5-6, without the legs' momentum (``mpc.leg_momentum``).
    """
    config = dataclasses.replace(config, mpc=dataclasses.replace(config.mpc, leg_momentum=False))
    out.mkdir(parents=True, exist_ok=True)
    walks: list[PlannedWalk] = []
    full = []  # irf_full on the same footsteps, for Figs 12-14 (the table is the paper's irf)
    rows = []
    for case in PAPER_CASES:
        request = WalkRequest.from_defaults(
            config.gait,
            model="irf",
            radius_m=case["radius_m"],
            step_duration_s=case["step_duration_s"],
            step_length_m=0.33,
        )
        walk = plan_walk(request, config)
        walks.append(walk)
        full.append(TurningWalkPlanner(config, request.replace(model="irf_full"), walk.footsteps).run())
        s = summary(walk)
        rows.append({**case, **s})
    fig11_zmp_footprints(walks[0], out / "fig11_zmp_footprints.png")
    fig12_com_world(walks, out / "fig12_com_world.png", full)
    fig13_com_irf([walks[1], walks[3]], out / "fig13_com_irf.png", [full[1], full[3]])
    fig14_dzmp(walks, out / "fig14_dzmp.png", full)
    fig15_16_angles(walks[3], out / "fig15_hip_yaw.png", out / "fig16_angles.png")
    path = out / "paper.json"
    path.write_text(json.dumps({"com_height_m": config.robot.com_height_m, "cases": rows}, indent=1))
    lines = [
        f"# Sec. 5 of the paper, reproduced (one configuration, h_com = {config.robot.com_height_m} m)",
        "",
        "| case | r_c [m] | T_step [s] | v [km/h] | COM shift mean / max [cm] | paper [cm] | within 35 % "
        "| dzmp mean / max [cm] | paper peak [cm] | within 35 % | v^2 h/(g r) [cm] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        shift_max, dzmp_max = r["com_shift_max_m"] * 100, r["dzmp_max_m"] * 100
        lines.append(
            f"| {r['case']} | {r['radius_m']} | {r['step_duration_s']} | {r['speed_kmh']:.2f} | "
            f"{r['com_shift_mean_m'] * 100:.2f} / {shift_max:.2f} | {r['paper_com_shift_cm'] or '-'} | "
            f"{_within(shift_max, r['paper_com_shift_cm'])} | "
            f"{r['dzmp_mean_m'] * 100:.2f} / {dzmp_max:.2f} | "
            f"{r['paper_dzmp_max_cm'] or '-'} | {_within(dzmp_max, r['paper_dzmp_max_cm'])} | "
            f"{r['dzmp_formula_mean_m'] * 100:.2f} |"
        )
    lines += [
        "",
        "D_step = 0.33 m in every case; 'COM shift' is irf minus lip, lateral, in the IRF, steady steps.",
    ]
    (out / "paper.md").write_text("\n".join(lines) + "\n")
    return path
