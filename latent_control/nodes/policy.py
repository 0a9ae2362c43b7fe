"""
The ``policy`` node: control in the latent space (a DMP or a TD(0) value function).

Topics
------
- subscribes ``latent_state`` (JointState of latent axes, from the model node) and,
  while running, publishes ``latent_command`` (stamp copied from the latest
  ``latent_state``, so a client can measure the loop's latency): at ``rate`` Hz from
  a timer (``trigger: timer``, default), or one command per ``latent_state`` message
  computed in its callback (``trigger: latent_state``: event-driven, no wait for the
  timer and one callback per cycle; the DMP still steps ``1 / rate`` s, so set
  ``rate`` to the rate of ``joint_states``);
- ``~/goal`` (JointState, a joint-space posture by joint name; encoded by the
  model's ``encoder``) and ``~/latent_goal`` (JointState of latent axes) set the
  DMP goal;
- watches the model node's ``~/status`` (parameter ``model_status_topic``) and
  reloads ``model_path`` whenever it serves a new ``model_version``;
- ``~/status`` (JSON, transient local) and ``/diagnostics``.

Services (``std_srvs/Trigger``)
-------------------------------
- ``~/start``: ``dmp``: learn a DMP from demonstration sequence ``demo_index`` of
  the model (its latent points over ``duration`` seconds), start it at the current
  latent state towards the goal (default: the demonstration's own goal) with speed
  ``tau``; ``td0``: run the greedy soft-max look-ahead policy of the value function
  in ``value_path``. Fails with no model, no ``latent_state`` yet, no value function
  (``td0``) or no demonstration sequence ``demo_index`` (``dmp``), or when running.
- ``~/stop``: stop (fails when not running). A run also ends by itself when it
  reaches its goal (``dmp``: within ``goal_tolerance`` latent units after the movement's
  duration; ``td0``: within ``reach_fraction`` (0.5) of the task's success radius in
  task space, judged on the decoded latent point each step starts from, so the robot
  ends well inside the radius; a run that times out within the radius counts as
  reached),
  when it times out (``timeout`` s; 0: 3 x the DMP duration / tau, or the task's
  steps x dt), and the result goes into ``~/status`` (``last_run``).
- ``~/train``: TD(0) training in simulation (:func:`latent_control.rl.training.
  train_td0` with the model, the task ``task`` and the settings below) on a worker
  thread, saved to ``value_path``; answers with a JSON summary (episodes,
  success_rate, seconds).

The variance gate: a latent command whose predictive variance exceeds
``max_variance`` is not sent (counted as ``variance_rejections``).

Parameters
----------
``model_path``, ``mode`` (``dmp`` | ``td0``), ``rate`` (Hz), ``tau``, ``duration``
(s of the demonstration at tau = 1), ``demo_index``, ``goal_tolerance``, ``timeout``,
``closed_loop`` (default false: both controllers integrate their own commanded
latent state, as TD(0) training with perfect tracking does, and the measured latent
state only sets the start (and, for the DMP, decides ``reached``); true: every step
continues from the measured latent state, the loop of thesis Fig. 5.6. Measured in
the full ``bimanual_arms`` demo with the accurate ``gp`` encoder (largest
training-posture latent error 0.075): closed loop reached 0/5 starts (3 wandered off
1.6-3.3 m), open loop 4/5, so the default stays false; see the README (policy). A new goal
during a DMP run restarts it from its current point and velocity),
``task`` (``bimanual_arms`` | ``bimanual_hands`` | ``lwr_plane``), ``value_path``,
``max_variance`` and ``variance_relative`` (as the model node's), ``encoder``,
``model_status_topic``, ``threads``, ``trigger`` (``timer`` | ``latent_state``), and
the TD(0) settings ``episodes``, ``steps``, ``trials``, ``alpha``, ``gamma``,
``beta``, ``dt`` (0: the task's value), ``seed``, ``tracking`` (``perfect`` |
``first_order``).

"""

import json
import math
import os
from pathlib import Path
import threading
import time

from latent_control.blas_threads import set_blas_threads
from latent_control.joint_map import JointMap, latent_names, RejectedInput
from latent_control.nodes.deferred import call_on_executor, create_deferred_service, Deferred
from latent_control.nodes.health import ERROR, Health, OK, STATUS_QOS, WARN
from latent_control.nodes.messages import CachedExtractor, COMMAND_QOS, float_array
from latent_control.nodes.model import load_model, prior_variance, stored_joint_names
from latent_control.nodes.parameters import declare_parameters, Param
from latent_control.nodes.runner import run_node
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

