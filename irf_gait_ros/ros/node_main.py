"""The Jazzy `main()` idiom shared by the console-script nodes, with a shutdown that is always clean.

rclpy's own signal handler shuts the context down from inside the signal, while a callback may be
publishing: that callback then fails with "publisher's context is invalid" and the process exits
1 with a traceback. Raising KeyboardInterrupt from a handler is no better: it can land inside
rclpy's C++ message conversion and come out as a RuntimeError. Here rclpy installs no handler;
SIGINT and SIGTERM only set ``STOP`` and wake the executor, the loop ends between two callbacks
(the executor wakes at least every ``WAKE_S``), and the node is destroyed before the context is
shut down: exit code 0, no traceback, whatever the node was doing.

A node with an ``rt_priority`` parameter (1-99) spins under SCHED_FIFO at that priority, as the
control threads of a robot do (ros2_control's controller manager runs its loop so), and the other
threads of its process (the middleware's) one below it. By default the bridge's real-time loop at
40, under it the estimator and the planner at 30 (``irf_robot_stack``: the higher of its nodes').
Measured in real time (``docs/results.md``, Real time), beside a busy process, bridge +
``irf_robot_stack``: on the normal scheduler the stack took 52-68 % of the states and the robot fell
in 4 of 4 walks; under SCHED_FIFO it took 94-99 % and walked 8 of 9. Under SCHED_FIFO for the spin
alone (tried earlier), the processes' DDS threads waited behind it on the normal scheduler and the
real-time loop got worse. Without the permission a node says so and runs on the normal scheduler.

The executor is rclpy's EventsExecutor (``rclpy.experimental``, in Jazzy): the default
SingleThreadedExecutor rebuilds its wait set on every spin, which in the planner (subscriptions,
timers, an action server and services) cost more than the 4 ms cycle can spare. Measured in real
time: with the SingleThreadedExecutor the commands reached the bridge 2 periods after their state
(median), with the EventsExecutor 1.
"""

from __future__ import annotations

import contextlib
import faulthandler
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from irf_gait_ros.errors import IrfGaitError

WAKE_S = 0.05  # the longest the executor blocks: how late a signal may be handled
# The interpreter's thread switch interval (5 ms by default): a change of the walk is planned in a
# worker thread (``planner_node``), and the control cycle must get the interpreter back within a
# fraction of its 4 ms period.
SWITCH_INTERVAL_S = 0.0005
RT_PRIORITY = {"irf_sim_bridge": 40, "irf_state_estimator": 30, "irf_planner": 30}  # defaults
STOP = threading.Event()  # set by SIGINT / SIGTERM: every loop of a node's process ends


def declare_rt_priority(node: Node) -> int:
    """Declare the node's ``rt_priority`` (SCHED_FIFO priority of its spin; 0 = normal scheduler)."""
    descriptor = ParameterDescriptor(
        description="SCHED_FIFO priority of this node's spin (1-99; 0 = the normal scheduler)",
        read_only=True,
        integer_range=[IntegerRange(from_value=0, to_value=99, step=1)],
    )
    return int(node.declare_parameter("rt_priority", RT_PRIORITY.get(node.get_name(), 0), descriptor).value)


def real_time_scheduling(nodes: list[Node]) -> None:
    """The spin under SCHED_FIFO at the highest ``rt_priority`` of the process's nodes, and every
    other thread of the process one below it.

    Every thread, not only the spin's: the middleware's own threads (DDS reception and events)
    carry the states and the commands, and on the normal scheduler they waited behind the spin and
    behind any busy process. One below, so that they never delay the spin itself. Threads started
    later inherit the priority of the thread that starts them.
    """
    priorities = [int(n.get_parameter("rt_priority").value) for n in nodes if n.has_parameter("rt_priority")]
    priority = max(priorities, default=0)
    if priority == 0:
        return
    spin = threading.get_native_id()
    try:
        threads = [int(tid) for tid in os.listdir("/proc/self/task")]
        for tid in threads:
            level = priority if tid == spin else max(priority - 1, 1)
            with contextlib.suppress(ProcessLookupError):  # a thread that ended meanwhile
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(level))
        nodes[0].get_logger().info(
            f"spinning under SCHED_FIFO, priority {priority} (the process's {len(threads) - 1} other threads"
            f" {max(priority - 1, 1)})"
        )
    except OSError as exc:
        nodes[0].get_logger().warn(f"no SCHED_FIFO ({exc}): spinning on the normal scheduler")


def spin_main(make_node: Callable[[], Node | list[Node]], args: list[str] | None = None) -> int:
    """Init rclpy, build the node (or nodes, one process and one executor), spin until SIGINT/SIGTERM
    or shutdown, clean up; 0 on a signal.

    A node with a ``spin(executor, stop)`` method runs its own loop (the bridge's real-time loop);
    it must return soon after ``stop`` (a threading.Event) is set, as the generic loop does.
    """
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    # SIGUSR1 prints every thread's Python stack to stderr (a process that does not end on SIGINT
    # says where it is: the tests send it before they kill one).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    executor = EventsExecutor()
    STOP.clear()

    def request_stop(signum: int, frame: object) -> None:
        STOP.set()
        executor.wake()

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    nodes: list[Node] = []
    try:
        made = make_node()
        nodes = made if isinstance(made, list) else [made]
        for node in nodes:
            executor.add_node(node)
        real_time_scheduling(nodes)
        node = nodes[0]
        # What was built at start-up lives as long as the node: the collector skips it from now on,
        # which keeps its passes (pauses of the control cycle) short.
        gc.freeze()
        spin = getattr(node, "spin", None)
        if callable(spin):
            spin(executor, STOP)
        else:
            while rclpy.ok() and not STOP.is_set():
                executor.spin_once(timeout_sec=WAKE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (IrfGaitError, ParameterException) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        # Signals during the clean-up are ignored: it is short, and a second Ctrl-C must not leave
        # a half-destroyed node behind a traceback.
        for s in previous:
            signal.signal(s, signal.SIG_IGN)
        executor.shutdown(timeout_sec=0.5)
        for made_node in nodes:
            made_node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 0
