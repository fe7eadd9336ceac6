"""The README's quick start does what it says: its rclpy snippet, run as written against the three
nodes started as the README starts them, walks the goal to its end with feedback at every landing."""

import re
import subprocess
import sys
from pathlib import Path

from ros_fixtures import assert_clean_exits, interrupt

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
NODES = ["irf_sim_bridge", "irf_state_estimator", "irf_planner"]


def _quick_start() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.DOTALL)
    assert len(blocks) == 1, "the README has one Python snippet, the quick start"
    return blocks[0]


def test_the_readmes_walk_goal_walks_to_done(tmp_path) -> None:
    snippet = _quick_start()
    steps = int(re.search(r"steps=(\d+)", snippet).group(1))
    logs = {name: tmp_path / f"{name}.log" for name in NODES}
    procs = [
        subprocess.Popen([str(BIN / name)], stdout=logs[name].open("w"), stderr=subprocess.STDOUT)
        for name in NODES
    ]
    try:
        client = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True, timeout=240)
    finally:
        codes = interrupt(procs, NODES)
    assert client.returncode == 0, client.stderr[-2000:]
    lines = client.stdout.split()
    assert lines[-3:] == ["done:", str(steps), "steps"], client.stdout[-500:]
    feedback = [int(x) for x in lines[:-3]]
    assert feedback == list(range(1, steps + 1)), feedback
    assert_clean_exits(codes, logs)
