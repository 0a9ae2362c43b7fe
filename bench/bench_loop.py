"""
Benchmark the 1 kHz control loop: sim_driver -> model -> policy -> model -> sim_driver.

Real processes from the console scripts, in one leased ROS domain:

- ``sim_driver`` (robot ``lwr``) publishes ``joint_states`` at ``--rate`` Hz (1,000)
  and tracks ``joint_command``;
- ``model`` encodes every ``joint_states`` to ``latent_state`` (``gp`` encoder) and
  decodes every ``latent_command`` to ``joint_command`` (variance gate);
- ``policy`` (DMP mode) publishes ``latent_command`` at ``--rate`` Hz, copying the
  stamp of the latest ``latent_state``.

The stamp of a ``joint_states`` message travels through every hop. The probe is one
lean process (``bench_loop.py --probe``, the EventsExecutor spun in its main thread)
subscribed to ``joint_command`` only: it records the stamp-to-command latency
(receipt time minus stamp, same clock) and the received command rate. The other
rates are the nodes' own counters, read from their ``~/status`` topics (1 Hz):
``joint_states`` published by the driver (``ticks``) and encoded by the model
(``encoded``), ``latent_command`` sent by the policy (``commands``), ``joint_command``
sent by the model (``decoded``) and received by the driver (``commands``). No other
process subscribes to the 1 kHz topics, so the measured load is the product's loop
plus one subscriber of ``joint_command`` (an earlier version ran a second counting
process on ``joint_states`` and ``latent_command``, and a probe executor in a
thread of the bench). Measured over ``--seconds`` (60) after a 2 s warm-up: rates,
latency p50 / p99 / max, CPU share of each process (probe included) and the load
average. ``LATENT_CONTROL_EXECUTOR`` (``events`` | ``single``) selects the nodes'
executor (see ``latent_control.nodes.runner``).
The model is a GPLVM (``--model full``: 120 ``lwr_alpha`` postures in 6 sequences)
or the sparse model (``--model sparse``: 1,008 postures, 100 inducing points).

``--compose`` runs model and policy as two nodes of one process
(``python -m latent_control.nodes.composed``): ``latent_state`` and
``latent_command`` then stay inside that process. ``--profile`` runs the driver,
model and policy processes under cProfile (main-thread CPU time) and prints their top
functions; ``--handlers N`` (default 3,000) first times
every hot-path callback in-process (CPU time per call, no executor, no subscriber:
the driver's tick and ``joint_command``, the model's ``joint_states`` and
``latent_command``, the policy's ``latent_state`` with its DMP step) and profiles the
model's two; ``--json PATH`` writes the figures.
"""

import argparse
import json
import os
from pathlib import Path
import pstats
import subprocess
import sys
import tempfile
import time

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import numpy as np  # noqa: E402
from ros_bench import client, cpu_seconds, Graph, main_thread_share, percentiles, \
    save_model, start_policy  # noqa: E402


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


STATUS_TOPICS = {'sim_driver': '/sim_driver/status', 'model': '/model/status',
                 'policy': '/policy/status'}


