"""
``sim_driver``: a simulated robot that tracks joint commands and publishes joint states.

Topics and services (names relative, remappable):

- subscribes ``joint_command`` (``sensor_msgs/JointState``, reliable): position
  targets by joint name; a subset of the joints is allowed. Messages with unknown or
  duplicate names, mismatched ``name``/``position`` lengths, NaN/inf or no names are
  rejected, counted (``~/status`` JSON ``rejections``, ``/diagnostics``) and logged
  with a throttled warning. Targets beyond the limits are clamped (counter
  ``clamped``).
- publishes ``joint_states`` (sensor-data QoS) at ``rate`` Hz, with positions (plus
  ``noise_std`` Gaussian noise), velocities, in the robot's joint order;
- publishes ``~/end_effectors`` (``geometry_msgs/PoseArray``, frame ``frame_id``):
  forward-kinematics positions of the hands / flange (flange orientation for ``lwr``),
  at every ``end_effector_decimation``-th tick;
- service ``~/reset`` (``std_srvs/Trigger``): back to ``initial_positions`` at rest;
- ``/diagnostics`` and ``~/status`` (JSON: state ``tracking`` / ``holding``, counters,
  rejections, ``max_error`` to the target, ``ticks``: joint_states published so far;
  both fields are read when the status is published, once a second).

Response (:mod:`latent_control.robots.tracking`): ``first_order`` (default) reaches
99 % of a step after ``4.61 time_constant`` (0.46 s at the default 0.1 s);
``second_order`` (critically damped) after ``6.64 time_constant``. When no command
arrives for ``command_timeout`` seconds (0 disables), the joints hold where they are.
"""

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray
from latent_control.joint_map import JointMap, RejectedInput
from latent_control.nodes.health import Health, OK, WARN
from latent_control.nodes.messages import CachedExtractor, COMMAND_QOS, float_array, \
    JOINT_STATES_QOS
from latent_control.nodes.parameters import declare_parameters, Param
from latent_control.nodes.runner import run_node
from latent_control.robots import make_robot, ROBOTS
from latent_control.robots.tracking import RESPONSES, settle_time, TrackingPlant
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

PARAMETERS = (
    Param('robot', 'bimanual_arms', 'simulated robot', choices=tuple(ROBOTS), read_only=True),
    Param('rate', 100.0, 'joint_states publishing and simulation rate, Hz', minimum=1.0),
    Param('time_constant', 0.1, 'tracking time constant tau, s', minimum=1e-3),
    Param('response', 'first_order', 'tracking model: first_order or second_order',
          choices=RESPONSES),
    Param('initial_positions', [], 'start/reset posture in joint order (empty: robot home)',
          element_type=float),
    Param('noise_std', 0.0, 'std of Gaussian sensor noise on joint_states, joint units',
          minimum=0.0),
    Param('command_timeout', 1.0, 'hold position when no command for this long, s (0: never)',
          minimum=0.0),
    Param('seed', 0, 'seed of the sensor noise'),
    Param('frame_id', 'world', 'frame of joint_states headers and ~/end_effectors'),
    Param('end_effector_decimation', 1, 'publish ~/end_effectors every n-th tick', minimum=1),
)


def _quaternion(rotation):
    """Return the unit quaternion (x, y, z, w) of a rotation matrix (3, 3)."""
    m = rotation
    trace = np.trace(m)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = np.zeros(4)
    q[i] = 0.25 * s
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    q[3] = (m[k, j] - m[j, k]) / s
    return tuple(q)


