"""
Benchmark the 1 kHz control loop: sim_driver -> model -> policy -> model -> sim_driver.

Real processes from the console scripts, in one leased ROS domain:

- ``sim_driver`` (robot ``lwr``) publishes ``joint_states`` at ``--rate`` Hz (1,000)
  and tracks ``joint_command``;
- ``model`` encodes every ``joint_states`` to ``latent_state`` (``gp`` encoder) and
  decodes every ``latent_command`` to ``joint_command`` (variance gate);
- ``policy`` (DMP mode) publishes ``latent_command`` at ``--rate`` Hz, copying the
  stamp of the latest ``latent_state``.

The stamp of a ``joint_states`` message travels through every hop, so a probe node
subscribed to ``joint_command`` only measures the stamp-to-command latency (receipt
time minus stamp, same clock) and the achieved command rate; a second process counts
``joint_states`` (the driver's achieved rate) and ``latent_command``, so that neither
probe's own executor limits what it measures. Measured over ``--seconds`` (60)
after a 2 s warm-up: rates, latency p50 / p99 / max, CPU share of each process.
The model is a GPLVM (``--model full``: 120 ``lwr_alpha`` postures in 6 sequences)
or the sparse model (``--model sparse``: 1,008 postures, 100 inducing points).

``--profile`` runs the model and policy processes under cProfile and prints their
top functions; ``--handlers N`` (default 3,000) first times the model node's two
callbacks in-process (no DDS, no executor) and profiles them; ``--json PATH``
writes the figures.
"""

import argparse
import json
import os
from pathlib import Path
import pstats
import subprocess
import sys
import tempfile
import threading
import time

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import numpy as np  # noqa: E402
from ros_bench import client, cpu_seconds, Graph, percentiles, save_model, \
    stamp_ns, start_policy  # noqa: E402


def fit_model(path, kind):
    """Fit and save the loop's model with its joint names; return the demonstrations."""
    from latent_control.demonstrations import make_demonstrations
    from latent_control.gplvm import GPLVM
    from latent_control.sparse_gplvm import SparseGPLVM
    if kind == 'full':
        demos = make_demonstrations('lwr_alpha', n=6)
        model = GPLVM(2, seed=0).fit(demos.Y, sequences=demos.sequences, max_iter=200)
    else:
        demos = make_demonstrations('lwr_alpha', samples=28)
        model = SparseGPLVM(2, n_inducing=100, seed=0).fit(
            demos.Y, sequences=demos.sequences, max_iter=300)
    return save_model(model, path, demos)


def count_topics(domain_id, seconds, delay):
    """
    Count joint_states and latent_command messages in this (child) process.

    Runs as ``bench_loop.py --count DOMAIN SECONDS DELAY`` so that the latency probe in
    the parent handles joint_command alone; prints the rates as JSON.
    """
    from latent_control.nodes.messages import COMMAND_QOS, JOINT_STATES_QOS
    from sensor_msgs.msg import JointState
    probe = client(domain_id, 'bench_loop_counter')
    counts = {'joint_states': 0, 'latent_command': 0}

    def counter(topic):
        def on_msg(_msg):
            counts[topic] += 1
        return on_msg
    probe.node.create_subscription(JointState, 'joint_states', counter('joint_states'),
                                   JOINT_STATES_QOS)
    probe.node.create_subscription(JointState, 'latent_command', counter('latent_command'),
                                   COMMAND_QOS)
    time.sleep(delay)
    start = dict(counts)
    t0 = time.monotonic()
    time.sleep(seconds)
    elapsed = time.monotonic() - t0
    rates = {f'{k}_rate_hz': round((counts[k] - start[k]) / elapsed, 1) for k in counts}
    probe.shutdown()
    print(json.dumps(rates))


