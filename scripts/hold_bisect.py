"""The longest command hold the robot survives (irf-gait sim --command-hold-*), with and without the
preview, bisected at several moments of the step: 2 km/h, r 0.67 m right, 12 steps.

    .venv/bin/python scripts/hold_bisect.py [--out out/hold.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from irf_gait_ros.config import load_config
from irf_gait_ros.planning.request import WalkRequest
from irf_gait_ros.tools.disturbances import CommandHold
from irf_gait_ros.tools.sim_run import run_sim

# Walk times (s): the start of a single support, its middle and its end, and a double support
# (steps start at 1.0 s and last 0.6 s, the last 0.12 s of each in double support).
MOMENTS_S = (3.4, 3.64, 3.88, 3.94)


def survives(config, request, at_s: float, duration_s: float, preview: bool) -> bool:
    result = run_sim(config, request, hold=CommandHold(at_s, duration_s, preview))
    return not result.fell and not result.planner_error


def longest(
    config, request, at_s: float, preview: bool, lo: float = 0.0, hi: float = 1.0, tol: float = 0.01
) -> float:
    """Bisection on the hold's length (s): ``lo`` survived, ``hi`` not (checked first)."""
    if survives(config, request, at_s, hi, preview):
        return hi
    while hi - lo > tol:
        mid = round(0.5 * (lo + hi) / 0.004) * 0.004  # whole control periods
        if mid <= lo or mid >= hi:
            break
        if survives(config, request, at_s, mid, preview):
            lo = mid
        else:
            hi = mid
    return lo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/hold.json"))
    args = parser.parse_args()
    config = load_config()
    request = WalkRequest.from_defaults(config.gait, steps=12)
    rows = []
    for at_s in MOMENTS_S:
        row = {"at_s": at_s}
        for preview in (True, False):
            row["preview" if preview else "hold_last"] = longest(config, request, at_s, preview)
        rows.append(row)
        print(row, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