# latent_state in and latent_command out: only the newest matters (see COMMAND_QOS).
LATENT_QOS = COMMAND_QOS
TRIGGERS = ('timer', 'latent_state')
TASKS = ('bimanual_arms', 'bimanual_hands', 'lwr_plane')

PARAMS = (
    Param('model_path', 'model.npz', 'Model file (reloaded when the model node serves a new '
          'one).'),
    Param('mode', 'dmp', 'Controller.', choices=('dmp', 'td0')),
    Param('rate', 20.0, 'latent_command rate (Hz); with trigger latent_state the nominal '
          'rate of latent_state (the DMP step is 1 / rate).', minimum=0.1),
    Param('trigger', 'timer', 'What computes a step: a timer at rate, or each latent_state '
          'message (event-driven: no timer wait, one callback per cycle).', choices=TRIGGERS),
    Param('tau', 1.0, 'DMP speed factor.', minimum=1e-3),
    Param('duration', 2.0, 'Seconds the demonstration takes at tau = 1.', minimum=1e-3),
    Param('demo_index', 0, 'Demonstration sequence the DMP is learnt from.', minimum=0),
    Param('goal_tolerance', 0.02, 'DMP: latent distance at which the goal counts as '
          'reached.', minimum=0.0),
    Param('timeout', 0.0, 'Seconds after which a run stops (0: automatic).', minimum=0.0),
    Param('reach_fraction', 0.5, 'td0: a run ends when the task-space distance falls below '
          'this fraction of the task success radius (reached = within the radius).',
          minimum=0.0),
    Param('closed_loop', False, 'DMP steps continue from the measured latent state.'),
    Param('task', 'bimanual_arms', 'TD(0) task.', choices=TASKS),
    Param('value_path', 'value.npz', 'Value function file of ~/train and td0 mode.'),
    Param('max_variance', 0.5, 'Largest predictive variance of a latent command that is '
          'sent (a fraction of the prior variance when variance_relative).', minimum=0.0),
    Param('variance_relative', True, 'Gate on the predictive variance divided by the '
          'prior variance k(z, z), as the model node does.'),
    Param('encoder', 'gp', 'Encoder of ~/goal postures.', choices=('gp', 'ml', 'gp+ml', 'll')),
    Param('model_status_topic', 'model/status', 'Status topic of the model node.'),
    Param('threads', 1, 'BLAS/OpenMP threads of this process.', minimum=1),
    Param('episodes', 5000, 'TD(0) training episodes.', minimum=1),
    Param('steps', 1000, 'TD(0) steps per episode.', minimum=1),
    Param('trials', 1, 'TD(0) learners trained (the best greedy one is kept).', minimum=1),
    Param('alpha', 0.0, 'TD(0) learning rate (0: the task default).', minimum=0.0),
    Param('gamma', 0.0, 'TD(0) discount (0: the task default).', minimum=0.0),
    Param('beta', 0.0, 'Soft-max inverse temperature (0: the task default).', minimum=0.0),
    Param('dt', 0.0, 'TD(0) step (s; 0: the task default).', minimum=0.0),
    Param('seed', 0, 'Seed of the training.'),
    Param('tracking', 'perfect', 'Plant model of the training.',
          choices=('perfect', 'first_order')),
)


# ---------------------------------------------------------------------------- pure helpers
def demonstration_rows(sequences, index):
    """
    Rows of the ``index``-th demonstration sequence (of length >= 3) of a model.

    Parameters
    ----------
    sequences : numpy.ndarray, shape (N,), or None
        The model's sequence id per training row.
    index : int
        Which sequence, counting in order of first appearance.

    Returns
    -------
    numpy.ndarray of int
        Row indices in time order.

    Raises
    ------
    ValueError
        If the model has no such sequence.

    """
    if sequences is None:
        raise ValueError('the model has no demonstration sequences (keyframes only)')
    seq = np.asarray(sequences)
    _, first = np.unique(seq, return_index=True)
    labels = seq[np.sort(first)]
    groups = [np.flatnonzero(seq == s) for s in labels]
    groups = [g for g in groups if g.size >= 3]
    if not 0 <= index < len(groups):
        raise ValueError(f'demo_index {index} out of range: the model has {len(groups)} '
                         'sequences of 3 or more postures')
    return groups[index]


