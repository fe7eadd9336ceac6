"""The Jazzy `main()` idiom shared by both console-script nodes."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from irf_gait_ros.errors import IrfGaitError


def spin_main(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown, clean up; no traceback on exit."""
    rclpy.init(args=args)
    node: Node | None = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # SIGINT shuts the context down while the executor builds its wait set (an rclpy race):
        # that is a shutdown, not a failure. Any other RCL error is re-raised.
        if rclpy.ok():
            raise
    except (IrfGaitError, ParameterException) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