def probe_main(domain_id, seconds, warmup):
    """
    Measure ``joint_command`` at the receiver and the nodes' counters (child process).

    Runs as ``bench_loop.py --probe DOMAIN SECONDS WARMUP``: waits for the
    ``joint_command`` publisher, lets ``warmup`` seconds pass, prints ``measuring``,
    records for ``seconds`` and prints one JSON line: latencies (s), receipt gaps and
    the status counters seen (with receipt times) during the window.
    """
    import rclpy
    from latent_control.nodes.health import STATUS_QOS
    from latent_control.nodes.messages import COMMAND_QOS
    from latent_control.nodes.runner import make_executor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node('bench_loop_probe')
    clock = node.get_clock()
    capacity = int(seconds * 2000) + 10000
    receipt = np.zeros(capacity, dtype=np.int64)
    stamps = np.zeros(capacity, dtype=np.int64)
    state = {'n': 0, 'recording': False}
    statuses = []

    def on_command(msg):
        # only two integers per message: the probe must cost the loop as little as possible
        if state['recording']:
            i = state['n']
            if i < capacity:
                receipt[i] = clock.now().nanoseconds
                stamp = msg.header.stamp
                stamps[i] = stamp.sec * 1_000_000_000 + stamp.nanosec
                state['n'] = i + 1

    def on_status(name):
        def callback(msg):
            if state['recording']:
                statuses.append((name, time.monotonic(), msg.data))
        return callback

    node.create_subscription(JointState, 'joint_command', on_command, COMMAND_QOS)
    for name, topic in STATUS_TOPICS.items():
        node.create_subscription(String, topic, on_status(name), STATUS_QOS)
    executor = make_executor('events')
    executor.add_node(node)
    deadline = time.monotonic() + 30.0
    while node.count_publishers('joint_command') < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    t_end = time.monotonic() + warmup
    while time.monotonic() < t_end:
        executor.spin_once(timeout_sec=0.05)
    state['recording'] = True
    print('measuring', flush=True)
    t0 = time.monotonic()
    cpu0 = time.process_time()
    t_end = t0 + seconds
    while time.monotonic() < t_end:
        executor.spin_once(timeout_sec=0.05)
    state['recording'] = False
    elapsed = time.monotonic() - t0
    cpu = (time.process_time() - cpu0) / elapsed
    n = state['n']
    lat = ((receipt[:n] - stamps[:n]) * 1e-9).tolist()
    gaps = (np.diff(receipt[:n]) * 1e-9).tolist() if n > 1 else [0.0]
    print(json.dumps({'elapsed': elapsed, 'start': t0, 'n': n, 'latency': lat,
                      'max_gap': max(gaps), 'statuses': statuses, 'cpu': cpu}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


def counter_rates(statuses, t0, t1):
    """
    Return the rates (Hz) of the nodes' counters between the first and last status.

    Parameters
    ----------
    statuses : list of (node, receipt monotonic s, JSON str)
        Status messages received in the window.
    t0, t1 : float
        The window (monotonic s).

    Returns
    -------
    dict
        ``<node>.<counter>`` -> Hz (None when fewer than two statuses of that node came).

    """
    wanted = {'sim_driver': ('ticks', 'commands'), 'model': ('encoded', 'decoded'),
              'policy': ('commands',)}
    out = {}
    for node, keys in wanted.items():
        seen = [(t, json.loads(data)) for name, t, data in statuses
                if name == node and t0 <= t <= t1]
        for key in keys:
            values = [(t, st.get('counters', {}).get(key, st.get(key))) for t, st in seen]
            values = [(t, v) for t, v in values if isinstance(v, (int, float))]
            rate = None
            if len(values) >= 2 and values[-1][0] - values[0][0] > 0.5:
                rate = round((values[-1][1] - values[0][1]) / (values[-1][0] - values[0][0]), 1)
            out[f'{node}.{key}'] = rate
    return out


def run_loop(work, rate, seconds, kind, profile_dir=None, compose=False):
    """Run the loop once (model and policy in one process if ``compose``); return figures."""
    from latent_control.nodes.runner import executor_name
    model_path = work / f'loop_{kind}.npz'
    demos = fit_model(model_path, kind)
    graph = Graph(work, profile_dir)
    probe = None
    client_node = None
    try:
        q0 = demos.Y[0]
        graph.start('sim_driver', {'robot': 'lwr', 'rate': float(rate),
                                   'initial_positions': q0.tolist(), 'time_constant': 0.02,
                                   'command_timeout': 1.0, 'end_effector_decimation': 50},
                    profile=True)
        model_params = {'model_path': str(model_path), 'encoder': 'gp',
                        'joint_states_depth': int(os.environ.get('BENCH_JOINT_STATES_DEPTH',
                                                                 '1')),
                        'dataset_path': str(work / 'none.npz'), 'max_variance': 10.0}
        policy_params = {'model_path': str(model_path), 'mode': 'dmp',
                         'trigger': os.environ.get('BENCH_POLICY_TRIGGER', 'latent_state'),
                         'rate': float(rate), 'duration': 4.0,
                         'tau': 4.0 / max(seconds + 4.0, 1.0), 'goal_tolerance': 0.0,
                         'timeout': float(seconds) + 30.0, 'max_variance': 10.0}
        if compose:
            import yaml
            path = work / 'composed.yaml'
            path.write_text(yaml.safe_dump({
                'model': {'ros__parameters': model_params},
                'policy': {'ros__parameters': policy_params}}))
            graph.start_command('model+policy', [
                sys.executable, '-m', 'latent_control.nodes.composed', '--ros-args',
                '--params-file', str(path)])
        else:
            graph.start('model', model_params, profile=True)
            graph.start('policy', policy_params, profile=True)
        client_node = client(graph.lease.domain_id, 'bench_loop_client')
        start_policy(client_node, timeout=60.0)
        probe = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--probe', str(graph.lease.domain_id),
             str(seconds), '2.0'], stdout=subprocess.PIPE, text=True, env=graph.env)
        line = probe.stdout.readline()
        if line.strip() != 'measuring':
            raise RuntimeError(f'probe did not start: {line!r}')
        procs = dict(graph.procs, probe=probe)
        cpu0 = {name: cpu_seconds(p.pid) for name, p in procs.items()}
        threads0 = {name: main_thread_share(p.pid) for name, p in graph.procs.items()}
        t0 = time.monotonic()
        load0 = os.getloadavg()
        result = json.loads(probe.stdout.readline())
        elapsed = time.monotonic() - t0
        cpu = {name: round((cpu_seconds(p.pid) - cpu0[name]) / elapsed, 3)
               for name, p in procs.items() if p.poll() is None or name == 'probe'}
        # the node's main thread (executor + Python callbacks) against the middleware's
        threads = {}
        for name, p in graph.procs.items():
            main, other = main_thread_share(p.pid)
            threads[name] = {'main': round((main - threads0[name][0]) / elapsed, 3),
                             'middleware': round((other - threads0[name][1]) / elapsed, 3)}
        load1 = os.getloadavg()
        probe.wait(timeout=30)
        client_node.call_trigger('/policy/stop')
        lat = result['latency']
        lat_ms = np.asarray(lat) * 1e3 if lat else np.zeros(1)
        counters = counter_rates(result['statuses'], result['start'],
                                 result['start'] + result['elapsed'])
        return {'model': kind, 'target_rate_hz': rate, 'duration_s': round(result['elapsed'], 1),
                'executor': executor_name(), 'composed': bool(compose),
                'joint_states_rate_hz': counters['sim_driver.ticks'],
                'joint_states_encoded_hz': counters['model.encoded'],
                'latent_command_rate_hz': counters['policy.commands'],
                'joint_command_sent_hz': counters['model.decoded'],
                'joint_command_at_driver_hz': counters['sim_driver.commands'],
                'joint_command_rate_hz': round(result['n'] / result['elapsed'], 1),
                'stamp_to_command_latency': percentiles(lat),
                'fraction_latency_over_3ms': round(float(np.mean(lat_ms > 3.0)), 5),
                'max_command_gap_ms': round(1e3 * float(result['max_gap']), 2),
                'cpu_share': cpu, 'cpu_share_threads': threads,
                'load_average': [round(load0[0], 2), round(load1[0], 2)]}
    finally:
        if probe is not None and probe.poll() is None:
            probe.kill()
            probe.wait()
        if client_node is not None:
            client_node.shutdown()
        graph.stop()


