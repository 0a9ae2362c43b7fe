"""
Benchmark the online nodes as real processes.

1. Encoding load: ``joint_states`` (4 joints of ``bimanual_arms``) published at
   ``--rate`` Hz (500) for ``--duration`` s (60) into a ``model`` process serving a
   123-posture GPLVM; measured at the receiver: ``latent_state`` rate, lost
   messages, latency from the ``joint_states`` stamp to ``latent_state`` receipt
   (p50 / p99 / max), the model process's CPU share and its resident memory
   growth (after a 2 s warm-up).
2. Closed loop: ``sim_driver`` (real one when installed, else an in-bench stand-in
   with the same topics) publishing ``joint_states`` at ``--loop-rate`` Hz (200) ->
   ``model`` (encode) -> ``policy`` (DMP at ``--loop-rate`` Hz in the latent space of
   an LWR sequence model) -> ``model`` (decode, variance gate) -> driver
   ``joint_command``, for ``--loop-seconds`` s; measured: ``joint_command`` rate at
   the driver, the policy's own loop rate, and the latency from the
   ``joint_states`` stamp (carried through every hop) to ``joint_command`` receipt.

Prints a table; ``--json PATH`` writes the figures.
"""

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import threading
import time

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

from latent_control.waiting import wait_until  # noqa: E402
import numpy as np  # noqa: E402
from ros_bench import client as make_client, cpu_seconds, Graph, percentiles, rss_kb, \
    save_model, stamp_ns, start_policy  # noqa: E402


def _fit_model(path, task):
    from latent_control.demonstrations import make_demonstrations
    from latent_control.gplvm import GPLVM
    if task == 'bimanual_arms':
        demos = make_demonstrations('bimanual_arms')
        model = GPLVM(2, seed=0).fit(demos.Y, max_iter=200)
    else:
        demos = make_demonstrations('lwr_position', n=4)
        model = GPLVM(2, init='random', seed=0, template_prior=True).fit(
            demos.Y, sequences=demos.sequences, max_iter=200)
    return save_model(model, path, demos)


def bench_encoding(work, rate, duration):
    """Part 1: joint_states at ``rate`` Hz through the model node."""
    from latent_control.nodes.messages import JOINT_STATES_QOS
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    model_path = work / 'encode_model.npz'
    demos = _fit_model(model_path, 'bimanual_arms')
    graph = Graph(work)
    client = None
    try:
        proc = graph.start('model', {'model_path': str(model_path),
                                     'dataset_path': str(work / 'none.npz')})
        client = make_client(graph.lease.domain_id, 'bench_nodes')
        latencies = []
        received = []
        lock = threading.Lock()

        def on_latent(msg):
            now = client.now_ns()
            stamp = stamp_ns(msg)
            with lock:
                latencies.append((now - stamp) * 1e-9)
                received.append(stamp)

        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        client.node.create_subscription(JointState, 'latent_state', on_latent, qos)
        pub = client.node.create_publisher(JointState, 'joint_states', JOINT_STATES_QOS)
        wait_until(lambda: pub.get_subscription_count() >= 1, 30, 'the model subscription')
        names = demos.joint_names
        Y = demos.Y
        msg = JointState()
        msg.name = names

        def publish(k):
            msg.position = Y[k % len(Y)].tolist()
            msg.header.stamp = client.node.get_clock().now().to_msg()
            pub.publish(msg)

        # warm-up until latent_state flows
        k = 0
        while not received:
            publish(k)
            k += 1
            time.sleep(0.01)
            if k > 3000:
                raise RuntimeError('no latent_state during warm-up')
        t_warm = time.monotonic() + 2.0
        while time.monotonic() < t_warm:
            publish(k)
            k += 1
            time.sleep(1.0 / rate)
        with lock:
            latencies.clear()
            received.clear()
        rss0 = rss_kb(proc.pid)
        cpu0 = cpu_seconds(proc.pid)
        period = 1.0 / rate
        sent = 0
        t0 = time.perf_counter()
        next_t = t0
        while True:
            now = time.perf_counter()
            if now - t0 >= duration:
                break
            if now < next_t:
                time.sleep(max(0.0, next_t - now - 0.0002))
                continue
            publish(k)
            k += 1
            sent += 1
            next_t += period
        elapsed = time.perf_counter() - t0
        time.sleep(0.5)
        cpu = cpu_seconds(proc.pid) - cpu0
        rss1 = rss_kb(proc.pid)
        with lock:
            got = len(received)
            lat = list(latencies)
        return {'sent': sent, 'received': got, 'lost': sent - got,
                'publish_rate_hz': round(sent / elapsed, 1),
                'latent_state_rate_hz': round(got / elapsed, 1),
                'latency': percentiles(lat), 'model_cpu_share': round(cpu / elapsed, 3),
                'rss_start_mb': round(rss0 / 1024, 1), 'rss_end_mb': round(rss1 / 1024, 1),
                'rss_growth_pct': round(100.0 * (rss1 - rss0) / max(rss0, 1), 2),
                'duration_s': round(elapsed, 1)}
    finally:
        if client is not None:
            client.shutdown()
        graph.stop()


