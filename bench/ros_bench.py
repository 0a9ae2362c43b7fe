"""Shared helpers of the ROS benchmarks (bench_nodes.py, bench_loop.py): processes, figures."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

import numpy as np


PROFILE_MAIN = """
import cProfile, runpy, sys, time
out, script = sys.argv[1], sys.argv[2]
sys.argv = sys.argv[2:]
profiler = cProfile.Profile(time.thread_time)
profiler.enable()
try:
    runpy.run_path(script, run_name='__main__')
finally:
    profiler.disable()
    profiler.dump_stats(out)
"""


def cpu_seconds(pid):
    """Return user + system CPU seconds of a process."""
    with open(f'/proc/{pid}/stat') as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main_thread_share(pid):
    """
    Return (main-thread CPU s, other threads' CPU s) of a process.

    The main thread runs the executor and every Python callback; the others are the
    middleware's (Fast DDS receive, event and timer threads). Threads that ended are
    counted in neither.
    """
    main = other = 0.0
    tick = os.sysconf('SC_CLK_TCK')
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as handle:
                fields = handle.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        seconds = (int(fields[11]) + int(fields[12])) / tick
        if int(tid) == pid:
            main += seconds
        else:
            other += seconds
    return main, other


def rss_kb(pid):
    """Return the resident set size of a process (kB)."""
    with open(f'/proc/{pid}/status') as handle:
        for line in handle:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


def percentiles(values):
    """Return p50 / p99 / max (ms) and the count of latencies given in seconds."""
    if not values:
        return {'p50_ms': None, 'p99_ms': None, 'max_ms': None, 'n': 0}
    a = np.asarray(values) * 1e3
    return {'p50_ms': round(float(np.percentile(a, 50)), 3),
            'p99_ms': round(float(np.percentile(a, 99)), 3),
            'max_ms': round(float(a.max()), 3), 'n': int(a.size)}


def stamp_ns(msg):
    """Return ``msg.header.stamp`` in nanoseconds."""
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


class Graph:
    """
    Node processes from console scripts in one leased ROS domain, stopped at exit.

    Parameters
    ----------
    workdir : path
        Directory of the processes' log files.
    profile_dir : path, optional
        Where :meth:`start` with ``profile=True`` writes ``<exe>.prof``.

    """

    def __init__(self, workdir, profile_dir=None):
        from latent_control.demo import child_environment
        from latent_control.ros_domains import acquire_domain_id
        self.lease = acquire_domain_id()
        self.env = child_environment(self.lease.domain_id)
        for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                    'FASTRTPS_DEFAULT_PROFILES_FILE'):
            if key in self.env:
                os.environ[key] = self.env[key]
        self.workdir = Path(workdir)
        self.profile_dir = profile_dir
        self.procs = {}

    def start(self, exe, params, profile=False):
        """Start ``exe`` with ROS parameters (optionally under cProfile)."""
        path = str(Path(sys.executable).parent / exe)
        args = [path]
        if profile and self.profile_dir is not None:
            # CPU time of the main thread (where the executor runs the callbacks), not
            # wall time: idle waits and preemption by other processes do not count
            args = [sys.executable, '-c', PROFILE_MAIN,
                    str(Path(self.profile_dir) / f'{exe}.prof'), path]
        args.append('--ros-args')
        for key, value in params.items():
            args += ['-p', f'{key}:={json.dumps(value)}']
        log = open(self.workdir / f'{exe}.log', 'wb')
        proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.procs[exe] = proc
        return proc

    def start_command(self, name, args):
        """Start ``args`` (a full command line) as the process ``name``."""
        log = open(self.workdir / f'{name}.log', 'wb')
        proc = subprocess.Popen(list(args), stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.procs[name] = proc
        return proc

    def stop(self):
        """SIGINT every process (SIGKILL after 10 s) and release the domain."""
        for proc in self.procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        self.procs.clear()
        self.lease.release()


def save_model(model, path, demos):
    """Build the model's ``gp`` encoder and save it with its joint names as metadata."""
    model.encoder('gp')
    model.save(str(path), metadata={'joint_names': list(demos.joint_names)})
    return demos


def start_policy(probe, timeout=30.0):
    """
    Wait until ``latent_state`` flows, then call ``/policy/start`` until it succeeds.

    Parameters
    ----------
    probe : latent_control.nodes.background.BackgroundNode
        The bench's node.
    timeout : float
        Seconds for each of the two waits.

    """
    import time
    from latent_control.waiting import wait_until
    from sensor_msgs.msg import JointState
    seen = []
    sub = probe.node.create_subscription(JointState, 'latent_state',
                                         lambda _m: seen.append(1), 10)
    wait_until(lambda: len(seen) > 10, timeout, 'latent_state from the model')
    probe.node.destroy_subscription(sub)
    ok, message, deadline = False, '', time.monotonic() + timeout
    while not ok and time.monotonic() < deadline:
        ok, message = probe.call_trigger('/policy/start')
        if not ok:
            time.sleep(0.2)
    if not ok:
        raise RuntimeError(f'policy/start failed: {message}')


def client(domain_id, name):
    """Return a :class:`latent_control.nodes.background.BackgroundNode` in the domain."""
    from latent_control.nodes.background import BackgroundNode
    return BackgroundNode(name, domain_id)