class SimDriverNode(Node):
    """
    The simulated robot driver (see the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``'sim_driver'``.
    **kwargs
        Forwarded to ``rclpy.node.Node`` (``context=``, ``parameter_overrides=``, ...).

    """

    def __init__(self, node_name='sim_driver', **kwargs):
        super().__init__(node_name, **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.params = p
        self.robot = make_robot(p['robot'])
        self.joints = JointMap(self.robot.joint_names)
        initial = np.asarray(p['initial_positions'], dtype=float)
        if initial.size == 0:
            initial = self.robot.home
        elif initial.shape != (len(self.joints),):
            raise ValueError(
                f'parameter initial_positions must have {len(self.joints)} values '
                f'({self.robot.joint_names}), got {initial.size}')
        self.plant = TrackingPlant(self.robot.lower, self.robot.upper, initial,
                                   time_constant=p['time_constant'], response=p['response'])
        self.rng = np.random.default_rng(p['seed'])
        self.period = 1.0 / p['rate']
        self.state = 'holding'
        self._tick = 0
        # hot-path state: parameters read once, times as integer nanoseconds of the node
        # clock, one reused joint_states message (every callback runs on one thread)
        self._clock = self.get_clock()
        self._last_command_ns = None
        self._last_tick_ns = None
        self._max_dt = 5.0 * self.period
        self._timeout = p['command_timeout']
        self._noise_std = p['noise_std']
        self._decimation = p['end_effector_decimation']
        self._commands = CachedExtractor(self.joints, allow_subset=True)
        self._state_msg = JointState()
        self._state_msg.header.frame_id = p['frame_id']
        self._state_msg.name = list(self.robot.joint_names)
        # max_error is computed when the status is published, not at every tick
        self.health = Health(self, refresh=self._refresh_status)
        self.health.counters.update({'commands': 0, 'clamped': 0, 'resets': 0, 'timeouts': 0})
        self.state_pub = self.create_publisher(JointState, 'joint_states', JOINT_STATES_QOS)
        self.eff_pub = self.create_publisher(PoseArray, '~/end_effectors', 10)
        self.create_subscription(JointState, 'joint_command', self._on_command, COMMAND_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.timer = self.create_timer(self.period, self._on_tick)
        settle = settle_time(p['time_constant'], p['response'], 0.99)
        self.health.set(OK, 'holding', robot=self.robot.name, state=self.state,
                        joints=self.robot.joint_names, response=p['response'],
                        settle_time_99=round(settle, 4), max_error=0.0)
        self.get_logger().info(
            f'simulating {self.robot.name} ({len(self.joints)} joints) at {p["rate"]:g} Hz, '
            f'{p["response"]} tau={p["time_constant"]:g} s (99 % of a step in {settle:.3f} s)')

    # ------------------------------------------------------------------ inputs
    def _on_command(self, msg):
        try:
            target = self._commands.extract(msg.name, msg.position)
        except RejectedInput as exc:
            self.health.reject('joint_command', exc.reason, exc.detail)
            return
        clamped = self.plant.set_target(target)
        self.health.count('commands')
        if clamped.any():
            self.health.count('clamped')
        self._last_command_ns = self._clock.now().nanoseconds
        if self.state != 'tracking':
            self.state = 'tracking'
            self.health.set(OK, 'tracking', state=self.state)

    def _on_reset(self, request, response):
        self.plant.reset()
        self._last_command_ns = None
        self.state = 'holding'
        self.health.count('resets')
        self.health.set(OK, 'reset to initial positions', state=self.state)
        response.success = True
        response.message = 'reset to ' + ', '.join(
            f'{n}={v:.3f}' for n, v in zip(self.robot.joint_names, self.plant.position))
        return response

    # -------------------------------------------------------------------- tick
    def _on_tick(self):
        now = self._clock.now().nanoseconds
        if self._last_tick_ns is None:
            dt = self.period
        else:
            dt = min(max((now - self._last_tick_ns) * 1e-9, 0.0), self._max_dt)
        self._last_tick_ns = now
        timeout = self._timeout
        if (self.state == 'tracking' and timeout > 0 and self._last_command_ns is not None
                and (now - self._last_command_ns) * 1e-9 > timeout):
            self.plant.hold()
            self.state = 'holding'
            self.health.count('timeouts')
            self.health.set(WARN, f'no command for {timeout:g} s: holding position',
                            state=self.state)
        self.plant.step(dt)
        msg = self._state_msg
        sec, nanosec = divmod(now, 1_000_000_000)
        msg.header.stamp.sec = sec
        msg.header.stamp.nanosec = nanosec
        msg.position = float_array(self.plant.measure(self.rng, self._noise_std))
        msg.velocity = float_array(self.plant.velocity)
        self.state_pub.publish(msg)
        if self._tick % self._decimation == 0:
            self.eff_pub.publish(self._end_effectors(Time(sec=sec, nanosec=nanosec)))
        self._tick += 1

    def _refresh_status(self):
        self.health.fields['max_error'] = float(
            np.max(np.abs(self.plant.target - self.plant.position)))
        self.health.fields['ticks'] = self._tick

    def _end_effectors(self, stamp):
        array = PoseArray()
        array.header.stamp = stamp
        array.header.frame_id = self.params['frame_id']
        if hasattr(self.robot, 'pose'):
            flange, rotation = self.robot.pose(self.plant.position)
            positions = flange[None, :]
        else:
            positions = self.robot.end_effectors(self.plant.position)
            rotation = np.eye(3)
        quat = _quaternion(rotation)
        for pos in positions:
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in pos)
            (pose.orientation.x, pose.orientation.y, pose.orientation.z,
             pose.orientation.w) = (float(v) for v in quat)
            array.poses.append(pose)
        return array


def main(args=None):
    """Run the ``sim_driver`` executable."""
    return run_node(SimDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
