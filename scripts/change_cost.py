"""What a change of a ``cmd_vel`` walk costs the planner node, in-process through the planning
worker's own protocol (``planning/worker.py``), without ROS and without the worker's process:

    .venv/bin/python scripts/change_cost.py [--changes 100] [--cycles-per-change 150] [--send-whole]

A 4-step walk of (0.3, 0, 0.2) is changed at every step (0.6 s of the robot's time) to another
velocity and back, as ``cmd_vel`` at 20 Hz changes it: each change as the node takes it when its
robot does not wait (``ChangeBeside``): the snapshot and the request made in the control thread,
pickled as the writer thread does (the walk named when it came from the worker: ``--send-whole``
sends it as before), planned as the worker plans it, its answer unpickled and its
planner made as the reader thread does, and taken over by the control cycle (``WalkSession.adopt``).
Per change: the control thread's part (the request, the adoption, and the first cycle after it less
a cycle's median), the other threads' part, the planning itself (the worker's), and the pickles'
sizes; p50/p99/max, and the p50 of the first and last 10 changes (a cost that grows with the walk's
age shows there). The last line, ``RESULT {...}``, is the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import pickle
import time

import numpy as np

from irf_gait_ros.config import load_config
from irf_gait_ros.planning import worker
from irf_gait_ros.planning.session import WalkSession
from irf_gait_ros.planning.twist import Twist, twist_request

COMMANDS = (Twist(0.3, 0.0, 0.2), Twist(0.25, 0.0, 0.1))
FIGURES = ("control thread [ms]", "other threads [ms]", "node [ms]", "worker [ms]", "sent [kB]", "back [kB]")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=100)
    parser.add_argument("--cycles-per-change", type=int, default=150)
    parser.add_argument("--send-whole", action="store_true", help="send every walk, never name it")
    args = parser.parse_args()
    config = load_config()
    session = WalkSession(config)
    session.request(twist_request(COMMANDS[0], config, 4))
    rows: dict[str, list[float]] = {name: [] for name in FIGURES}
    # The worker's plans of its answers, and the walk named by its answer (as ``PlanningWorker``
    # names a walk that came from its worker; ``--send-whole``: every walk sent, as before).
    kept: dict[int, object] = {}

    def named(fs: object) -> int | None:
        return None if args.send_whole or fs.kept_as is None else fs.kept_as[1]

    for i in range(args.changes):
        cycles = []
        for _ in range(args.cycles_per_change):
            start = time.perf_counter()
            session.cycle()
            cycles.append(time.perf_counter() - start)
        change = twist_request(COMMANDS[(i + 1) % len(COMMANDS)], config, 4)
        t0 = time.perf_counter()  # the control thread: PlanningWorker.plan
        sent = session.for_planning(session.planner.snapshot())
        sent.planner, sent._resume = (worker._in_transit(w, named) for w in (sent.planner, sent._resume))
        t1 = time.perf_counter()  # the writer thread
        request = pickle.dumps((i + 1, sent, change, session.planner.dt, i, frozenset({i})))
        t2 = time.perf_counter()  # the worker
        ident, there, asked, lead, seen, keep = pickle.loads(request)
        for gone in worker._let_go(kept, seen, keep):
            del kept[gone]
        planned_there, kept[ident] = worker._plan(worker._arrived(there, kept), asked, lead)
        answer = pickle.dumps((ident, planned_there, None))
        t3 = time.perf_counter()  # the reader thread
        planned = worker._received(pickle.loads(answer)[1], session.planner, None, (0, ident))
        t4 = time.perf_counter()  # the control thread: ChangeBeside.take, then the next cycle
        session.adopt(planned)
        t5 = time.perf_counter()
        session.cycle()
        first_extra = max(time.perf_counter() - t5 - float(np.median(cycles)), 0.0)
        control, other = t1 - t0 + t5 - t4 + first_extra, t2 - t1 + t4 - t3
        for name, value in zip(
            FIGURES,
            (
                control * 1e3,
                other * 1e3,
                (control + other) * 1e3,
                (t3 - t2) * 1e3,
                len(request) / 1e3,
                len(answer) / 1e3,
            ),
            strict=True,
        ):
            rows[name].append(value)
    result = {"changes": args.changes, "walked [s]": round(session.planner.t, 2)}
    for name, values in rows.items():
        v = np.array(values)
        figures = (np.percentile(v, 50), np.percentile(v, 99), v.max(), np.median(v[:10]), np.median(v[-10:]))
        result[name] = [round(float(x), 2) for x in figures]
        print(
            f"{name:20s} p50 {figures[0]:8.2f}  p99 {figures[1]:8.2f}  max {figures[2]:8.2f}  "
            f"first 10 {figures[3]:8.2f}  last 10 {figures[4]:8.2f}"
        )
    print("RESULT " + json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