def learn_dmp(latent, duration):
    """
    Learn a DMP from a latent trajectory.

    Parameters
    ----------
    latent : numpy.ndarray, shape (T, Q)
        Latent points of one demonstration, in time order.
    duration : float
        Seconds the demonstration takes.

    Returns
    -------
    latent_control.dmp.DMP

    """
    from latent_control.dmp import DMP
    t = np.linspace(0.0, float(duration), latent.shape[0])
    return DMP().fit(t, latent)


class TD0Controller:
    """
    The greedy soft-max look-ahead policy of a learnt value function, in latent units.

    The value function lives in the standardised coordinates of its training
    environment, ``s = (z - mean) / scale`` (stored in its ``meta``); this class
    converts, so :meth:`next_point` takes and returns latent points ``z``.

    Parameters
    ----------
    value_function : latent_control.rl.td0.ValueFunction

    """

    def __init__(self, value_function):
        meta = value_function.meta
        self.value_function = value_function
        self.mean = np.asarray(meta['mean'], dtype=float)
        self.scale = np.asarray(meta['scale'], dtype=float)
        self.actions = np.asarray(meta['actions'], dtype=float)
        self.dt = float(meta['dt'])
        self.beta = float(meta['beta'])

    def next_point(self, z):
        """
        Return the commanded latent point after the current one.

        Parameters
        ----------
        z : numpy.ndarray, shape (Q,)
            Current latent point.

        Returns
        -------
        numpy.ndarray, shape (Q,)

        """
        from latent_control.rl.policy import softmax_step
        s = (np.asarray(z, dtype=float) - self.mean) / self.scale
        s_next, _ = softmax_step(self.value_function, s, self.actions, self.dt, self.beta,
                                 greedy=True)
        return s_next * self.scale + self.mean


def td0_settings(params):
    """Return the keyword settings of ``train_td0`` given by the node parameters."""
    settings = {}
    for key in ('alpha', 'gamma', 'beta', 'dt'):
        if params[key] > 0:
            settings[key] = params[key]
    settings['tracking'] = params['tracking']
    return settings


def train_value_function(model, params):
    """
    Train TD(0) in simulation and return the best value function and a summary.

    Parameters
    ----------
    model : fitted GPLVM
        The latent space the learner acts in.
    params : dict
        Node parameters (``task``, ``episodes``, ``steps``, ``trials``, ``seed`` and
        the settings of :func:`td0_settings`).

    Returns
    -------
    value_function : latent_control.rl.td0.ValueFunction
    summary : dict

    """
    from latent_control.rl.tasks import make_task
    from latent_control.rl.training import evaluate_greedy, train_td0
    t0 = time.perf_counter()
    task = make_task(params['task'])
    result = train_td0(model, task, episodes=params['episodes'], steps=params['steps'],
                       trials=params['trials'], seed=params['seed'], learner='gplvm',
                       **td0_settings(params))
    best = 0
    if len(result.value_functions) > 1:
        rates = []
        for vf in result.value_functions:
            ev = evaluate_greedy(vf.weights, vf.grid, result.env, result.actions, task,
                                 n_starts=50, seed=params['seed'] + 7)
            rates.append(ev['success_rate'])
        best = int(np.argmax(rates))
    summary = {'task': task.name, 'episodes': params['episodes'], 'steps': params['steps'],
               'trials': params['trials'], 'success_rate': float(result.success_rate),
               'kept_trial': best, 'agent_steps': int(result.agent_steps),
               'train_seconds': round(float(result.seconds), 3),
               'seconds': round(time.perf_counter() - t0, 3)}
    return result.value_functions[best], summary