def run_loop(work, rate, seconds, kind, profile_dir=None):
    """Run the loop once and return its figures."""
    from latent_control.nodes.messages import COMMAND_QOS
    from sensor_msgs.msg import JointState
    model_path = work / f'loop_{kind}.npz'
    demos = fit_model(model_path, kind)
    graph = Graph(work, profile_dir)
    probe = None
    try:
        q0 = demos.Y[0]
        graph.start('sim_driver', {'robot': 'lwr', 'rate': float(rate),
                                   'initial_positions': q0.tolist(), 'time_constant': 0.02,
                                   'command_timeout': 1.0, 'end_effector_decimation': 50})
        graph.start('model', {'model_path': str(model_path), 'encoder': 'gp',
                              'joint_states_depth': int(os.environ.get(
                                  'BENCH_JOINT_STATES_DEPTH', '1')),
                              'dataset_path': str(work / 'none.npz'), 'max_variance': 10.0},
                    profile=True)
        graph.start('policy', {'model_path': str(model_path), 'mode': 'dmp',
                               'trigger': os.environ.get('BENCH_POLICY_TRIGGER',
                                                         'latent_state'),
                               'rate': float(rate), 'duration': 4.0,
                               'tau': 4.0 / max(seconds + 4.0, 1.0), 'goal_tolerance': 0.0,
                               'timeout': float(seconds) + 30.0, 'max_variance': 10.0},
                    profile=True)
        probe = client(graph.lease.domain_id, 'bench_loop_probe')
        lock = threading.Lock()
        lat, cmd_t = [], []

        def on_command(msg):
            now = probe.node.get_clock().now().nanoseconds
            stamp = stamp_ns(msg)
            with lock:
                lat.append((now - stamp) * 1e-9)
                cmd_t.append(time.monotonic())

        probe.node.create_subscription(JointState, 'joint_command', on_command, COMMAND_QOS)
        start_policy(probe, timeout=60.0)
        counter = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--count', str(graph.lease.domain_id),
             str(seconds), '2.0'], stdout=subprocess.PIPE, text=True, env=graph.env)
        time.sleep(2.0)
        with lock:
            for buf in (lat, cmd_t):
                buf.clear()
        cpu0 = {name: cpu_seconds(p.pid) for name, p in graph.procs.items()}
        t0 = time.monotonic()
        time.sleep(seconds)
        elapsed = time.monotonic() - t0
        cpu = {name: round((cpu_seconds(p.pid) - cpu0[name]) / elapsed, 3)
               for name, p in graph.procs.items()}
        with lock:
            lat_copy, n_cmd = list(lat), len(cmd_t)
            gaps = np.diff(np.asarray(cmd_t)) if len(cmd_t) > 1 else np.zeros(1)
        try:
            counted = json.loads(counter.communicate(timeout=30)[0].strip().splitlines()[-1])
        except (subprocess.TimeoutExpired, IndexError, ValueError):
            counter.kill()
            counted = {'joint_states_rate_hz': None, 'latent_command_rate_hz': None}
        probe.call_trigger('/policy/stop')
        lat_ms = np.asarray(lat_copy) * 1e3 if lat_copy else np.zeros(1)
        return {'model': kind, 'target_rate_hz': rate, 'duration_s': round(elapsed, 1),
                'joint_states_rate_hz': counted['joint_states_rate_hz'],
                'latent_command_rate_hz': counted['latent_command_rate_hz'],
                'joint_command_rate_hz': round(n_cmd / elapsed, 1),
                'stamp_to_command_latency': percentiles(lat_copy),
                'fraction_latency_over_3ms': round(float(np.mean(lat_ms > 3.0)), 5),
                'max_command_gap_ms': round(1e3 * float(gaps.max()), 2),
                'cpu_share': cpu, 'load_average': os.getloadavg()[0]}
    finally:
        if probe is not None:
            probe.shutdown()
        graph.stop()


def profile_handlers(work, kind, n_calls):
    """
    Time and profile the model node's two hot-path callbacks in-process.

    A ModelNode in a private context serves the loop's model; ``_on_joint_states``
    (extract -> ``encode(q, 'gp')`` -> JointState -> publish) and
    ``_on_latent_command`` (extract -> ``decode`` -> variance gate -> JointState ->
    publish) are called ``n_calls`` times with prepared messages (no executor, no
    subscribers), then again under cProfile. Also times the bare library calls.
    """
    import cProfile
    import rclpy
    from latent_control.gplvm import load_model
    from latent_control.nodes.model import ModelNode
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    model_path = work / f'handlers_{kind}.npz'
    demos = fit_model(model_path, kind)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=231)
    try:
        node = ModelNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(model_path)),
            Parameter('dataset_path', value=str(work / 'none.npz')),
            Parameter('max_variance', value=10.0)])
        js = JointState()
        js.name = list(demos.joint_names)
        js.position = (demos.Y[3] + 1e-3).tolist()
        z = load_model(str(model_path)).encode(demos.Y[3], 'gp')[0]
        lc = JointState()
        lc.name = [f'latent_{i}' for i in range(len(z))]
        lc.position = z.tolist()
        model = node.served.model
        res = {'model': kind, 'N': int(model.latent_.shape[0])}
        calls = {'on_joint_states': lambda: node._on_joint_states(js),
                 'on_latent_command': lambda: node._on_latent_command(lc),
                 'encode_gp': lambda: model.encode(demos.Y[3], 'gp'),
                 'decode': lambda: model.decode(z[None, :])}
        for name, fn in calls.items():
            fn()
            t0 = time.perf_counter()
            for _ in range(n_calls):
                fn()
            res[f'{name}_us'] = round(1e6 * (time.perf_counter() - t0) / n_calls, 1)
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(n_calls):
            node._on_joint_states(js)
            node._on_latent_command(lc)
        prof.disable()
        path = work / f'handlers_{kind}.prof'
        prof.dump_stats(str(path))
        res['profile'] = top_functions(path, 12)
        node.destroy_node()
        return res
    finally:
        context.try_shutdown()


