"""The simulated robot in a process of its own, so physics runs beside the controller.

The controller's work for the next control cycle (MPC, IK, inverse dynamics) does not need the
robot's newest state, only its last touch (the pelvis attitude torque) does. So while this process
steps the physics of cycle ``k``, the caller prepares cycle ``k + 1``, and then finishes it with
the state that cycle ``k`` returns: the same computations in the same order as one process would
do them, on two cores. The walk is the same to the last bit (``test_sim_robot.py``).

The interface is the one a simulated robot (``hardware.RobotSimulator``) offers the closed loop:
``place_and_settle``, ``read``, ``start`` (send a command; the physics starts) and ``wait`` (its
sample).
"""

from __future__ import annotations

import socket
import subprocess
import sys
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irf_gait_ros.config import Config
from irf_gait_ros.errors import IrfGaitError
from irf_gait_ros.robot.interface import JointCommand
from sim_bridge.engines import make_simulator
from sim_bridge.hardware import SimSample

FloatArray = NDArray[np.float64]


def _serve(conn: Connection, config: Config, gui: bool) -> None:
    """The worker: one simulated robot (on ``sim.engine``), driven by (operation, arguments)
    messages; each answer is
    ("ok", value) or ("error", a one-line reason), so the caller raises the worker's own errors."""
    try:
        robot = make_simulator(config, gui=gui)
    except IrfGaitError as exc:
        conn.send(("error", str(exc)))
        conn.close()
        return
    try:
        while True:
            try:
                op, args = conn.recv()
            except (EOFError, ConnectionError):  # the controller is gone: nothing left to simulate
                break
            if op == "close":
                break
            if op == "step":
                robot.command_arrays(*args)
                conn.send(("ok", robot.advance()))
            elif op == "place_and_settle":
                conn.send(("ok", robot.place_and_settle(*args)))
            elif op == "push":
                robot.push(*args)
                conn.send(("ok", None))
            elif op == "read":
                conn.send(("ok", robot.read()))
            elif op == "info":
                conn.send(("ok", {"dt": robot.dt, "torque_limits": robot.torque_limits}))
    finally:
        robot.close()
        conn.close()


class PhysicsProcess:
    """A simulated robot in a fresh interpreter (``python -m sim_bridge.physics_process``).

    Not multiprocessing's fork (the caller may hold threads, e.g. DDS) nor its spawn (that re-runs
    the caller's main script): a plain subprocess, with a socket pair for the messages.
    """

    def __init__(self, config: Config, gui: bool = False) -> None:
        mine, theirs = socket.socketpair()
        fd = theirs.fileno()
        self._process = subprocess.Popen(
            [sys.executable, "-m", "sim_bridge.physics_process", str(fd)], pass_fds=(fd,)
        )
        theirs.close()
        self._conn = Connection(mine.detach())
        self._send((config, gui))
        self._pending = False
        info = self._call("info")
        self.dt: float = info["dt"]
        self.torque_limits: FloatArray = info["torque_limits"]

    def _call(self, op: str, *args: Any) -> Any:
        self._send((op, args))
        return self._receive()

    def _receive(self) -> Any:
        try:
            status, value = self._conn.recv()
        except (EOFError, OSError) as exc:
            self._process.wait(timeout=5.0)
            code = self._process.returncode
            raise IrfGaitError(f"the physics process ended unexpectedly (exit code {code})") from exc
        if status == "error":
            raise IrfGaitError(value)
        return value

    def place_and_settle(self, command: JointCommand) -> SimSample:
        return self._call("place_and_settle", command)

    def read(self) -> SimSample:
        return self._call("read")

    def push(self, force_world: FloatArray, t_start: float, duration_s: float) -> None:
        self._call("push", force_world, t_start, duration_s)

    def start(self, command: JointCommand) -> None:
        """Send the command for the next control period; the physics runs while the caller works."""
        self._send(("step", (command.positions, command.velocities, command.efforts)))
        self._pending = True

    def _send(self, message: tuple) -> None:
        try:
            self._conn.send(message)
        except OSError as exc:
            raise IrfGaitError(f"the physics process is gone ({exc})") from exc

    def wait(self) -> SimSample:
        """The sample at the end of the period that ``start`` began."""
        if not self._pending:
            raise IrfGaitError("wait() without start()")
        self._pending = False
        return self._receive()

    def close(self) -> None:
        if self._process.poll() is None:
            try:
                if self._pending:
                    self.wait()
                self._conn.send(("close", ()))
                self._process.wait(timeout=5.0)
            except (IrfGaitError, OSError, subprocess.TimeoutExpired):
                self._process.kill()
                self._process.wait()
        self._conn.close()


if __name__ == "__main__":
    connection = Connection(int(sys.argv[1]))
    _serve(connection, *connection.recv())