class _StandInDriver:
    """Publish joint_states at a rate, tracking joint_command first-order (tau 20 ms)."""

    def __init__(self, client, names, q0, rate):
        from latent_control.nodes.messages import COMMAND_QOS, JOINT_STATES_QOS
        from sensor_msgs.msg import JointState
        self.client = client
        self.names = list(names)
        self.q = np.array(q0, dtype=float)
        self.target = self.q.copy()
        self.rate = rate
        self.pub = client.node.create_publisher(JointState, 'joint_states', JOINT_STATES_QOS)
        client.node.create_subscription(JointState, 'joint_command', self._on, COMMAND_QOS)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on(self, msg):
        index = {n: i for i, n in enumerate(msg.name)}
        self.target = np.array([msg.position[index[n]] for n in self.names])

    def _run(self):
        from sensor_msgs.msg import JointState
        period = 1.0 / self.rate
        alpha = 1.0 - np.exp(-period / 0.02)
        next_t = time.perf_counter()
        msg = JointState()
        msg.name = self.names
        while not self._stop.is_set():
            self.q += alpha * (self.target - self.q)
            msg.position = self.q.tolist()
            msg.header.stamp = self.client.node.get_clock().now().to_msg()
            self.pub.publish(msg)
            next_t += period
            time.sleep(max(0.0, next_t - time.perf_counter()))

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)


def bench_loop(work, rate, seconds):
    """Part 2: driver -> model -> policy -> model -> driver at ``rate`` Hz."""
    from sensor_msgs.msg import JointState
    model_path = work / 'loop_model.npz'
    demos = _fit_model(model_path, 'lwr')
    graph = Graph(work)
    client = None
    driver = None
    try:
        real_driver = (Path(sys.executable).parent / 'sim_driver').exists()
        if real_driver:
            try:
                import latent_control.nodes.sim_driver  # noqa: F401
            except ImportError:
                real_driver = False
        q0 = demos.Y[0]
        if real_driver:
            graph.start('sim_driver', {'robot': 'lwr', 'rate': float(rate),
                                       'initial_positions': q0.tolist(),
                                       'time_constant': 0.02, 'command_timeout': 1.0})
        graph.start('model', {'model_path': str(model_path), 'joint_states_depth': 1,
                              'dataset_path': str(work / 'none.npz'), 'max_variance': 10.0})
        graph.start('policy', {'model_path': str(model_path), 'mode': 'dmp',
                               'trigger': os.environ.get('BENCH_POLICY_TRIGGER',
                                                         'latent_state'),
                               'rate': float(rate), 'duration': 4.0,
                               'tau': 4.0 / max(seconds, 1.0), 'goal_tolerance': 0.0,
                               'timeout': float(seconds) + 5.0, 'max_variance': 10.0})
        client = make_client(graph.lease.domain_id, 'bench_nodes')
        if not real_driver:
            driver = _StandInDriver(client, demos.joint_names, q0, rate)
        lat = []
        stamps = []
        lock = threading.Lock()

        def on_command(msg):
            now = client.now_ns()
            stamp = stamp_ns(msg)
            with lock:
                lat.append((now - stamp) * 1e-9)
                stamps.append(time.monotonic())

        client.node.create_subscription(JointState, 'joint_command', on_command, 100)
        start_policy(client)
        time.sleep(1.0)
        with lock:
            lat.clear()
            stamps.clear()
        t0 = time.monotonic()
        time.sleep(max(1.0, seconds - 1.0))
        elapsed = time.monotonic() - t0
        with lock:
            n = len(stamps)
            lat_copy = list(lat)
        client.call_trigger('/policy/stop')
        return {'driver': 'sim_driver' if real_driver else 'in-bench stand-in',
                'target_rate_hz': rate, 'joint_command_rate_hz': round(n / elapsed, 1),
                'stamp_to_command_latency': percentiles(lat_copy),
                'duration_s': round(elapsed, 1)}
    finally:
        if driver is not None:
            driver.stop()
        if client is not None:
            client.shutdown()
        graph.stop()


def main(argv=None):
    """Run both parts, print a table, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--loop-rate', type=float, default=200.0)
    parser.add_argument('--loop-seconds', type=float, default=20.0)
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='bench_nodes_') as tmp:
        work = Path(tmp)
        enc = bench_encoding(work, args.rate, args.duration)
        print(f'encoding: {enc["sent"]} joint_states at {enc["publish_rate_hz"]} Hz for '
              f'{enc["duration_s"]} s -> {enc["received"]} latent_state '
              f'({enc["latent_state_rate_hz"]} Hz, {enc["lost"]} lost); latency p50 '
              f'{enc["latency"]["p50_ms"]} ms, p99 {enc["latency"]["p99_ms"]} ms, max '
              f'{enc["latency"]["max_ms"]} ms; model CPU {100 * enc["model_cpu_share"]:.0f} %'
              f' of a core; RSS {enc["rss_start_mb"]} -> {enc["rss_end_mb"]} MB '
              f'({enc["rss_growth_pct"]:+.1f} %)', flush=True)
        loop = bench_loop(work, args.loop_rate, args.loop_seconds)
        print(f'closed loop ({loop["driver"]}): target {loop["target_rate_hz"]} Hz, '
              f'joint_command at {loop["joint_command_rate_hz"]} Hz over '
              f'{loop["duration_s"]} s; joint_states stamp -> joint_command latency p50 '
              f'{loop["stamp_to_command_latency"]["p50_ms"]} ms, p99 '
              f'{loop["stamp_to_command_latency"]["p99_ms"]} ms', flush=True)
    result = {'encoding': enc, 'closed_loop': loop}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
