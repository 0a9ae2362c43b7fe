"""
The shared ``main()`` of every executable: init, spin one node, shut down cleanly.

Executor
--------
Every node executable spins its node with one executor in the main thread, chosen by
the environment variable ``LATENT_CONTROL_EXECUTOR``:

- ``events`` (default): ``rclpy.experimental.EventsExecutor``, callbacks dispatched
  from C++ without rebuilding a wait set in Python for every message;
- ``single``: ``rclpy.executors.SingleThreadedExecutor``, the reference executor (the
  fallback if the experimental one misbehaves).

Both run the node's callbacks one at a time on the main thread (the hot paths reuse
their output messages on that assumption); the worker threads of ``~/fit`` and
``~/train`` hand their result back to that thread (``executor.create_task``).
``MultiThreadedExecutor`` is not offered: it lost 73 % of a 1 kHz stream here
(``docs/ros-env.md``). The EventsExecutor is spun from the main thread only (spun
from a background thread it froze a process beyond signals).

Why ``events`` is the default (measured on the shared 2-core machine, each pair in one
sitting; absolute figures vary with the other work there): a 1 kHz timer publishing a
JointState cost 9-13 % of a core with the EventsExecutor and 39 % with the
SingleThreadedExecutor, whose time goes to its Python wait-set bookkeeping
(``_wait_for_ready_callbacks``, ``Waitable.__add__``, ``contextlib``); ``sim_driver``
alone at 1 kHz published 957 Hz at 22 % of a core against 772 Hz at 48 % (load 5.6);
the full loop of ``bench/bench_loop.py --seconds 20`` delivered 502 against 279
joint_command / s, p99 stamp-to-command latency 7.8 against 11.7 ms (load 8-9.6).

Two limits of the PyPI rclpy 7.1.6 EventsExecutor shape this module and the nodes:
``spin()`` busy-loops in C++ without running any callback (a 100 Hz timer never
fired, a full core used, SIGINT ignored), so both executors are driven by the same
``spin_once`` loop (:func:`spin`); and it supports neither guard conditions nor
coroutine service callbacks, so ``~/fit`` and ``~/train`` answer through
:mod:`latent_control.nodes.deferred`. It handles SIGINT and SIGTERM itself (the
context is shut down, the loop ends, the exit code is 0). The node tests pass with
either executor (their node processes run under ``LATENT_CONTROL_EXECUTOR``; the
in-process ones under the harness's SingleThreadedExecutor), and
``test/test_runner.py`` runs node processes (services, deferred services with worker
threads, parameters, timers, ``/diagnostics``, SIGINT/SIGTERM exit 0) and a deferred
service in-process with both.
"""

import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

EXECUTOR_VARIABLE = 'LATENT_CONTROL_EXECUTOR'
EXECUTORS = ('events', 'single')
DEFAULT_EXECUTOR = 'events'
SPIN_TIMEOUT = 0.1


def executor_name(environ=None):
    """
    Return the executor selected by ``LATENT_CONTROL_EXECUTOR`` (default ``events``).

    Parameters
    ----------
    environ : mapping or None
        The environment to read (default ``os.environ``).

    Returns
    -------
    str
        One of :data:`EXECUTORS`.

    Raises
    ------
    ValueError
        If the variable names no known executor.

    """
    env = os.environ if environ is None else environ
    name = env.get(EXECUTOR_VARIABLE, '').strip().lower() or DEFAULT_EXECUTOR
    if name not in EXECUTORS:
        raise ValueError(f'{EXECUTOR_VARIABLE} must be one of {list(EXECUTORS)}, '
                         f'got {name!r}')
    return name


def make_executor(name=None, context=None):
    """
    Create the executor ``name`` (default: :func:`executor_name`).

    Parameters
    ----------
    name : str or None
        ``'events'`` or ``'single'``.
    context : rclpy.context.Context or None
        The context (default: rclpy's global one).

    Returns
    -------
    rclpy.executors.Executor

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`EXECUTORS`.

    """
    name = executor_name() if name is None else name
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'name must be one of {list(EXECUTORS)}, got {name!r}')


def spin(executor, context, timeout=SPIN_TIMEOUT):
    """
    Spin ``executor`` in this thread until ``context`` shuts down.

    ``EventsExecutor.spin()`` of the PyPI rclpy 7.1.6 never runs a callback (see the
    module docstring) while its ``spin_once`` works, so both executors are driven by
    this loop. The timeout only bounds how late a shutdown is noticed.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Executor with the node(s) added.
    context : rclpy.context.Context
        Context whose shutdown ends the loop.
    timeout : float
        Seconds each ``spin_once`` waits for work.

    """
    while context.ok():
        try:
            executor.spin_once(timeout_sec=timeout)
        except Exception:  # noqa: B902 - only a shutdown race may end the loop
            # a signal can shut the context down between ok() and the executor's wait
            # (measured: 1 in 8 SIGTERMs gave RCLError 'context is not valid', exit 1)
            if context.ok():
                raise
            break


def run_node(node_class, args=None):
    """
    Run one node until SIGINT/SIGTERM or an external shutdown.

    Parameters
    ----------
    node_class : callable
        Called with no arguments after ``rclpy.init``; returns the node.
    args : list of str or None
        Command line (defaults to ``sys.argv``); ``--ros-args ...`` is honoured.

    Returns
    -------
    int
        Process exit code (0 on a clean shutdown, 1 if the node failed to start or
        ``LATENT_CONTROL_EXECUTOR`` is invalid).

    """
    return run_nodes([node_class], args)


def run_nodes(node_classes, args=None):
    """
    Run several nodes in this process on one executor (see :func:`run_node`).

    Parameters
    ----------
    node_classes : sequence of callable
        Each called with no arguments after ``rclpy.init``; returns a node.
    args : list of str or None
        Command line (defaults to ``sys.argv``); ``--ros-args ...`` is honoured (a
        parameters file keyed by node name gives each node its own values).

    Returns
    -------
    int
        Process exit code, as :func:`run_node`.

    """
    label = '+'.join(getattr(c, '__name__', 'node') for c in node_classes)
    try:
        name = executor_name()
    except ValueError as exc:
        print(f'[{label}] {exc}', file=sys.stderr)
        return 1
    rclpy.init(args=sys.argv if args is None else args)
    nodes = []
    executor = None
    code = 0
    try:
        for node_class in node_classes:
            nodes.append(node_class())
        executor = make_executor(name)
        for node in nodes:
            executor.add_node(node)
        spin(executor, nodes[0].context)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: B902 - report any start-up failure, then exit 1
        if executor is None:
            print(f'[{label}] failed to start: {exc}', file=sys.stderr)
            code = 1
        else:
            raise
    finally:
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return code
