"""The README's colcon build, run as written in a temporary workspace with this repository cloned
into src/, and the installed planner started from the install space."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.executable).parent.parent
# The README's command (with the cmake arguments a venv prefix needs; a full install needs none).
COLCON_BUILD = (
    "colcon build --paths src/irf_gait_ros src/irf_gait_ros/msg_defs "
    f"--cmake-args -DPython3_EXECUTABLE={VENV}/bin/python -DBUILD_TESTING=OFF"
)


def test_colcon_builds_both_packages_and_the_installed_planner_loads_the_install_share(
    tmp_path: Path,
) -> None:
    assert COLCON_BUILD.split(" --cmake-args")[0] in (REPO / "README.md").read_text()
    subprocess.run(["git", "clone", "-q", str(REPO), str(tmp_path / "src" / "irf_gait_ros")], check=True)
    env = {**os.environ, "AMENT_PREFIX_PATH": str(VENV), "CMAKE_PREFIX_PATH": str(VENV)}
    env["PATH"] = f"{VENV}/bin:{env['PATH']}"
    build = subprocess.run(
        COLCON_BUILD, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    assert "Finished <<< irf_gait_msgs" in build.stdout and "Finished <<< irf_gait_ros" in build.stdout
    install = tmp_path / "install"
    planner = install / "irf_gait_ros" / "lib" / "irf_gait_ros" / "irf_planner"
    assert planner.is_file() and (install / "irf_gait_msgs").is_dir()
    share = install / "irf_gait_ros" / "share" / "irf_gait_ros" / "config"
    assert (share / "gait.yaml").is_file() and (share / "irf_gait.rviz").is_file()
    # Started after sourcing the workspace, from outside any checkout: it loads the install share.
    script = f"source {install}/setup.bash && exec {planner}"
    proc = subprocess.Popen(
        ["bash", "-c", script],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: list[str] = []
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "loaded configuration from" in line:
                break
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    loaded = next(line for line in lines if "loaded configuration from" in line)
    assert str(share) in loaded, loaded
    assert proc.returncode == 0
