"""
``latent-control-demo`` (``make demo``): the whole system on the simulated robots.

Every node runs as a real process (its console script) in a ROS domain of its own
(``ROS_DOMAIN_ID`` leased by :mod:`latent_control.ros_domains`,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, the quick-discovery Fast DDS profile
``config/fastdds_fast_discovery.xml``), configured by the scenario files
``config/scenario_*.yaml``. The demo process itself is a small rclpy client that
calls the nodes' services and watches their topics. Two scenarios:

1. ``bimanual_arms`` (thesis 5.5.2): ``sim_driver`` + ``recorder`` + ``model`` +
   ``policy``; keyframe postures are taught (by the ``demonstrator`` executable
   when it is installed, else by the demo's built-in teacher, which drives
   ``sim_driver`` and calls ``recorder/capture``); ``model/fit``; ``policy/train``
   (TD(0) in simulation); then the policy runs online through ROS from random
   starts, the robot closing the loop driver -> model -> policy -> model -> driver.
2. ``lwr`` (thesis 2.3.1 / 4.4.1): upward movements recorded as sequences
   (``recorder/start`` / ``stop``), a TmP-GPLVM fit, and a DMP learnt from the
   first demonstration driven from a start between two demonstrations to a goal
   between them (``policy/goal``, a joint posture from the arm's inverse kinematics).

It prints a readable log and a summary table (reached, final task-space error,
largest constraint error along the path, variance-gate rejections, loop rate),
writes ``summary.json``, the nodes' logs and the data, model and value files to the
output directory (``--out``, default ``./out``), and figures of the latent spaces
with the executed trajectories when matplotlib is installed. A stage whose
dependency is missing or fails is reported as FAILED in the table (the demo goes
on with the next scenario and exits 0; ``--strict`` makes it exit 1). Every process
is stopped at the end, also on Ctrl-C.
"""

import argparse
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from latent_control import waiting
import numpy as np

SCENARIOS = ('bimanual_arms', 'lwr')
CONFIG = {'bimanual_arms': 'scenario_bimanual_arms.yaml', 'lwr': 'scenario_lwr_sequences.yaml'}


def log(message):
    """Print one line of the demo's log with the elapsed time."""
    print(f'[demo {time.monotonic() - _T0:7.1f} s] {message}', flush=True)


_T0 = time.monotonic()


class StageFailed(RuntimeError):
    """A stage of a scenario could not be done (the summary says why)."""


def wait_until(predicate, timeout, what, period=0.01):
    """Poll ``predicate`` until truthy; raise :class:`StageFailed` naming ``what``."""
    return waiting.wait_until(predicate, timeout, what, period, error=StageFailed)