def top_functions(path, n=15):
    """Return the top ``n`` functions of a cProfile file by internal time."""
    stats = pstats.Stats(str(path))
    rows = []
    for (file, line, func), (cc, nc, tt, ct, _) in stats.stats.items():
        rows.append({'function': f'{Path(file).name}:{line}({func})', 'calls': nc,
                     'tottime_s': round(tt, 3), 'cumtime_s': round(ct, 3)})
    rows.sort(key=lambda r: -r['tottime_s'])
    return rows[:n]


def main(argv=None):
    """Run the loop benchmark, print a summary, optionally write JSON."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '--count':
        count_topics(int(argv[1]), float(argv[2]), float(argv[3]))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--rate', type=float, default=1000.0, help='loop rate, Hz')
    parser.add_argument('--seconds', type=float, default=60.0, help='measured duration, s')
    parser.add_argument('--model', default='full', choices=('full', 'sparse', 'both'))
    parser.add_argument('--profile', action='store_true',
                        help='run model and policy under cProfile and print hot spots')
    parser.add_argument('--handlers', type=int, default=3000,
                        help='in-process calls of each model-node callback (0: skip)')
    parser.add_argument('--no-loop', action='store_true', help='only the handler profile')
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    kinds = ('full', 'sparse') if args.model == 'both' else (args.model,)
    out = {'runs': [], 'handlers': []}
    with tempfile.TemporaryDirectory(prefix='bench_loop_') as tmp:
        work = Path(tmp)
        for kind in kinds if args.handlers > 0 else ():
            h = profile_handlers(work, kind, args.handlers)
            out['handlers'].append(h)
            print(f'{kind} model (N = {h["N"]}) in-process: _on_joint_states '
                  f'{h["on_joint_states_us"]} us (encode gp {h["encode_gp_us"]} us), '
                  f'_on_latent_command {h["on_latent_command_us"]} us (decode '
                  f'{h["decode_us"]} us)', flush=True)
            for row in h['profile'][:8]:
                print(f'    {row["tottime_s"]:8.3f} s {row["calls"]:8d}  {row["function"]}')
        for kind in kinds if not args.no_loop else ():
            prof = None
            if args.profile:
                prof = work / f'prof_{kind}'
                prof.mkdir()
            r = run_loop(work, args.rate, args.seconds, kind, prof)
            lat = r['stamp_to_command_latency']
            print(f'{kind}: target {r["target_rate_hz"]:.0f} Hz for {r["duration_s"]} s; '
                  f'joint_states {r["joint_states_rate_hz"]} Hz, latent_command '
                  f'{r["latent_command_rate_hz"]} Hz, joint_command '
                  f'{r["joint_command_rate_hz"]} Hz; stamp-to-command latency p50 '
                  f'{lat["p50_ms"]} ms, p99 {lat["p99_ms"]} ms, max {lat["max_ms"]} ms '
                  f'({100 * r["fraction_latency_over_3ms"]:.2f} % > 3 ms); largest command '
                  f'gap {r["max_command_gap_ms"]} ms; CPU share {r["cpu_share"]}; load '
                  f'{r["load_average"]:.1f}', flush=True)
            if prof is not None:
                r['profile'] = {}
                for exe in ('model', 'policy'):
                    path = prof / f'{exe}.prof'
                    if path.exists():
                        r['profile'][exe] = top_functions(path)
                        print(f'  {exe} hot spots (tottime s, calls):')
                        for row in r['profile'][exe][:10]:
                            print(f'    {row["tottime_s"]:8.3f} {row["calls"]:9d}  '
                                  f'{row["function"]}')
            out['runs'].append(r)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