def time_calls(calls, n_calls):
    """Return the CPU time (us) per call of each ``name -> function`` (``n_calls`` calls)."""
    res = {}
    for name, fn in calls.items():
        fn()
        t0 = time.process_time()
        for _ in range(n_calls):
            fn()
        res[f'{name}_us'] = round(1e6 * (time.process_time() - t0) / n_calls, 1)
    return res


def profile_handlers(work, kind, n_calls):
    """
    Time every hot-path callback in-process and profile the model node's two.

    Each node lives in its own context and ROS domain (nothing subscribes, so a
    publish costs the conversion only, no delivery). Timed (CPU time per call):
    ``sim_driver._on_tick`` (step, joint_states) and ``_on_command``; the model's
    ``_on_joint_states`` (extract -> ``encode(q, 'gp')`` -> publish) and
    ``_on_latent_command`` (extract -> ``decode`` -> variance gate -> publish); the
    policy's ``_on_latent_state`` with a running DMP (extract -> DMP step -> variance
    gate -> publish); and the bare library calls ``encode_gp`` and ``decode``.
    """
    import cProfile
    import rclpy
    from latent_control.gplvm import load_model
    from latent_control.nodes.model import ModelNode
    from latent_control.nodes.policy import PolicyNode
    from latent_control.nodes.sim_driver import SimDriverNode
    from latent_control.ros_domains import acquire_domain_id
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    def params(**values):
        return [Parameter(k, value=v) for k, v in values.items()]

    model_path = work / f'handlers_{kind}.npz'
    demos = fit_model(model_path, kind)
    leases, contexts, nodes = [], [], []
    try:
        def context():
            leases.append(acquire_domain_id())
            contexts.append(rclpy.Context())
            rclpy.init(context=contexts[-1], domain_id=leases[-1].domain_id)
            return contexts[-1]

        driver = SimDriverNode(context=context(), parameter_overrides=params(
            robot='lwr', rate=1000.0, initial_positions=demos.Y[0].tolist(),
            time_constant=0.02, end_effector_decimation=50))
        node = ModelNode(context=context(), parameter_overrides=params(
            model_path=str(model_path), dataset_path=str(work / 'none.npz'),
            max_variance=10.0, joint_states_depth=1))
        policy = PolicyNode(context=context(), parameter_overrides=params(
            model_path=str(model_path), mode='dmp', trigger='latent_state', rate=1000.0,
            duration=4.0, tau=0.01, goal_tolerance=0.0, timeout=1e6, max_variance=10.0))
        nodes += [driver, node, policy]
        js = JointState()
        js.name = list(demos.joint_names)
        js.position = (demos.Y[3] + 1e-3).tolist()
        cmd = JointState()
        cmd.name = list(demos.joint_names)
        cmd.position = demos.Y[4].tolist()
        z = load_model(str(model_path)).encode(demos.Y[3], 'gp')[0]
        lc = JointState()
        lc.name = [f'latent_{i}' for i in range(len(z))]
        lc.position = z.tolist()
        policy._on_latent_state(lc)
        started = policy._on_start(Trigger.Request(), Trigger.Response())
        if not started.success:
            raise RuntimeError(f'policy did not start: {started.message}')
        model = node.served.model
        res = {'model': kind, 'N': int(model.latent_.shape[0])}
        res.update(time_calls({
            'sim_tick': driver._on_tick,
            'sim_command': lambda: driver._on_command(cmd),
            'on_joint_states': lambda: node._on_joint_states(js),
            'on_latent_command': lambda: node._on_latent_command(lc),
            'policy_latent_state': lambda: policy._on_latent_state(lc),
            'encode_gp': lambda: model.encode(demos.Y[3], 'gp'),
            'decode': lambda: model.decode(z[None, :])}, n_calls))
        res['policy_sent'] = policy.run['sent'] if policy.run else None
        prof = cProfile.Profile(time.process_time)
        prof.enable()
        for _ in range(n_calls):
            node._on_joint_states(js)
            node._on_latent_command(lc)
        prof.disable()
        path = work / f'handlers_{kind}.prof'
        prof.dump_stats(str(path))
        res['profile'] = top_functions(path, 12)
        return res
    finally:
        for n in nodes:
            n.destroy_node()
        for c in contexts:
            c.try_shutdown()
        for lease in leases:
            lease.release()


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
    if argv and argv[0] == '--probe':
        probe_main(int(argv[1]), float(argv[2]), float(argv[3]))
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
    parser.add_argument('--compose', action='store_true',
                        help='model and policy nodes in one process '
                             '(latent_control.nodes.composed)')
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    kinds = ('full', 'sparse') if args.model == 'both' else (args.model,)
    out = {'runs': [], 'handlers': []}
    with tempfile.TemporaryDirectory(prefix='bench_loop_') as tmp:
        work = Path(tmp)
        for kind in kinds if args.handlers > 0 else ():
            h = profile_handlers(work, kind, args.handlers)
            out['handlers'].append(h)
            print(f'{kind} model (N = {h["N"]}), CPU per call in-process: sim_driver tick '
                  f'{h["sim_tick_us"]} us, joint_command {h["sim_command_us"]} us; model '
                  f'joint_states {h["on_joint_states_us"]} us (encode gp {h["encode_gp_us"]} '
                  f'us), latent_command {h["on_latent_command_us"]} us (decode '
                  f'{h["decode_us"]} us); policy latent_state + DMP step '
                  f'{h["policy_latent_state_us"]} us', flush=True)
            for row in h['profile'][:8]:
                print(f'    {row["tottime_s"]:8.3f} s {row["calls"]:8d}  {row["function"]}')
        for kind in kinds if not args.no_loop else ():
            prof = None
            if args.profile:
                prof = work / f'prof_{kind}'
                prof.mkdir()
            r = run_loop(work, args.rate, args.seconds, kind, prof, args.compose)
            lat = r['stamp_to_command_latency']
            where = ', model+policy in one process' if r['composed'] else ''
            print(f'{kind} ({r["executor"]} executor{where}): target {r["target_rate_hz"]:.0f} Hz '
                  f'for {r["duration_s"]} s; joint_states {r["joint_states_rate_hz"]} Hz '
                  f'(encoded {r["joint_states_encoded_hz"]} Hz), latent_command '
                  f'{r["latent_command_rate_hz"]} Hz, joint_command sent '
                  f'{r["joint_command_sent_hz"]} Hz, at the driver '
                  f'{r["joint_command_at_driver_hz"]} Hz, at the probe '
                  f'{r["joint_command_rate_hz"]} Hz; stamp-to-command latency p50 '
                  f'{lat["p50_ms"]} ms, p99 {lat["p99_ms"]} ms, max {lat["max_ms"]} ms '
                  f'({100 * r["fraction_latency_over_3ms"]:.2f} % > 3 ms); largest command '
                  f'gap {r["max_command_gap_ms"]} ms; CPU share {r["cpu_share"]} (main thread '
                  f'/ middleware threads {r["cpu_share_threads"]}); load '
                  f'{r["load_average"]}', flush=True)
            if prof is not None:
                r['profile'] = {}
                for exe in ('sim_driver', 'model', 'policy'):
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
