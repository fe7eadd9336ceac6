"""The physics engine a simulated robot runs on (``sim.engine``): PyBullet (``simulation.py``) or
MuJoCo (``mujoco_sim.py``), behind one interface (``hardware.RobotSimulator``)."""

from __future__ import annotations

from irf_gait_ros.config import Config
from sim_bridge.hardware import RobotSimulator


def make_simulator(config: Config, gui: bool = False) -> RobotSimulator:
    """The robot of ``config`` on its engine (each engine's module is imported only when used)."""
    if config.sim.engine == "mujoco":
        from sim_bridge.mujoco_sim import MujocoRobot

        return MujocoRobot(config, gui=gui)
    from sim_bridge.simulation import SimulatedRobot

    return SimulatedRobot(config, gui=gui)