# ---------------------------------------------------------------------------- node
class PolicyNode(Node):
    """
    Latent-space controller: DMP or TD(0), with a variance gate (see the module doc).

    Parameters
    ----------
    **kwargs
        Forwarded to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).

    """

    def __init__(self, node_name='policy', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = p = declare_parameters(self, PARAMS)
        set_blas_threads(p['threads'])
        self.health = Health(self)
        self.model = None
        self.joint_map = None
        self.latent_map = None
        self.model_version = None
        self.model_stamp = None
        self.prior_variance = 1.0
        self.model_error = None
        self.controller = None  # TD0Controller
        self.value_error = None
        self.latest = None  # (z (Q,), stamp, receipt monotonic)
        self.goal = None
        self.run = None
        self.last_run = None
        self.last_train = None
        self._train_thread = None
        self.command_pub = self.create_publisher(JointState, 'latent_command', LATENT_QOS)
        self.create_subscription(JointState, 'latent_state', self._on_latent_state,
                                 LATENT_QOS)
        self.create_subscription(JointState, '~/goal', self._on_goal, 10)
        self.create_subscription(JointState, '~/latent_goal', self._on_latent_goal, 10)
        self.create_subscription(String, p['model_status_topic'], self._on_model_status,
                                 STATUS_QOS)
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/stop', self._on_stop)
        # answered when the worker thread is done (deferred): the node keeps running
        create_deferred_service(self, Trigger, '~/train', self._on_train)
        self._event_driven = p['trigger'] == 'latent_state'
        self._dt = 1.0 / p['rate']
        self._closed_loop = bool(p['closed_loop'])
        self._max_variance = float(p['max_variance'])
        self._relative = bool(p['variance_relative'])
        self._out = JointState()  # reused: every callback runs on one executor thread
        self._latent_states = None
        self._goal_tolerance = float(p['goal_tolerance'])
        if self._event_driven:
            # steps run in _on_latent_state; a slow timer only ends a run whose
            # latent_state stream stopped (timeout)
            self.timer = self.create_timer(0.1, self._check_timeout)
        else:
            self.timer = self.create_timer(self._dt, self._tick)
        self._load_model()
        if p['mode'] == 'td0':
            self._load_value_function()
        else:
            import latent_control.dmp  # noqa: F401 - import now, not in the first ~/start
        self._report()

    # ------------------------------------------------------------- files
    def _load_model(self):
        path = self.params['model_path']
        if not Path(path).exists():
            self.model_error = f'no model at {path} yet'
            return False
        try:
            stamp = os.path.getmtime(path)
            model = load_model(path)
            # metadata of the model file; the legacy side file only for older models
            names = stored_joint_names(model, path)
        except (OSError, ValueError, KeyError, RuntimeError) as exc:
            self.model_error = f'cannot load model {path}: {exc}'
            self.get_logger().error(self.model_error)
            return False
        q = int(model.latent_.shape[1])
        names = names or [f'joint_{i}' for i in range(np.asarray(model.mean_).shape[0])]
        self.model, self.joint_map, self.model_stamp = model, JointMap(names), stamp
        self.prior_variance = prior_variance(model)
        self.latent_map = JointMap(latent_names(q))
        self._latent_states = CachedExtractor(self.latent_map)
        self._out.name = list(self.latent_map.names)
        self.model_error = None
        self.get_logger().info(f'loaded model {path} (N={model.latent_.shape[0]}, Q={q})')
        return True

    def _load_value_function(self):
        from latent_control.rl.td0 import ValueFunction
        path = self.params['value_path']
        if not Path(path).exists():
            self.value_error = f'no value function at {path}: call ~/train'
            self.controller = None
            return False
        try:
            vf = ValueFunction.load(path, check_model=True)
            controller = TD0Controller(vf)
        except (OSError, ValueError, KeyError) as exc:
            self.value_error = f'cannot use value function {path}: {exc}'
            self.controller = None
            self.get_logger().warning(self.value_error)
            return False
        if self.model is not None and vf.dim != self.model.latent_.shape[1]:
            self.value_error = f'value function is {vf.dim}-D, the model ' \
                f'{self.model.latent_.shape[1]}-D'
            self.controller = None
            return False
        self.controller = controller
        self.value_error = None
        return True

    def _report(self, level=None, message=None):
        if level is None:
            if self.model_error and self.model is None:
                level, message = WARN, self.model_error
            elif self.run is not None:
                level, message = OK, f'running {self.params["mode"]}'
            else:
                level, message = OK, 'idle'
        fields = {
            'mode': self.params['mode'], 'running': self.run is not None,
            'model_loaded': self.model is not None, 'model_path': self.params['model_path'],
            'model_version': self.model_version, 'model_error': self.model_error,
            'value_function': self.controller is not None, 'value_error': self.value_error,
            'goal': None if self.goal is None else self.goal.tolist(),
            'last_run': self.last_run, 'last_train': self.last_train,
            'training': self._train_thread is not None and self._train_thread.is_alive(),
        }
        if self.run is not None:
            fields['run'] = self._run_summary(self.run)
        self.health.set(level, message, **fields)

    # ------------------------------------------------------------- inputs
    def _on_model_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            self.health.reject('model_status', 'not_json')
            return
        version = status.get('model_version')
        if not status.get('model_loaded') or version == self.model_version:
            return
        if status.get('model_path') and Path(status['model_path']).resolve() != \
                Path(self.params['model_path']).resolve():
            return
        stamp = status.get('model_stamp')
        if self.model is not None and stamp is not None and self.model_stamp is not None \
                and abs(stamp - self.model_stamp) < 1e-6:
            self.model_version = version  # the file already loaded
            self._report()
            return
        if self._load_model():
            self.model_version = version
            if self.params['mode'] == 'td0':
                self._load_value_function()
            self.get_logger().info(f'reloaded the model (version {version})')
        self._report()

    def _on_latent_state(self, msg):
        if self.latent_map is None:
            self.health.count('latent_state_without_model')
            return
        names = msg.name
        try:
            if len(names) != len(self.latent_map) and len(names) == len(msg.position):
                raise RejectedInput('wrong_dimension', f'{len(names)} latent axes for a '
                                    f'{len(self.latent_map)}-D model')
            z = self._latent_states.extract(names, msg.position)
        except RejectedInput as exc:
            self.health.reject('latent_state', exc.reason, exc.detail)
            return
        self.latest = (z, msg.header.stamp, time.monotonic())
        if self._event_driven and self.run is not None:
            self._tick()

    def _on_goal(self, msg):
        if self.model is None:
            self.health.reject('goal', 'no_model')
            return
        try:
            q = self.joint_map.extract(msg.name, msg.position)
        except RejectedInput as exc:
            self.health.reject('goal', exc.reason, exc.detail)
            return
        self.goal = self.model.encode(q, method=self.params['encoder'])[0]
        self.get_logger().info(f'goal posture encoded at {np.round(self.goal, 3).tolist()}')
        self._retarget()

    def _on_latent_goal(self, msg):
        if self.latent_map is None:
            self.health.reject('latent_goal', 'no_model')
            return
        try:
            if len(msg.name) != len(self.latent_map) and len(msg.name) == len(msg.position):
                raise RejectedInput('wrong_dimension', f'{len(msg.name)} latent axes')
            self.goal = self.latent_map.extract(msg.name, msg.position)
        except RejectedInput as exc:
            self.health.reject('latent_goal', exc.reason, exc.detail)
            return
        self._retarget()

    def _retarget(self):
        run = self.run
        if run is not None and run['mode'] == 'dmp':
            # a new goal during a run restarts the DMP where it is, at its velocity
            dmp = run['dmp']
            run['goal'] = self.goal.copy()
            dmp.reset(y0=run['last'], goal=run['goal'], tau=self.params['tau'],
                      v0=dmp.velocity)
        self._report()

    # ------------------------------------------------------------- control loop
    def _run_summary(self, run):
        elapsed = max(time.monotonic() - run['t0'], 1e-9)
        out = {'mode': run['mode'], 'ticks': run['ticks'], 'sent': run['sent'],
               'variance_rejections': run['rejected'], 'seconds': round(elapsed, 3),
               'loop_rate': round(run['ticks'] / elapsed, 2), 'reached': run['reached'],
               'start': run['start'].tolist()}
        if run.get('goal') is not None:
            out['goal'] = run['goal'].tolist()
        if run.get('distance') is not None:
            out['distance'] = float(run['distance'])
        return out

    def _check_timeout(self):
        """End the current run if it is past its timeout; return True if it ended."""
        run = self.run
        if run is not None and time.monotonic() - run['t0'] > run['timeout']:
            run['reached'] = bool(run.get('within', False))
            self._finish('timeout')
            return True
        return False

    def _tick(self):
        run = self.run
        if run is None:
            return
        run['ticks'] += 1
        dt = self._dt
        z_meas, stamp, _ = self.latest
        if run['mode'] == 'dmp':
            dmp = run['dmp']
            z_cmd = dmp.step(dt, y=z_meas if self._closed_loop else None)
            run['last'] = z_cmd
            diff = z_meas - run['goal']
            dist = math.sqrt(float(diff.dot(diff)))
            run['distance'] = dist
            done = dmp.time * dmp.tau >= dmp.duration_ and dist <= self._goal_tolerance
        else:
            z_from = z_meas if self._closed_loop else run['last']
            z_cmd = self.controller.next_point(z_from)
            y, _ = self.model.decode(z_from)
            task = run['task']
            dist = float(task.distance(task.task_space(task.effectors(y)))[0])
            run['distance'] = dist
            done = dist <= self.params['reach_fraction'] * task.success_radius
            run['within'] = dist <= task.success_radius
        if done:
            run['reached'] = True
            self._finish('reached')
            return
        if self._check_timeout():
            return
        var = float(self.model.decode(z_cmd)[1][0])
        if self._relative:
            var /= self.prior_variance
        if var > self._max_variance:
            run['rejected'] += 1
            self.health.count('variance_rejections')
            self.health.reject('latent_command', 'variance',
                               f'predictive variance {var:.3g} > {self._max_variance}')
            return
        out = self._out
        out.header.stamp = stamp
        out.position = float_array(z_cmd)
        self.command_pub.publish(out)
        if run['mode'] == 'td0':
            run['last'] = z_cmd
        run['sent'] += 1
        self.health.count('commands')

    def _finish(self, why):
        run, self.run = self.run, None
        summary = self._run_summary(run)
        summary['ended'] = why
        self.last_run = summary
        self.get_logger().info(f'run ended ({why}): {json.dumps(summary)}')
        self._report()

    # ------------------------------------------------------------- services
    def _on_start(self, request, response):
        p = self.params
        response.success = False
        if self.run is not None:
            response.message = 'already running; call ~/stop first'
            return response
        if self.model is None:
            response.message = f'no model: {self.model_error}'
            return response
        if p['mode'] == 'td0' and self.controller is None and not self._load_value_function():
            response.message = self.value_error
            return response
        if self.latest is None:
            response.message = 'no latent_state received yet (is the model node running?)'
            return response
        z0 = self.latest[0].copy()
        run = {'mode': p['mode'], 'ticks': 0, 'sent': 0, 'rejected': 0, 'reached': False,
               'start': z0, 't0': time.monotonic()}
        try:
            if p['mode'] == 'dmp':
                rows = demonstration_rows(getattr(self.model, 'sequences_', None),
                                          p['demo_index'])
                dmp = learn_dmp(np.asarray(self.model.latent_)[rows], p['duration'])
                goal = dmp.goal_.copy() if self.goal is None else self.goal.copy()
                dmp.reset(y0=z0, goal=goal, tau=p['tau'])
                run.update(dmp=dmp, goal=goal, last=z0,
                           timeout=p['timeout'] or 3.0 * p['duration'] / p['tau'] + 1.0)
            else:
                from latent_control.rl.tasks import make_task
                task = make_task(p['task'])
                timeout = p['timeout'] or task.steps * self.controller.dt + 1.0
                run.update(task=task, last=z0, timeout=timeout)
        except (ValueError, RuntimeError) as exc:
            response.message = str(exc)
            return response
        run['t0'] = time.monotonic()  # after the set-up: ticks start now
        self.run = run
        response.success = True
        response.message = json.dumps({'mode': p['mode'], 'start': z0.tolist(),
                                       'goal': run.get('goal', np.zeros(0)).tolist()})
        self._report()
        return response

    def _on_stop(self, request, response):
        if self.run is None:
            response.success = False
            response.message = 'not running'
            return response
        self._finish('stopped')
        response.success = True
        response.message = json.dumps(self.last_run)
        return response

    def _on_train(self, request, response):
        response.success = False
        if self._train_thread is not None and self._train_thread.is_alive():
            response.message = 'training is already running'
            return response
        if self.model is None:
            response.message = f'no model: {self.model_error}'
            return response
        params = dict(self.params)
        model = self.model
        answer = Deferred()

        def work():
            try:
                vf, summary = train_value_function(model, params)
                vf.save(params['value_path'], model_path=params['model_path'])
                result = summary
            except Exception as exc:  # noqa: B902 - report any training failure
                result = exc
            # loaded and answered on the executor thread, like every other callback
            call_on_executor(self, self._train_done, result, response, answer)

        self._train_thread = threading.Thread(target=work, name='policy-train', daemon=True)
        self._train_thread.start()
        self._report(OK, 'training')
        return answer

    def _train_done(self, result, response, answer):
        self._train_thread.join()
        if isinstance(result, Exception):
            response.message = f'training failed: {type(result).__name__}: {result}'
            self._report(ERROR, response.message)
            answer.answer(response)
            return
        self.last_train = result
        self._load_value_function()
        self._report()
        response.success = True
        response.message = json.dumps(result)
        answer.answer(response)


def main(args=None):
    """Run the policy node (console script ``policy``)."""
    return run_node(PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
