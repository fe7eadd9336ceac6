"""The compiled kernels (irf_gait_ros/compiled.py) are compiled once, for their one signature, when
their module is imported, never in the middle of a walk: a call with other array types is refused."""

import importlib
import pkgutil

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import irf_gait_ros
import sim_bridge
from irf_gait_ros.planning.lip import _advance_rows

PACKAGES = ((irf_gait_ros, "irf_gait_ros."), (sim_bridge, "sim_bridge."))  # the simulator's F/T arithmetic


def _kernels() -> list[tuple[str, CPUDispatcher]]:
    found = []
    infos = [info for package, prefix in PACKAGES for info in pkgutil.walk_packages(package.__path__, prefix)]
    for info in infos:
        if ".ros" in info.name or ".tools" in info.name or info.name.endswith("_node"):
            continue  # no kernels there, and the nodes need a ROS environment to import
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                found.append((f"{info.name}.{name}", value))
    return found


def test_every_kernel_is_compiled_for_one_signature_at_import() -> None:
    kernels = _kernels()
    assert len(kernels) >= 10, [name for name, _ in kernels]
    for name, dispatcher in kernels:
        assert len(dispatcher.signatures) == 1, name


def test_a_call_with_other_array_types_is_refused_not_compiled() -> None:
    states, step = np.zeros((2, 3)), np.zeros(3)
    out = np.zeros((2, 3))
    _advance_rows(states, np.zeros(2), np.zeros(2), np.eye(3), step, step, out)  # the signature's types
    with pytest.raises(TypeError):
        _advance_rows(np.zeros((2, 6))[:, ::2], np.zeros(2), np.zeros(2), np.eye(3), step, step, out)
    with pytest.raises(TypeError):
        _advance_rows(states.astype(np.float32), np.zeros(2), np.zeros(2), np.eye(3), step, step, out)
    assert len(_advance_rows.signatures) == 1