# ---------------------------------------------------------------------------- processes
class Processes:
    """
    Node processes of one scenario, each in its own process group, logged to files.

    Parameters
    ----------
    env : dict
        Environment of the children (domain, discovery, Fast DDS profile, threads).
    log_dir : pathlib.Path

    """

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs = {}
        self._logs = []

    @staticmethod
    def executable(name):
        """Return the path of a console script next to this interpreter (or on PATH)."""
        path = Path(sys.executable).parent / name
        if path.exists():
            return str(path)
        return shutil.which(name)

    def start(self, name, params_file, overrides=None):
        """Start console script ``name`` with ``--params-file`` and ``-p`` overrides."""
        exe = self.executable(name)
        if exe is None:
            raise StageFailed(f'executable {name!r} is not installed')
        args = [exe, '--ros-args', '--params-file', str(params_file)]
        for key, value in (overrides or {}).items():
            args += ['-p', f'{key}:={_yaml_value(value)}']
        handle = open(self.log_dir / f'{name}.log', 'ab')
        self._logs.append(handle)
        proc = subprocess.Popen(args, stdout=handle, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.procs[name] = proc
        log(f'started {name} (pid {proc.pid}, log {self.log_dir / (name + ".log")})')
        return proc

    def check_alive(self):
        """Raise :class:`StageFailed` if a node process has exited."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                text = (self.log_dir / f'{name}.log').read_text(errors='replace')
                lines = [x.strip() for x in text.splitlines() if x.strip()]
                tail = lines[-1] if lines else 'no output'
                raise StageFailed(f'{name} exited with code {proc.returncode} ({tail}; see '
                                  f'{self.log_dir / (name + ".log")})')

    def stop_all(self, timeout=5.0):
        """SIGINT every process group, then SIGKILL what is left; close the logs."""
        for proc in self.procs.values():
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout
        for name, proc in self.procs.items():
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=5)
                log(f'{name} needed SIGKILL')
        self.procs.clear()
        for handle in self._logs:
            handle.close()
        self._logs.clear()


def _yaml_value(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return json.dumps(value)  # quoted: a YAML string
    return json.dumps(value)


# ---------------------------------------------------------------------------- ROS client
class Client:
    """
    The demo's own rclpy node in a private context, spun in a background thread.

    Parameters
    ----------
    domain_id : int

    """

    def __init__(self, domain_id):
        from latent_control.nodes.background import BackgroundNode
        self._lock = threading.Lock()
        self.latest = {}
        self.recording = {}
        self._ros = BackgroundNode('latent_control_demo', domain_id)
        self.context, self.node = self._ros.context, self._ros.node

    def watch(self, topic, msg_type, qos, record=False):
        """Keep the latest message of ``topic`` (and all of them while recording)."""
        def callback(msg):
            with self._lock:
                self.latest[topic] = (msg, time.monotonic())
                if topic in self.recording:
                    self.recording[topic].append(msg)
        self.node.create_subscription(msg_type, topic, callback, qos)

    def get(self, topic):
        """Return the latest message of a watched topic, or None."""
        with self._lock:
            entry = self.latest.get(topic)
        return None if entry is None else entry[0]

    def start_recording(self, topic):
        """Start keeping every message of a watched topic."""
        with self._lock:
            self.recording[topic] = []

    def stop_recording(self, topic):
        """Return (and stop keeping) the messages recorded on ``topic``."""
        with self._lock:
            return self.recording.pop(topic, [])

    def status(self, node):
        """Return the latest JSON status of ``node`` (watched), or None."""
        msg = self.get(f'/{node}/status')
        return None if msg is None else json.loads(msg.data)

    def call_trigger(self, service, timeout=30.0):
        """Call a Trigger service; return ``(success, message)``."""
        return self._ros.call_trigger(service, timeout, error=StageFailed)

    def require(self, service, timeout=30.0):
        """Call a Trigger service that must succeed; return its ``message``."""
        ok, message = self.call_trigger(service, timeout)
        if not ok:
            raise StageFailed(f'{service.lstrip("/")} failed: {message}')
        return message

    def shutdown(self):
        """Stop spinning and shut the context down."""
        self._ros.shutdown()


# ---------------------------------------------------------------------------- scenario runner
class Scenario:
    """
    One scenario's graph: processes, client, the robot and its teacher.

    Parameters
    ----------
    name : str
        ``bimanual_arms`` or ``lwr``.
    args : argparse.Namespace
    env : dict
    domain_id : int

    """

    def __init__(self, name, args, env, domain_id):
        import yaml
        from latent_control.config_files import config_file
        self.name = name
        self.args = args
        self.out = Path(args.out).resolve()
        self.config = config_file(CONFIG[name])
        with open(self.config) as handle:
            self.settings = yaml.safe_load(handle)
        self.demo = dict(self.settings.get('demo', {}).get('ros__parameters', {}))
        self.paths = {
            'dataset_path': str(self.out / f'{name}_dataset.npz'),
            'model_path': str(self.out / f'{name}_model.npz'),
            'value_path': str(self.out / f'{name}_value.npz'),
        }
        self.procs = Processes(env, self.out / 'logs' / name)
        self.domain_id = domain_id
        self.client = None
        self.rows = []

    def node_params(self, node):
        """Return the scenario file's parameters of ``node``."""
        return dict(self.settings.get(node, {}).get('ros__parameters', {}))

    def setting(self, key, default=None):
        """Return a value of the demo section (its ``quick_`` variant under ``--quick``)."""
        if self.args.quick and f'quick_{key}' in self.demo:
            return self.demo[f'quick_{key}']
        return self.demo.get(key, default)

    # ------------------------------------------------------------- graph
    def start_graph(self, policy_overrides=None):
        """Start sim_driver, recorder, model and policy; wait until all are up."""
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401 - checks the install
        from geometry_msgs.msg import PoseArray
        from latent_control.nodes.health import STATUS_QOS
        from latent_control.nodes.messages import COMMAND_QOS, JOINT_STATES_QOS
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        for path in self.paths.values():
            for old in Path(path).parent.glob(Path(path).name + '*'):
                old.unlink()
        self.client = Client(self.domain_id)
        c = self.client
        for node in ('recorder', 'model', 'policy'):
            c.watch(f'/{node}/status', String, STATUS_QOS)
        c.watch('/joint_states', JointState, JOINT_STATES_QOS, record=True)
        c.watch('/latent_state', JointState, 10, record=True)
        c.watch('/sim_driver/end_effectors', PoseArray, 10)
        self.command_pub = c.node.create_publisher(JointState, '/joint_command', COMMAND_QOS)
        self.procs.start('sim_driver', self.config)
        self.procs.start('recorder', self.config, {'dataset_path': self.paths['dataset_path']})
        self.procs.start('model', self.config, {k: self.paths[k]
                                                for k in ('dataset_path', 'model_path')})
        overrides = {k: self.paths[k] for k in ('model_path', 'value_path')}
        overrides.update(policy_overrides or {})
        self.procs.start('policy', self.config, overrides)
        wait_until(lambda: self.procs.check_alive() or c.get('/joint_states'), 30,
                   'joint_states from sim_driver')
        for node in ('recorder', 'model', 'policy'):
            wait_until(lambda n=node: self.procs.check_alive() or c.status(n), 30,
                       f'{node}/status')
        wait_until(lambda: self.command_pub.get_subscription_count() >= 1, 20,
                   'sim_driver to subscribe joint_command')
        log(f'{self.name}: graph up in domain {self.domain_id} '
            f'(sim_driver, recorder, model, policy)')

    def stop_graph(self):
        """Stop the processes and the client."""
        self.procs.stop_all()
        if self.client is not None:
            self.client.shutdown()
            self.client = None

    # ------------------------------------------------------------- robot
    def joint_names(self):
        """Return the joint names as published by sim_driver."""
        return list(self.client.get('/joint_states').name)

    def posture(self, names):
        """Return the latest measured posture in the order of ``names``."""
        msg = self.client.get('/joint_states')
        index = {n: i for i, n in enumerate(msg.name)}
        return np.array([msg.position[index[n]] for n in names])

    def command(self, names, q):
        """Publish one joint_command."""
        from latent_control.nodes.messages import joint_state
        self.command_pub.publish(joint_state(names, q))

    def drive_to(self, names, q, tol=0.005, timeout=5.0):
        """Command ``q`` until the measured posture is within ``tol`` rad (max norm)."""
        q = np.asarray(q, dtype=float)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.command(names, q)
            if np.abs(self.posture(names) - q).max() <= tol:
                return True
            time.sleep(0.01)
        return False

    # ------------------------------------------------------------- teaching
    def demonstrator_available(self):
        """Return True if the ROBOTS demonstrator executable is installed and importable."""
        if self.args.teacher == 'builtin' or Processes.executable('demonstrator') is None:
            return False
        try:
            import importlib
            importlib.import_module('latent_control.nodes.demonstrator')
        except ImportError:
            return False
        return True

    def run_demonstrator(self, overrides, timeout):
        """Run the demonstrator executable until it exits; True on success."""
        proc = self.procs.start('demonstrator', self.config, overrides)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise StageFailed(f'the demonstrator did not finish within {timeout:.0f} s')
        finally:
            self.procs.procs.pop('demonstrator', None)
        if code != 0:
            raise StageFailed(f'the demonstrator exited with code {code}')

    def teach_with_demonstrator(self, overrides, timeout=300):
        """
        Teach with the ROBOTS demonstrator executable, if installed.

        Returns False (and says why in the log and the summary) when it is missing or
        fails; the recorder's data set is then cleared for the built-in teacher.
        """
        if not self.demonstrator_available():
            self.row('teach', reached=None, note='demonstrator not installed: built-in teacher')
            return False
        log(f'{self.name}: teaching with the demonstrator executable {overrides}')
        try:
            self.run_demonstrator(overrides, timeout)
        except StageFailed as exc:
            log(f'{self.name}: the demonstrator failed ({exc}); built-in teacher instead')
            self.row('teach', reached=None, note=f'demonstrator FAILED ({exc}): built-in '
                     'teacher used')
            self.client.call_trigger('/recorder/clear')
            return False
        status = self.client.status('recorder') or {}
        if not status.get('postures'):
            log(f'{self.name}: the demonstrator recorded nothing; built-in teacher instead')
            self.row('teach', reached=None, note='demonstrator recorded nothing: built-in '
                     'teacher used')
            return False
        return True

    def teach_keyframes(self, Y, names):
        """Drive to each posture and call recorder/capture (built-in teacher)."""
        missed = 0
        for k, q in enumerate(Y):
            if not self.drive_to(names, q, timeout=3.0):
                missed += 1
            message = self.client.require('/recorder/capture')
            if (k + 1) % 20 == 0 or k + 1 == len(Y):
                log(f'{self.name}: taught {k + 1}/{len(Y)} keyframes ({message})')
        return missed

    def teach_sequences(self, Y, sequences, names, rate=20.0):
        """Stream each sequence to the driver between recorder/start and /stop."""
        labels = list(dict.fromkeys(np.asarray(sequences).tolist()))
        for k, s in enumerate(labels):
            rows = np.flatnonzero(np.asarray(sequences) == s)
            self.drive_to(names, Y[rows[0]], timeout=5.0)
            message = self.client.require('/recorder/start')
            for r in rows:
                self.command(names, Y[r])
                time.sleep(1.0 / rate)
            self.drive_to(names, Y[rows[-1]], timeout=2.0)
            message = self.client.require('/recorder/stop')
            log(f'{self.name}: sequence {k + 1}/{len(labels)} recorded ({message})')

    # ------------------------------------------------------------- learning
    def fit(self):
        """Call model/fit and wait until the policy serves the same model version."""
        t0 = time.monotonic()
        message = self.client.require('/model/fit', timeout=300)
        summary = json.loads(message)
        log(f'{self.name}: model fitted in {time.monotonic() - t0:.1f} s: N={summary["N"]} '
            f'D={summary["D"]} Q={summary["Q"]} log-likelihood '
            f'{summary["log_likelihood"]:.1f} ({summary["iterations"]} iterations)')
        version = summary['model_version']
        wait_until(lambda: (self.client.status('policy') or {}).get('model_version') == version,
                   30, 'the policy to load the new model')
        log(f'{self.name}: the policy reloaded the model (version {version})')
        return summary

    def wait_run(self, previous, timeout):
        """Wait for a policy run after ``previous`` to end; return its summary."""
        def ended():
            self.procs.check_alive()
            status = self.client.status('policy') or {}
            run = status.get('last_run')
            return run if run and run != previous and not status.get('running') else None
        return wait_until(ended, timeout, 'the policy run to end', period=0.05)

    def model_rejections(self):
        """Return the variance-gate rejections counted by the model node so far."""
        return int(((self.client.status('model') or {}).get('counters') or {}).get(
            'variance_rejections', 0))

    def row(self, run, **fields):
        """Append a summary row."""
        entry = {'scenario': self.name, 'run': run}
        entry.update(fields)
        self.rows.append(entry)
        return entry

    def fail(self, stage, exc):
        """Record a failed stage."""
        log(f'{self.name}: FAILED {stage}: {exc}')
        self.row(stage, reached=None, note=f'FAILED: {exc}')


# ---------------------------------------------------------------------------- scenario 1
def scenario_bimanual_arms(sc):
    """Keyframes -> fit -> TD(0) train -> online runs from random starts."""
    from latent_control.demonstrations import constraint_error, make_demonstrations
    from latent_control.rl.tasks import make_task
    quick = sc.args.quick
    n_keys = int(sc.setting('keyframes', 123))
    n_starts = int(sc.setting('starts', 5))
    policy_overrides = {}
    if quick:
        policy_overrides = {'episodes': int(sc.setting('episodes', 40)),
                            'steps': int(sc.setting('steps', 100)), 'trials': 2,
                            'timeout': float(sc.setting('timeout', 6.0))}
    if sc.args.closed_loop != 'config':
        policy_overrides['closed_loop'] = sc.args.closed_loop == 'true'
    sc.start_graph(policy_overrides)
    demos = make_demonstrations('bimanual_arms', seed=0)
    names = demos.joint_names
    Y = demos.Y[:n_keys]
    t0 = time.monotonic()
    if not sc.teach_with_demonstrator({'task': 'bimanual_arms', 'n': n_keys,
                                       'mode': 'keyframes'}):
        log(f'bimanual_arms: teaching {len(Y)} keyframes with the built-in teacher '
            '(drive sim_driver, call recorder/capture)')
        sc.teach_keyframes(Y, names)
    status = sc.client.status('recorder') or {}
    log(f'bimanual_arms: {status.get("postures")} keyframes recorded in '
        f'{time.monotonic() - t0:.1f} s')
    fit = sc.fit()
    t0 = time.monotonic()
    log('bimanual_arms: training TD(0) in simulation (policy/train) ...')
    message = sc.client.require('/policy/train', timeout=600)
    train = json.loads(message)
    log(f'bimanual_arms: trained {train["episodes"]} episodes x {train["steps"]} steps in '
        f'{time.monotonic() - t0:.1f} s, greedy success in simulation '
        f'{100 * train["success_rate"]:.0f} %')
    sc.row('fit+train', reached=None, note=f'N={fit["N"]}, loglik {fit["log_likelihood"]:.0f}, '
           f'sim success {100 * train["success_rate"]:.0f} %')
    task = make_task('bimanual_arms')
    starts = task.heldout_starts(n_starts, seed=sc.args.seed)
    previous = (sc.client.status('policy') or {}).get('last_run')
    trajectories = []
    for k, start in enumerate(starts):
        sc.drive_to(names, start, timeout=5.0)
        rejections0 = sc.model_rejections()
        sc.client.start_recording('/joint_states')
        sc.client.start_recording('/latent_state')
        message = sc.client.require('/policy/start')
        run = sc.wait_run(previous, timeout=60)
        previous = run
        time.sleep(0.3)  # the driver settles on the last command (time constant 0.02 s)
        states = sc.client.stop_recording('/joint_states')
        latent = sc.client.stop_recording('/latent_state')
        q = np.array([_ordered(m, names) for m in states]) if states else sc.posture(names)[None]
        final = sc.posture(names)
        x = task.task_space(task.effectors(final[None]))
        error = float(task.distance(x)[0])
        cerr = float(np.max(constraint_error('bimanual_arms', q)))
        rejected = run['variance_rejections'] + sc.model_rejections() - rejections0
        reached = error <= task.success_radius
        trajectories.append(np.array([m.position for m in latent]))
        log(f'bimanual_arms: start {k + 1}/{len(starts)}: {run["ended"]} after '
            f'{run["seconds"]:.1f} s, task error {error:.3f} m, constraint error max '
            f'{cerr * 1000:.1f} mm, loop {run["loop_rate"]:.0f} Hz')
        sc.row(f'start {k + 1}', reached=bool(reached), task_error_m=error,
               constraint_error_m=cerr, variance_rejections=int(rejected),
               loop_rate_hz=run['loop_rate'], seconds=run['seconds'])
    return trajectories


def _ordered(msg, names):
    index = {n: i for i, n in enumerate(msg.name)}
    return [msg.position[index[n]] for n in names]


# ---------------------------------------------------------------------------- scenario 2
def scenario_lwr(sc):
    """Upward sequences -> TmP-GPLVM -> DMP to a goal between two demonstrations."""
    from latent_control.demonstrations import (constraint_error, LWR_ROTATION,
                                               make_demonstrations)
    from latent_control.robots import make_robot
    n_seq = int(sc.setting('sequences', 8))
    between = [int(i) for i in sc.setting('goal_between', [3, 4])]
    sc.start_graph()
    demos = make_demonstrations('lwr_position', n=n_seq)
    names = demos.joint_names
    t0 = time.monotonic()
    if not sc.teach_with_demonstrator({'task': 'lwr_position', 'n': n_seq,
                                       'mode': 'sequences'}):
        log(f'lwr: teaching {n_seq} upward sequences with the built-in teacher '
            '(recorder/start, stream to sim_driver, recorder/stop)')
        sc.teach_sequences(demos.Y, demos.sequences, names)
    status = sc.client.status('recorder') or {}
    log(f'lwr: {status.get("sequences")} sequences ({status.get("postures")} postures) '
        f'recorded in {time.monotonic() - t0:.1f} s')
    fit = sc.fit()
    sc.row('fit', reached=None, note=f'TmP-GPLVM N={fit["N"]}, loglik '
           f'{fit["log_likelihood"]:.0f}, {fit["seconds"]:.1f} s')
    robot = make_robot('lwr')
    seq = np.asarray(demos.sequences)
    labels = list(dict.fromkeys(seq.tolist()))
    a = np.flatnonzero(seq == labels[between[0]])
    b = np.flatnonzero(seq == labels[between[1]])
    p_start = 0.5 * (robot.pose(demos.Y[a[0]])[0] + robot.pose(demos.Y[b[0]])[0])
    p_goal = 0.5 * (robot.pose(demos.Y[a[-1]])[0] + robot.pose(demos.Y[b[-1]])[0])
    swivel = float(np.mean([robot.swivel(demos.Y[a[0]]), robot.swivel(demos.Y[b[0]])]))
    q_start = robot.ik(p_start, LWR_ROTATION, swivel)
    q_goal = robot.ik(p_goal, LWR_ROTATION, swivel)
    sc.drive_to(names, q_start, timeout=5.0)
    from latent_control.nodes.messages import joint_state
    from sensor_msgs.msg import JointState
    goal_pub = sc.client.node.create_publisher(JointState, '/policy/goal', 10)
    wait_until(lambda: goal_pub.get_subscription_count() >= 1, 10, 'policy/goal subscriber')

    def goal_set():
        goal_pub.publish(joint_state(names, q_goal))
        return (sc.client.status('policy') or {}).get('goal')
    wait_until(goal_set, 10, 'the policy to encode the goal posture', period=0.2)
    log(f'lwr: DMP from demonstration 0, start between demonstrations {between} at '
        f'{np.round(p_start, 3).tolist()} m, goal {np.round(p_goal, 3).tolist()} m')
    previous = (sc.client.status('policy') or {}).get('last_run')
    rejections0 = sc.model_rejections()
    sc.client.start_recording('/joint_states')
    sc.client.start_recording('/latent_state')
    sc.client.require('/policy/start')
    run = sc.wait_run(previous, timeout=30)
    time.sleep(0.3)  # let the driver settle on the last command
    states = sc.client.stop_recording('/joint_states')
    latent = sc.client.stop_recording('/latent_state')
    final = sc.posture(names)
    error = float(np.linalg.norm(robot.pose(final)[0] - p_goal))
    q = np.array([_ordered(m, names) for m in states]) if states else final[None]
    cerr = float(np.max(constraint_error('lwr_position', q)))
    rejected = run['variance_rejections'] + sc.model_rejections() - rejections0
    reached = error <= 0.0032 * 5  # 1.6 cm: within a few of the thesis's 3.2 mm criteria
    log(f'lwr: DMP run {run["ended"]} after {run["seconds"]:.1f} s: final flange error '
        f'{error * 1000:.1f} mm, max distance from the plane x = 0.48 m {cerr * 1000:.1f} mm, '
        f'loop {run["loop_rate"]:.0f} Hz')
    sc.row('dmp between demos', reached=bool(reached), task_error_m=error,
           constraint_error_m=cerr, variance_rejections=int(rejected),
           loop_rate_hz=run['loop_rate'], seconds=run['seconds'])
    return [np.array([m.position for m in latent])]


# ---------------------------------------------------------------------------- output
def print_table(rows):
    """Print the summary table."""
    header = ('scenario', 'run', 'reached', 'task err [m]', 'constr err [m]', 'var rej',
              'loop [Hz]', 'note')
    lines = []
    for r in rows:
        def num(key, fmt):
            v = r.get(key)
            return '-' if v is None else format(v, fmt)
        reached = r.get('reached')
        lines.append((r['scenario'], str(r['run']),
                      '-' if reached is None else ('yes' if reached else 'no'),
                      num('task_error_m', '.4f'), num('constraint_error_m', '.4f'),
                      num('variance_rejections', 'd'), num('loop_rate_hz', '.1f'),
                      r.get('note', '')))
    widths = [max(len(h), *(len(x[i]) for x in lines)) if lines else len(h)
              for i, h in enumerate(header)]
    fmt = '  '.join(f'{{:<{w}}}' for w in widths)
    print()
    print(fmt.format(*header))
    print('  '.join('-' * w for w in widths))
    for line in lines:
        print(fmt.format(*line))
    print(flush=True)


def write_figures(out, scenario, trajectories):
    """Plot the latent space (variance, demonstrations) with the executed trajectories."""
    from latent_control.experiments.figures import maybe_pyplot, save_figure
    plt = maybe_pyplot()
    if plt is None:
        return None
    from latent_control.nodes.model import batched_variance, latent_grid, load_model
    model = load_model(out / f'{scenario}_model.npz')
    Z = np.asarray(model.latent_)
    origin, res, grid = latent_grid(Z, 80, 0.5)
    var = batched_variance(model, grid).reshape(80, 80)
    fig, ax = plt.subplots(figsize=(6, 5))
    extent = [origin[0], origin[0] + 80 * res, origin[1], origin[1] + 80 * res]
    im = ax.imshow(var, origin='lower', extent=extent, cmap='Greys', aspect='auto')
    fig.colorbar(im, ax=ax, label='predictive variance')
    ax.plot(Z[:, 0], Z[:, 1], '.', color='tab:blue', ms=3, label='demonstrations')
    for k, T in enumerate(trajectories):
        if len(T):
            ax.plot(T[:, 0], T[:, 1], '-', lw=1.5, label=f'run {k + 1}' if k < 6 else None)
            ax.plot(T[0, 0], T[0, 1], 'o', color='tab:green', ms=4)
            ax.plot(T[-1, 0], T[-1, 1], 'x', color='tab:red', ms=6)
    ax.set_xlabel('latent_0')
    ax.set_ylabel('latent_1')
    ax.set_title(f'{scenario}: latent space and executed trajectories')
    ax.legend(fontsize=7, loc='best')
    return save_figure(fig, out / 'figures', f'{scenario}_latent')


# ---------------------------------------------------------------------------- main
def parse_args(argv=None):
    """Parse the command-line options."""
    parser = argparse.ArgumentParser(
        prog='latent-control-demo', description='Run the latent_control system end to end '
        'on the simulated robots, every node a real ROS 2 process.')
    parser.add_argument('--out', default='out', help='output directory (default ./out)')
    parser.add_argument('--quick', action='store_true',
                        help='small version (fewer postures, short training), ~1 minute')
    parser.add_argument('--scenario', choices=SCENARIOS + ('all',), default='all')
    parser.add_argument('--teacher', choices=('auto', 'builtin'), default='auto',
                        help='auto: the demonstrator executable when installed')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random starts')
    parser.add_argument('--closed-loop', choices=('config', 'true', 'false'), default='config',
                        help="the bimanual_arms policy's closed_loop parameter (default: as in "
                        'the scenario file)')
    parser.add_argument('--strict', action='store_true',
                        help='exit 1 if a stage failed (default: report and exit 0)')
    return parser.parse_args(argv)


def child_environment(domain_id):
    """Return the environment of the node processes (and of this process's ROS client)."""
    from latent_control.config_files import config_file
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    try:
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(config_file('fastdds_fast_discovery.xml'))
    except FileNotFoundError:
        pass
    for var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
        env[var] = '1'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    """Run the demo (console script ``latent-control-demo``); return the exit code."""
    args = parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    from latent_control.ros_domains import acquire_domain_id
    lease = acquire_domain_id()
    env = child_environment(lease.domain_id)
    keys = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'OMP_NUM_THREADS',
            'OPENBLAS_NUM_THREADS')
    os.environ.update({k: env[k] for k in keys})
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' in env:
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = env['FASTRTPS_DEFAULT_PROFILES_FILE']
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    log(f'latent_control demo{" (quick)" if args.quick else ""}: output in {out}, ROS domain '
        f'{lease.domain_id}, discovery LOCALHOST')
    names = SCENARIOS if args.scenario == 'all' else (args.scenario,)
    rows, figures, failed = [], [], False
    t_start = time.monotonic()
    interrupted = False
    try:
        for name in names:
            log(f'=== scenario {name} ===')
            sc = None
            try:
                sc = Scenario(name, args, env, lease.domain_id)
                run = scenario_bimanual_arms if name == 'bimanual_arms' else scenario_lwr
                trajectories = run(sc)
                try:
                    path = write_figures(out, name, trajectories)
                    if path:
                        figures.append(path)
                        log(f'{name}: figure {path}')
                except Exception as exc:  # noqa: B902 - figures are optional
                    log(f'{name}: no figure ({exc})')
            except (StageFailed, ImportError, ModuleNotFoundError, FileNotFoundError,
                    ValueError, RuntimeError, KeyError) as exc:
                failed = True
                if sc is not None:
                    sc.fail('scenario', f'{type(exc).__name__}: {exc}')
                else:
                    rows.append({'scenario': name, 'run': 'scenario', 'reached': None,
                                 'note': f'FAILED: {type(exc).__name__}: {exc}'})
                    log(f'{name}: FAILED: {exc}')
            finally:
                if sc is not None:
                    sc.stop_graph()
                    rows.extend(sc.rows)
    except KeyboardInterrupt:
        interrupted = True
        log('interrupted: every process was stopped')
    finally:
        lease.release()
    seconds = time.monotonic() - t_start
    print_table(rows)
    summary = {'quick': args.quick, 'seconds': round(seconds, 1), 'rows': rows,
               'figures': figures, 'failed': failed or interrupted}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
    log(f'done in {seconds:.0f} s; summary in {out / "summary.json"}')
    if interrupted:
        return 130
    return 1 if (failed and args.strict) else 0


if __name__ == '__main__':
    raise SystemExit(main())
