"""
A launch-free harness for tests that drive real ROS 2 nodes.

Two ways to run a node under test, both inside the test's own ROS domain:

* in-process: :class:`RosTestContext` owns a private ``rclpy.Context`` and one
  ``SingleThreadedExecutor`` spun in a daemon thread; tests add their own node objects
  (built with ``context=ctx.context``) and use the helper node to publish, subscribe
  and call services with timeouts;
* as a subprocess: :class:`LaunchedNode` starts ``<venv>/bin/<executable> --ros-args
  ...`` through its console script, logs to a file, and is stopped with SIGINT, then
  SIGKILL, at teardown.

Nothing here sleeps blindly: every wait polls a condition until a timeout and fails
with a message that says what did not happen.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from latent_control.waiting import wait_until
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
import yaml

REPO_ROOT = Path(__file__).resolve().parent.parent
FAST_DISCOVERY_PROFILE = REPO_ROOT / 'config' / 'fastdds_fast_discovery.xml'

# Best effort matches both best-effort and reliable publishers, so it is the default
# for subscriptions made by tests; pass a reliable QoS to assert that nothing is lost.
DEFAULT_SUB_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)


class Collector:
    """Messages of one topic, appended as they arrive (thread-safe list access)."""

    def __init__(self, ctx, topic, msg_type, qos):
        self._ctx = ctx
        self.topic = topic
        self.messages = []
        self.receipt_times = []
        self._lock = threading.Lock()
        self.subscription = ctx.helper.create_subscription(
            msg_type, topic, self._on_message, qos or DEFAULT_SUB_QOS)

    def _on_message(self, msg):
        with self._lock:
            self.messages.append(msg)
            self.receipt_times.append(time.monotonic())

    def __len__(self):
        with self._lock:
            return len(self.messages)

    def snapshot(self):
        """Return a copy of the messages received so far."""
        with self._lock:
            return list(self.messages)

    def wait_for(self, count=1, timeout=10.0, predicate=None):
        """
        Wait until ``count`` messages (satisfying ``predicate``, if given) have arrived.

        Returns
        -------
        list
            The matching messages received so far.

        """
        def matching():
            msgs = self.snapshot()
            if predicate is not None:
                msgs = [m for m in msgs if predicate(m)]
            return msgs if len(msgs) >= count else None
        return wait_until(matching, timeout, f'{count} message(s) on {self.topic!r}')

    def clear(self):
        """Forget the messages received so far."""
        with self._lock:
            self.messages.clear()
            self.receipt_times.clear()

    def close(self):
        """Destroy the subscription."""
        if self.subscription is not None:
            self._ctx.helper.destroy_subscription(self.subscription)
            self.subscription = None


class RosTestContext:
    """
    A private rclpy context with a background-spun executor and a helper node.

    Parameters
    ----------
    domain_id : int
        The ROS domain of this test.

    """

    def __init__(self, domain_id):
        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._nodes = []
        self._collectors = []
        self._stop = threading.Event()
        self.helper = self.node('test_harness')
        self._thread = threading.Thread(target=self._spin, name='ros-test-spin', daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: B902 - a shutdown race ends the loop, nothing else
                if self._stop.is_set() or not self.context.ok():
                    break
                raise

    def node(self, name, **kwargs):
        """Create a plain rclpy Node in this context, spun by the executor."""
        return self.add_node(Node(name, context=self.context, **kwargs))

    def add_node(self, node):
        """Spin ``node`` (built with ``context=self.context``) and destroy it at teardown."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def publisher(self, topic, msg_type, qos=10):
        """Create a publisher on the helper node."""
        return self.helper.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher, count=1, timeout=10.0):
        """Wait until ``publisher`` is matched by ``count`` subscriptions."""
        wait_until(lambda: publisher.get_subscription_count() >= count, timeout,
                   f'{count} subscriber(s) on {publisher.topic_name!r}')

    def wait_for_publishers(self, topic, count=1, timeout=10.0):
        """Wait until ``count`` publishers of ``topic`` are known to the graph."""
        wait_until(lambda: self.helper.count_publishers(topic) >= count, timeout,
                   f'{count} publisher(s) on {topic!r}')

    def collect(self, topic, msg_type, qos=None):
        """Subscribe and return a :class:`Collector`, closed at teardown."""
        collector = Collector(self, topic, msg_type, qos)
        self._collectors.append(collector)
        return collector

    def wait_for_message(self, topic, msg_type, timeout=10.0, qos=None, predicate=None):
        """Return the first message on ``topic`` (satisfying ``predicate``) within ``timeout``."""
        collector = Collector(self, topic, msg_type, qos)
        try:
            return collector.wait_for(1, timeout, predicate)[0]
        finally:
            collector.close()

    def call(self, service, srv_type, request, timeout=10.0):
        """
        Call a service and return its response.

        Raises
        ------
        TimeoutError
            If the service does not appear, or does not answer, within ``timeout``.

        """
        client = self.helper.create_client(srv_type, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'service {service!r} not available after {timeout:.1f} s')
            done = threading.Event()
            future = client.call_async(request)
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(timeout):
                raise TimeoutError(f'service {service!r} did not answer within {timeout:.1f} s')
            return future.result()
        finally:
            self.helper.destroy_client(client)

    def call_trigger(self, service, timeout=10.0):
        """Call a ``std_srvs/Trigger`` service; return ``(success, message)``."""
        response = self.call(service, Trigger, Trigger.Request(), timeout)
        return response.success, response.message

    def shutdown(self):
        """Stop spinning, destroy every node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        for collector in self._collectors:
            try:
                collector.close()
            except Exception:  # noqa: B902 - teardown must go on
                pass
        self.executor.shutdown(timeout_sec=1.0)
        for node in reversed(self._nodes):
            try:
                node.destroy_node()
            except Exception:  # noqa: B902 - teardown must go on
                pass
        self.context.try_shutdown()


def executable_path(executable):
    """Return the console script of ``executable`` installed next to this interpreter."""
    path = Path(sys.executable).parent / executable
    if not path.exists():
        raise FileNotFoundError(f'console script {executable!r} not found at {path}')
    return path


def ros_args(params_file=None, params=None, remaps=None, name=None):
    """
    Build the ``--ros-args`` part of a command line.

    Parameters
    ----------
    params_file : path or None
        A ROS 2 parameters YAML file.
    params : dict or None
        ``name -> value``; values are written as YAML (strings quoted).
    remaps : dict or None
        ``from -> to``.
    name : str or None
        Node name (``-r __node:=name``).

    Returns
    -------
    list of str

    """
    args = ['--ros-args']
    if name:
        args += ['-r', f'__node:={name}']
    for src, dst in (remaps or {}).items():
        args += ['-r', f'{src}:={dst}']
    if params_file:
        args += ['--params-file', str(params_file)]
    for key, value in (params or {}).items():
        args += ['-p', f'{key}:={_yaml_value(value)}']
    return args


def _yaml_value(value):
    # Strings are always quoted: rcl's parser reads bare y/n/on/off as booleans.
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_value(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(float(value))
    return str(value)


def write_params_file(path, params, node='/**'):
    """
    Write a ROS 2 parameters YAML file.

    Parameters
    ----------
    path : path
        Where to write.
    params : dict
        ``name -> value`` for one node, or ``{node_name: {name: value}}`` when
        ``node`` is None.
    node : str or None
        The key the parameters go under (``/**`` matches every node).

    Returns
    -------
    pathlib.Path

    """
    path = Path(path)
    if node is None:
        content = {n: {'ros__parameters': p} for n, p in params.items()}
    else:
        content = {node: {'ros__parameters': params}}
    path.write_text(yaml.safe_dump(content, sort_keys=False))
    return path


class LaunchedNode:
    """
    One node started as a real process through its console script.

    Parameters
    ----------
    executable : str
        Console script name, e.g. ``'sim_driver'``.
    args : list of str
        Extra command-line arguments (usually from :func:`ros_args`).
    env : dict
        The child's environment (the test's, with its ROS domain).
    log_path : path
        File receiving the child's stdout and stderr.

    """

    def __init__(self, executable, args, env, log_path):
        self.executable = executable
        self.log_path = Path(log_path)
        self._log = open(self.log_path, 'wb')
        self.command = [str(executable_path(executable))] + list(args)
        self.proc = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env, start_new_session=True)

    @property
    def pid(self):
        """Process id of the child."""
        return self.proc.pid

    def alive(self):
        """Return True while the process runs."""
        return self.proc.poll() is None

    def output(self):
        """Return everything the process printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def wait_for_output(self, text, timeout=10.0):
        """Wait until ``text`` appears in the output; fail early if the process dies."""
        def seen():
            out = self.output()
            if text in out:
                return True
            if not self.alive():
                raise RuntimeError(f'{self.executable} exited with {self.proc.returncode} '
                                   f'before printing {text!r}:\n{out}')
            return False
        wait_until(seen, timeout, f'{text!r} in the output of {self.executable}')

    def kill(self):
        """SIGKILL the process group (simulates a crash)."""
        if self.alive():
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)
        self._log.close()

    def stop(self, timeout=10.0):
        """
        Stop with SIGINT, escalating to SIGKILL after ``timeout``.

        Returns
        -------
        int
            The exit code.

        """
        if self.alive():
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
            except ProcessLookupError:
                pass
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode
