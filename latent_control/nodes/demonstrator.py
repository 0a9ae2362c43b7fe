"""
``demonstrator``: a scripted teacher that drives ``sim_driver`` through a task's demonstrations.

The simulated stand-in for kinaesthetic teaching. For the chosen ``task`` (see
:mod:`latent_control.demonstrations`) it

- in ``keyframes`` mode, sends each posture on ``joint_command``, waits until
  ``joint_states`` is within ``tolerance`` of it (at most ``settle_timeout`` s), then
  calls the recorder's ``capture`` service;
- in ``sequences`` mode, moves to the first posture of each sequence, calls the
  recorder's ``start``, streams the sequence's postures at ``rate`` Hz, waits for the
  last one to be reached and calls ``stop``.

``mode: auto`` picks ``sequences`` for the DLR sets (``lwr_alpha``, ``lwr_position``)
and ``keyframes`` for the others. Targets are clamped to the robot's joint limits
first (the top of the thesis alpha range leaves them; the log says so).

Recorder: services ``<recorder>/capture``, ``<recorder>/start``, ``<recorder>/stop``
(``std_srvs/Trigger``; ``recorder`` parameter, default ``'recorder'``, remappable).
``use_recorder``: ``auto`` uses it if it appears within ``recorder_wait`` s, ``true``
requires it, ``false`` only drives.

One log line per posture or sequence; exits 0 after the last one (1 if the driver
never appears, a required recorder is missing, or, with ``strict``, a posture was not
reached or a recorder call failed).

The driving logic is :class:`DemonstratorNode`'s state machine, advanced by a timer
(no blocking calls in callbacks), so tests spin it in-process next to a simulated
driver and watch :attr:`DemonstratorNode.finished`.
"""

import sys
import time

from latent_control.demonstrations import make_demonstrations, ROBOT_OF_TASK, TASKS
from latent_control.nodes.health import ERROR, Health, OK, WARN
from latent_control.nodes.messages import COMMAND_QOS, joint_state, JOINT_STATES_QOS
from latent_control.nodes.parameters import declare_parameters, Param
from latent_control.robots import make_robot
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

PARAMETERS = (
    Param('task', 'bimanual_arms', 'demonstration set to teach', choices=TASKS),
    Param('n', 0, 'number of postures (keyframes) or sequences to teach; 0: all', minimum=0),
    Param('seed', 0, 'seed of the demonstration sampler'),
    Param('samples', 20, 'postures per sequence of the DLR sets', minimum=2),
    Param('mode', 'auto', 'keyframes, sequences, or auto (sequences if the task has them)',
          choices=('auto', 'keyframes', 'sequences')),
    Param('rate', 10.0, 'sequences: postures streamed per second, Hz', minimum=0.1),
    Param('tolerance', 0.01, 'posture reached when every joint is this close, rad',
          minimum=0.0),
    Param('settle_timeout', 5.0, 'give up waiting for a posture after this long, s',
          minimum=0.0),
    Param('driver_timeout', 20.0, 'wait this long for joint_states from the driver, s',
          minimum=0.0),
    Param('recorder', 'recorder', 'namespace of the recorder services'),
    Param('use_recorder', 'auto', 'auto, true or false', choices=('auto', 'true', 'false')),
    Param('recorder_wait', 3.0, 'auto: wait this long for the recorder services, s',
          minimum=0.0),
    Param('service_timeout', 10.0, 'wait this long for a recorder answer, s', minimum=0.1),
    Param('strict', False, 'exit 1 if a posture is not reached or a recorder call fails'),
    Param('tick', 50.0, 'state-machine rate, Hz', minimum=1.0),
)


def _fmt(values, unit=''):
    return '(' + ', '.join(f'{v:.3f}' for v in values) + ')' + unit


class DemonstratorNode(Node):
    """
    Drive a simulated robot through demonstration postures (see the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``'demonstrator'``.
    **kwargs
        Forwarded to ``rclpy.node.Node`` (``context=``, ``parameter_overrides=``, ...).

    Attributes
    ----------
    finished : bool
        True once the run is over (success or failure).
    exit_code : int
        0 on success (see the module docstring).
    results : list of dict
        One entry per posture / sequence: index, reached, error, seconds, recorded.

    """

    def __init__(self, node_name='demonstrator', **kwargs):
        super().__init__(node_name, **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.params = p
        self.demos = make_demonstrations(p['task'], seed=p['seed'], n=p['n'] or None,
                                         samples=p['samples'])
        self.robot = make_robot(ROBOT_OF_TASK[p['task']])
        self.mode = p['mode']
        if self.mode == 'auto':
            self.mode = 'sequences' if self.demos.sequences is not None else 'keyframes'
        if self.mode == 'sequences':
            seq = self.demos.sequences
            if seq is None:
                # A keyframe set taught as one continuous sequence through its postures.
                seq = np.zeros(len(self.demos.Y), dtype=int)
            self.items = [self.demos.Y[seq == k] for k in range(int(seq.max()) + 1)]
        else:
            self.items = [y[None, :] for y in self.demos.Y]
        self.names = list(self.demos.joint_names)
        self.finished = False
        self.exit_code = 0
        self.results = []
        self.measured = None
        self._index = 0
        self._phase = 'wait_driver'
        self._phase_start = time.monotonic()
        self._future = None
        self._recorder = None
        self._seen_names = None
        self._start_time = time.monotonic()

        self.health = Health(self)
        self.cmd_pub = self.create_publisher(JointState, 'joint_command', COMMAND_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_state, JOINT_STATES_QOS)
        ns = p['recorder'].rstrip('/')
        self._recorder_clients = {
            name: self.create_client(Trigger, f'{ns}/{name}')
            for name in ('capture', 'start', 'stop')}
        self.timer = self.create_timer(1.0 / p['tick'], self._on_tick)
        self.health.set(OK, 'waiting for the driver', task=p['task'], mode=self.mode,
                        total=len(self.items), done=0)
        unit = 'sequences' if self.mode == 'sequences' else 'postures'
        self.get_logger().info(
            f'teaching {len(self.items)} {unit} of task {p["task"]} ({self.robot.name}, '
            f'{len(self.names)} joints) in {self.mode} mode; tolerance {p["tolerance"]:g}, '
            f'settle timeout {p["settle_timeout"]:g} s')

    # ---------------------------------------------------------------- helpers
    def _on_state(self, msg):
        if len(msg.name) != len(msg.position):
            return
        lookup = dict(zip(msg.name, msg.position))
        self._seen_names = list(msg.name)
        if all(n in lookup for n in self.names):
            self.measured = np.array([lookup[n] for n in self.names], dtype=float)

    def _set_phase(self, phase):
        self._phase = phase
        self._phase_start = time.monotonic()

    def _elapsed(self):
        return time.monotonic() - self._phase_start

    def _send(self, posture):
        self.cmd_pub.publish(joint_state(self.names, posture,
                                         stamp=self.get_clock().now().to_msg()))

    def _error(self, target):
        return float(np.max(np.abs(self.measured - target)))

    def _clamp(self, postures):
        clamped = np.clip(postures, self.robot.lower, self.robot.upper)
        return clamped, bool(np.any(clamped != postures))

    def _finish(self, code, message):
        if self.finished:
            return
        self.finished = True
        self.exit_code = code
        level = OK if code == 0 else ERROR
        self.health.set(level, message, done=len(self.results))
        (self.get_logger().info if code == 0 else self.get_logger().error)(message)

    def _call(self, name):
        client = self._recorder_clients[name]
        self._future = client.call_async(Trigger.Request())
        self._call_name = name
        self._call_start = time.monotonic()

    def _call_result(self):
        """Return None while pending, else ``(success, message)``."""
        future = self._future
        if future.done():
            self._future = None
            try:
                response = future.result()
            except Exception as exc:  # noqa: B902 - a failed call is reported, not raised
                return False, f'call failed: {exc}'
            return bool(response.success), response.message
        if time.monotonic() - self._call_start > self.params['service_timeout']:
            future.cancel()
            self._future = None
            return False, f'no answer within {self.params["service_timeout"]:g} s'
        return None

    def _describe(self, posture):
        eff = self.robot.end_effectors(posture)
        if self.robot.name == 'lwr':
            return f'flange at {_fmt(eff[0], " m")}'
        return f'left hand {_fmt(eff[0, :2])}, right hand {_fmt(eff[1, :2], " m")}'

    # ---------------------------------------------------------- state machine
    def _on_tick(self):
        if self.finished:
            return
        handler = getattr(self, '_tick_' + self._phase)
        handler()

    def _tick_wait_driver(self):
        if self.measured is not None and self.cmd_pub.get_subscription_count() > 0:
            self.get_logger().info('driver is up: joint_states received, joint_command matched')
            self._set_phase('wait_recorder')
            return
        if self._elapsed() > self.params['driver_timeout']:
            limit = f'{self.params["driver_timeout"]:g} s'
            if self._seen_names is not None and self.measured is None:
                why = (f'joint_states carries joints {self._seen_names}, but task '
                       f'{self.params["task"]} needs {self.names} (wrong robot?)')
            elif self.measured is None:
                why = f'no joint_states within {limit} (is sim_driver running?)'
            else:
                why = f'no subscriber on joint_command within {limit}'
            self._finish(1, why)

    def _needed_services(self):
        return ('capture',) if self.mode == 'keyframes' else ('start', 'stop')

    def _tick_wait_recorder(self):
        use = self.params['use_recorder']
        if use == 'false':
            self._recorder = False
        else:
            ready = all(self._recorder_clients[s].service_is_ready()
                        for s in self._needed_services())
            limit = self.params['recorder_wait'] if use == 'auto' else \
                self.params['driver_timeout']
            if ready:
                self._recorder = True
            elif self._elapsed() > limit:
                if use == 'true':
                    self._finish(1, f'recorder services {self._needed_services()} under '
                                    f'{self.params["recorder"]!r} not available')
                    return
                self._recorder = False
            else:
                return
        if self._recorder:
            services = ', '.join(f'{self.params["recorder"]}/{s}'
                                 for s in self._needed_services())
            self.get_logger().info(f'recorder found: calling {services}')
        else:
            self.get_logger().info('no recorder: only driving')
        self._begin_item()

    def _begin_item(self):
        if self._index >= len(self.items):
            self._summary()
            return
        target, clamped = self._clamp(self.items[self._index])
        self._targets = target
        self._clamped = clamped
        self._item_start = time.monotonic()
        self._recorded = None
        self._send(target[0])
        self._set_phase('move')

    def _tick_move(self):
        """Move to the item's first posture (keyframes: the posture itself)."""
        target = self._targets[0]
        if self._error(target) <= self.params['tolerance']:
            self._reached_first = True
            self._after_first()
        elif self._elapsed() > self.params['settle_timeout']:
            self._reached_first = False
            self._after_first()
        else:
            self._send(target)   # keep commanding: the driver holds after its timeout

    def _after_first(self):
        if self.mode == 'keyframes':
            if self._recorder and self._reached_first:
                self._call('capture')
                self._set_phase('recorder_call')
                self._next_phase = 'done_item'
            else:
                self._done_item()
        elif self._recorder:
            self._call('start')
            self._set_phase('recorder_call')
            self._next_phase = 'stream'
        else:
            self._start_stream()

    def _tick_recorder_call(self):
        result = self._call_result()
        if result is None:
            return
        ok, message = result
        name = self._call_name
        if not ok:
            self.get_logger().warning(f'recorder {name} failed: {message}')
        if name == 'stop' or name == 'capture':
            self._recorded = (ok, message)
        elif name == 'start':
            self._start_reply = (ok, message)
        if self._next_phase == 'stream':
            self._start_stream()
        else:
            self._done_item()

    def _start_stream(self):
        self._stream_k = 1
        self._stream_next = time.monotonic() + 1.0 / self.params['rate']
        self._set_phase('stream')

    def _tick_stream(self):
        now = time.monotonic()
        if self._stream_k < len(self._targets):
            if now >= self._stream_next:
                self._send(self._targets[self._stream_k])
                self._stream_k += 1
                self._stream_next += 1.0 / self.params['rate']
            return
        self._set_phase('settle_last')

    def _tick_settle_last(self):
        target = self._targets[-1]
        reached = self._error(target) <= self.params['tolerance']
        if reached or self._elapsed() > self.params['settle_timeout']:
            self._reached_last = reached
            if self._recorder:
                self._call('stop')
                self._set_phase('recorder_call')
                self._next_phase = 'done_item'
            else:
                self._done_item()
        else:
            self._send(target)

    def _done_item(self):
        k = self._index
        seconds = time.monotonic() - self._item_start
        target = self._targets[-1]
        error = self._error(target)
        reached = self._reached_first if self.mode == 'keyframes' else \
            (self._reached_first and self._reached_last)
        recorded = self._recorded
        entry = {'index': k, 'reached': bool(reached), 'error': error,
                 'seconds': round(seconds, 3), 'clamped': self._clamped,
                 'recorded': None if recorded is None else bool(recorded[0])}
        self.results.append(entry)
        total = len(self.items)
        if self.mode == 'keyframes':
            what = f'posture {k}: {self._describe(target)}'
        else:
            label = self._sequence_label(k)
            what = (f'sequence {k}{label}: {len(self._targets)} postures streamed at '
                    f'{self.params["rate"]:g} Hz')
        limit = f'{self.params["settle_timeout"]:g} s'
        if self.mode == 'keyframes':
            status = f'reached in {seconds:.2f} s' if reached else f'NOT reached within {limit}'
        else:
            status = f'done in {seconds:.2f} s, ' + (
                'first and last postures reached' if reached else
                'first posture NOT reached' if not self._reached_first else
                f'last posture NOT reached within {limit}')
        line = f'[{k + 1}/{total}] {what}; {status} (max error {error:.4f})'
        if self._clamped:
            line += ', clamped to joint limits'
        if recorded is not None:
            line += f'; recorder: {"ok" if recorded[0] else "FAILED"} ({recorded[1]})'
        elif self._recorder and not reached and self.mode == 'keyframes':
            line += '; not captured'
        (self.get_logger().info if reached else self.get_logger().warning)(line)
        self.health.set(OK if reached else WARN, line, publish=True, done=len(self.results))
        self._index += 1
        self._begin_item()

    def _sequence_label(self, k):
        info = self.demos.info
        if self.demos.task == 'lwr_alpha':
            return f' (alpha {info["alphas"][k]:.1f} rad)'
        if self.demos.task == 'lwr_position':
            return f' (start y {info["start_points"][k][1]:+.3f} m)'
        return ''

    def _summary(self):
        n = len(self.results)
        reached = sum(r['reached'] for r in self.results)
        recorded = sum(1 for r in self.results if r['recorded'])
        failed_calls = sum(1 for r in self.results if r['recorded'] is False)
        seconds = time.monotonic() - self._start_time
        message = (f'done: {reached}/{n} reached, {recorded} recorded, '
                   f'{failed_calls} recorder failures, {seconds:.1f} s')
        bad = (reached < n or failed_calls > 0) and self.params['strict']
        self._finish(1 if bad else 0, message)


def main(args=None):
    """Run the ``demonstrator`` executable; return its exit code."""
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    code = 0
    try:
        node = DemonstratorNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.finished:
            executor.spin_once(timeout_sec=0.1)
        code = node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except Exception as exc:  # noqa: B902 - report a start-up failure, exit 1
        if node is not None:
            raise
        print(f'[demonstrator] failed to start: {exc}', file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    raise SystemExit(main())
