"""sim_driver against a real ROS 2 graph: tracking, rejections, timeout, reset, rate."""

import json
import time

from geometry_msgs.msg import PoseArray
from latent_control.config_files import config_file
from latent_control.nodes.health import STATUS_QOS
from latent_control.nodes.messages import COMMAND_QOS, joint_state
from latent_control.nodes.sim_driver import SimDriverNode
from latent_control.robots import make_robot
from latent_control.robots.tracking import settle_time
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.ros

ARMS = ['left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow']
HOME = np.array([0.1, 0.5, -0.2, 1.0, 0.3, -0.6, 0.2])


def _driver(ctx, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ctx.add_node(SimDriverNode(context=ctx.context, parameter_overrides=overrides))


def _status(ctx, predicate=lambda s: True, timeout=5.0):
    msg = ctx.wait_for_message('/sim_driver/status', String, timeout=timeout, qos=STATUS_QOS,
                               predicate=lambda m: predicate(json.loads(m.data)))
    return json.loads(msg.data)


def _commander(ctx):
    pub = ctx.publisher('joint_command', JointState, COMMAND_QOS)
    ctx.wait_for_subscribers(pub, 1, timeout=5.0)
    return pub


def _positions(msg):
    return dict(zip(msg.name, msg.position))


@pytest.mark.parametrize('response, tau', [('first_order', 0.1), ('second_order', 0.07)])
def test_step_command_tracked_within_documented_time(ros_context, response, tau):
    ctx = ros_context
    _driver(ctx, robot='bimanual_arms', time_constant=tau, initial_positions=[0.0] * 4,
            command_timeout=0.0, response=response)
    states = ctx.collect('joint_states', JointState)
    states.wait_for(5, timeout=5.0)
    pub = _commander(ctx)
    t0 = time.monotonic()
    pub.publish(joint_state(ARMS, [0.5, -0.5, 1.0, 0.25]))
    target = np.array([0.5, -0.5, 1.0, 0.25])
    documented = settle_time(tau, response, 0.99)   # 0.46 s for both

    def reached(m):
        return np.all(np.abs(np.array(m.position) - target) <= 0.01 * np.abs(target))
    states.wait_for(1, timeout=3.0, predicate=reached)
    t_reached = states.receipt_times[next(i for i, m in enumerate(states.snapshot())
                                          if reached(m))] - t0
    # Tracked within the documented time (plus one tick and transport latency), and
    # not instantly: a first/second-order response, not a jump.
    assert t_reached < documented + 0.15
    assert t_reached > 0.6 * documented
    # Monotone (no overshoot) for each joint after the command.
    after = np.array([m.position for m in states.snapshot()
                      if np.any(np.array(m.position) != 0.0)])
    assert np.all(np.diff(after * np.sign(target), axis=0) >= -1e-12)


def test_bad_commands_rejected_counted_node_keeps_running(ros_context):
    ctx = ros_context
    _driver(ctx, robot='bimanual_arms', initial_positions=[0.0] * 4)
    states = ctx.collect('joint_states', JointState)
    states.wait_for(3, timeout=5.0)
    pub = _commander(ctx)
    bad = [
        joint_state(ARMS, [np.nan, 0.0, 0.0, 0.0]),                  # non-finite
        joint_state(['left_shoulder', 'tail'], [0.1, 0.2]),           # unknown name
        joint_state(ARMS, [0.1, 0.2]),                                # length mismatch
        joint_state(ARMS[:1], [np.inf]),                              # non-finite
    ]
    # Streamed commands keep only the newest message (COMMAND_QOS depth 1): send the bad
    # ones one at a time, each after the previous one was counted.
    for count, msg in enumerate(bad, start=1):
        pub.publish(msg)
        status = _status(ctx, lambda s, n=count: s['rejected_total'] >= n)
    assert status['rejected_total'] == 4
    assert status['rejections'] == {'joint_command:non_finite': 2,
                                    'joint_command:unknown_name': 1,
                                    'joint_command:length_mismatch': 1}
    # Nothing moved, and the node still publishes and tracks a good (partial) command.
    assert np.allclose(states.snapshot()[-1].position, 0.0)
    states.clear()
    pub.publish(joint_state(['right_elbow'], [0.3]))
    msg = states.wait_for(1, timeout=3.0, predicate=lambda m: m.position[3] > 0.29)[-1]
    assert np.allclose(msg.position[:3], 0.0)
    status = _status(ctx, lambda s: s['counters']['commands'] >= 1)
    assert status['rejected_total'] == 4


def test_holds_after_command_timeout(ros_context):
    ctx = ros_context
    # Slow response (tau = 2 s), timeout 0.3 s: the arm stops well short of the target.
    _driver(ctx, robot='bimanual_arms', time_constant=2.0, command_timeout=0.3,
            initial_positions=[0.0] * 4)
    states = ctx.collect('joint_states', JointState)
    states.wait_for(2, timeout=5.0)
    pub = _commander(ctx)
    pub.publish(joint_state(ARMS, [1.0] * 4))
    status = _status(ctx, lambda s: s['state'] == 'holding' and s['counters']['timeouts'] >= 1)
    assert status['level'] == 'warn'
    states.clear()
    held = states.wait_for(20, timeout=3.0)
    pos = np.array([m.position for m in held])
    assert np.all(pos > 0.05) and np.all(pos < 0.5)     # moved, then stopped short
    assert np.ptp(pos, axis=0).max() < 1e-9             # and holds still


def test_reset_end_effectors_and_clamping(ros_context):
    ctx = ros_context
    robot = make_robot('lwr')
    _driver(ctx, robot='lwr', time_constant=0.02)
    states = ctx.collect('joint_states', JointState)
    effs = ctx.collect('/sim_driver/end_effectors', PoseArray)
    states.wait_for(2, timeout=5.0)
    first = np.array(states.snapshot()[0].position)
    assert np.allclose(first, robot.home, atol=1e-9)
    pub = _commander(ctx)
    pub.publish(joint_state(['lwr_joint_2', 'lwr_joint_4'], [5.0, 0.3]))   # 5 rad > limit
    msg = states.wait_for(1, timeout=3.0,
                          predicate=lambda m: abs(m.position[3] - 0.3) < 1e-6
                          and abs(m.position[1] - robot.upper[1]) < 1e-6)[-1]
    q = np.array(msg.position)
    assert q[1] == pytest.approx(robot.upper[1])                          # clamped
    status = _status(ctx, lambda s: s['counters']['clamped'] >= 1)
    assert status['rejected_total'] == 0
    eff = effs.wait_for(1, timeout=3.0, predicate=lambda m: np.isclose(
        m.poses[0].position.z, robot.pose(q)[0][2], atol=1e-6))[-1]
    assert len(eff.poses) == 1
    p = eff.poses[0].position
    assert np.allclose([p.x, p.y, p.z], robot.pose(q)[0], atol=1e-6)
    ok, message = ctx.call_trigger('/sim_driver/reset', timeout=5.0)
    assert ok and 'lwr_joint_1' in message
    states.clear()
    msg = states.wait_for(1, timeout=3.0)[-1]
    assert np.allclose(msg.position, robot.home, atol=1e-9)


def test_console_script_publishes_at_configured_rate(launch_node, ros_context):
    ctx = ros_context
    states = ctx.collect('joint_states', JointState)
    proc = launch_node('sim_driver', params_file=config_file('sim_driver_lwr.yaml'),
                       params={'rate': 50.0, 'noise_std': 0.001,
                               'initial_positions': HOME.tolist()})
    states.wait_for(5, timeout=15.0)
    states.clear()
    time.sleep(1.5)
    times = np.array(list(states.receipt_times))
    msgs = states.snapshot()
    assert proc.alive(), proc.output()
    assert msgs[0].name == [f'lwr_joint_{i}' for i in range(1, 8)]
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert rate == pytest.approx(50.0, rel=0.15)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
    assert np.median(np.diff(stamps)) == pytest.approx(0.02, rel=0.1)
    # Sensor noise is on: positions jitter around the initial posture by about 1 mrad.
    pos = np.array([m.position for m in msgs])
    assert np.allclose(pos.mean(axis=0), HOME, atol=0.001)
    assert 0.0003 < pos.std(axis=0).mean() < 0.003
    assert 'simulating lwr' in proc.output()
    # A bad command is logged (throttled warning) by the process, which keeps running.
    pub = _commander(ctx)
    pub.publish(joint_state(['lwr_joint_1'], [float('nan')]))
    proc.wait_for_output('rejected message on joint_command: non_finite', timeout=5.0)
    states.clear()
    states.wait_for(5, timeout=5.0)
    assert proc.alive()
