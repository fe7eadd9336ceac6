"""`irf-gait`: the command-line tool (plan, bench, sim, paper)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from irf_gait_ros.errors import IrfGaitError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="irf-gait", description="Turning-walk planning in the IRF.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("plan", help="offline plan of a walk (no simulator, no ROS)")
    sub.add_parser("bench", help="time the irf, lip and world planners on the same walk")
    sub.add_parser("sim", help="closed-loop walk of the simulated robot in PyBullet")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        raise IrfGaitError(f"'{args.command}' is not available yet")
    except IrfGaitError as exc:
        print(f"irf-gait {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
