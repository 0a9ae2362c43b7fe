"""Tests of the policy node: service answers, DMP runs, goals, variance gate, reload, TD(0)."""

import json

from harness import wait_until
from latent_control.dataset import Dataset
from latent_control.nodes.health import STATUS_QOS
from latent_control.nodes.messages import joint_state
from latent_control.nodes.model import fit_model, ModelNode
from latent_control.nodes.policy import demonstration_rows, PolicyNode
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.ros
NAMES = ['q1', 'q2', 'q3', 'q4']
LATENT = ['latent_0', 'latent_1']


def _sequences_dataset(path, n_seq=4, length=25):
    """Upward-like movements: sequences along one latent direction, offset in another."""
    data = Dataset(NAMES)
    for s in range(n_seq):
        data.begin_sequence()
        for t in np.linspace(0.0, 1.0, length):
            u, v = 2 * t - 1, 0.4 * s - 0.6
            data.append_frame([np.sin(u), np.cos(u) * v, 0.5 * v + 0.2 * u, u * v],
                              stamp=s * 10 + t)
        data.end_sequence()
    data.save(path)
    return data
    return data


def _params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def _status(ctx, name, predicate=None, timeout=10.0):
    msg = ctx.wait_for_message(f'/{name}/status', String, timeout=timeout, qos=STATUS_QOS,
                               predicate=lambda m: predicate is None
                               or predicate(json.loads(m.data)))
    return json.loads(msg.data)


class _Echo:
    """Perfect tracking: every latent_command comes back as latent_state."""

    def __init__(self, ctx, start):
        self.pub = ctx.publisher('latent_state', JointState, 10)
        self.sub = ctx.helper.create_subscription(JointState, 'latent_command', self._on, 10)
        self.start = list(start)

    def _on(self, msg):
        self.pub.publish(msg)

    def publish_start(self):
        self.pub.publish(joint_state(LATENT, self.start))


def _fit(ctx, tmp_path, **params):
    values = {'dataset_path': str(tmp_path / 'data.npz'),
              'model_path': str(tmp_path / 'model.npz'), 'max_iter': 80, 'latent_dim': 2,
              'init': 'pca'}
    values.update(params)
    node = ctx.add_node(ModelNode(context=ctx.context, parameter_overrides=_params(**values)))
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert ok, message
    return node


def _fitted_sequences(ctx, tmp_path):
    """Fit a model node on sequences; return it, its latent points and demo 0's rows."""
    _sequences_dataset(tmp_path / 'data.npz')
    model_node = _fit(ctx, tmp_path)
    Z = model_node.served.model.latent_
    return model_node, Z, demonstration_rows(model_node.served.model.sequences_, 0)


def _policy(ctx, tmp_path, **params):
    values = {'model_path': str(tmp_path / 'model.npz'), 'rate': 50.0, 'duration': 1.0,
              'value_path': str(tmp_path / 'value.npz')}
    values.update(params)
    return ctx.add_node(PolicyNode(context=ctx.context, parameter_overrides=_params(**values)))


def test_services_fail_without_model(ros_context, tmp_path):
    ctx = ros_context
    _policy(ctx, tmp_path)
    ok, message = ctx.call_trigger('/policy/start')
    assert not ok and 'no model' in message
    assert ctx.call_trigger('/policy/stop') == (False, 'not running')
    ok, message = ctx.call_trigger('/policy/train')
    assert not ok and 'no model' in message
    status = _status(ctx, 'policy')
    assert not status['model_loaded'] and not status['running']


def test_dmp_run_reaches_goal_and_gate_blocks_far_goal(ros_context, tmp_path):
    ctx = ros_context
    model_node, Z, rows = _fitted_sequences(ctx, tmp_path)
    policy = _policy(ctx, tmp_path, max_variance=0.5, goal_tolerance=0.05)
    ok, message = ctx.call_trigger('/policy/start')
    assert not ok and 'no latent_state' in message
    echo = _Echo(ctx, Z[rows[0]] + 0.05)
    ctx.wait_for_subscribers(echo.pub, 1)
    wait_until(lambda: echo.publish_start() or policy.latest is not None, 5, 'a latent state')
    ok, message = ctx.call_trigger('/policy/start')
    assert ok, message
    answer = json.loads(message)
    np.testing.assert_allclose(answer['goal'], Z[rows[-1]], atol=1e-9)
    ok, message = ctx.call_trigger('/policy/start')
    assert not ok and 'already running' in message
    status = _status(ctx, 'policy', lambda s: s['last_run'] is not None, timeout=15)
    run = status['last_run']
    assert run['ended'] == 'reached' and run['reached'], run
    # the demonstrations end moving, so the DMP overshoots its goal a little and the
    # gate may hold back the odd command beyond the data
    assert run['sent'] > 10 and run['variance_rejections'] < 0.2 * run['sent']
    assert 10 < run['loop_rate'] < 70  # the in-process harness executor is shared
    assert policy.latest is not None
    assert np.linalg.norm(policy.latest[0] - Z[rows[-1]]) < 0.05

    # a goal between two demonstrations' goals, given as a joint posture on ~/goal
    rows1 = demonstration_rows(model_node.served.model.sequences_, 1)
    Y = Dataset.load(tmp_path / 'data.npz').postures
    goal_pub = ctx.publisher('/policy/goal', JointState, 10)
    ctx.wait_for_subscribers(goal_pub)
    between = 0.5 * (Y[rows[-1]] + Y[rows1[-1]])
    goal_pub.publish(joint_state(NAMES, between))
    wait_until(lambda: policy.goal is not None, 5, 'the goal to be encoded')
    np.testing.assert_allclose(policy.goal, model_node.served.model.encode(between)[0])
    assert ctx.call_trigger('/policy/start')[0]
    status = _status(ctx, 'policy', lambda s: s['last_run'] and s['last_run']['goal']
                     == policy.goal.tolist(), timeout=15)
    assert status['last_run']['reached']

    # a latent goal far outside the data: the gate holds every command back there
    far = ctx.publisher('/policy/latent_goal', JointState, 10)
    ctx.wait_for_subscribers(far)
    far.publish(joint_state(LATENT, [25.0, 25.0]))
    wait_until(lambda: policy.goal is not None and policy.goal[0] == 25.0, 5, 'the far goal')
    commands = ctx.collect('latent_command', JointState)
    assert ctx.call_trigger('/policy/start')[0]
    wait_until(lambda: policy.run is not None and policy.run['rejected'] > 5, 10,
               'gated commands')
    ok, message = ctx.call_trigger('/policy/stop')
    assert ok and json.loads(message)['ended'] == 'stopped'
    model = model_node.served.model
    sent = np.array([m.position for m in commands.snapshot()])
    assert sent.size and np.all(model.decode(sent)[1] <= 0.5)
    # bad latent input is rejected and counted
    bad = ctx.publisher('latent_state', JointState, 10)
    ctx.wait_for_subscribers(bad, 1)
    # one at a time: latent_state is a keep-last-1 stream (a burst keeps the newest)
    bad.publish(joint_state(['latent_0', 'latent_1', 'latent_2'], [0.0, 0.0, 0.0]))
    wait_until(lambda: 'latent_state:wrong_dimension' in policy.health.rejections, 5,
               'the 3-D latent state to be rejected')
    bad.publish(joint_state(LATENT, [np.nan, 0.0]))
    goal_before = policy.goal.copy()
    goal_pub.publish(joint_state(NAMES[:3] + ['elsewhere'], [0.0] * 4))
    goal_pub.publish(joint_state(NAMES, [np.nan, 0.0, 0.0, 0.0]))
    far.publish(joint_state(['latent_0', 'latent_1', 'latent_2'], [0.0, 0.0, 0.0]))
    far.publish(joint_state(LATENT, [0.0]))
    keys = {'latent_state:wrong_dimension', 'latent_state:non_finite', 'goal:unknown_name',
            'goal:non_finite', 'latent_goal:wrong_dimension', 'latent_goal:length_mismatch'}
    _status(ctx, 'policy', lambda s: keys <= set(s['rejections']))
    np.testing.assert_array_equal(policy.goal, goal_before)  # no bad goal was taken


def test_policy_reloads_when_the_model_node_serves_a_new_model(ros_context, tmp_path):
    ctx = ros_context
    _sequences_dataset(tmp_path / 'data.npz')
    _fit(ctx, tmp_path)
    policy = _policy(ctx, tmp_path)
    wait_until(lambda: policy.model_version == 1, 10, 'the policy to see model version 1')
    _sequences_dataset(tmp_path / 'data.npz', n_seq=5)
    assert ctx.call_trigger('/model/fit', timeout=60)[0]
    wait_until(lambda: policy.model_version == 2, 10, 'the policy to reload version 2')
    assert policy.model.latent_.shape[0] == 125
    # the joint names come from the model file's metadata (no side file any more)
    assert policy.joint_map.names == NAMES
    assert not (tmp_path / 'model.npz.joints.json').exists()


def test_policy_reads_joint_names_of_an_older_model_from_the_side_file(ros_context, tmp_path):
    ctx = ros_context
    data = _sequences_dataset(tmp_path / 'data.npz')
    settings = {'latent_dim': 2, 'init': 'pca', 'max_iter': 5, 'seed': 0,
                'template_prior': False, 'sequence_length': 0, 'sparse': 'false'}
    model, _ = fit_model(data, **settings)
    model.save(str(tmp_path / 'model.npz'))  # no metadata: a model saved before
    names = ['a', 'b', 'c', 'd']
    (tmp_path / 'model.npz.joints.json').write_text(json.dumps({'joint_names': names}))
    policy = _policy(ctx, tmp_path)
    assert policy.model is not None and policy.joint_map.names == names


@pytest.mark.slow
def test_td0_train_then_run(ros_context, tmp_path):
    from latent_control.demonstrations import make_demonstrations
    ctx = ros_context
    demos = make_demonstrations('bimanual_arms')
    data = Dataset(demos.joint_names)
    for y in demos.Y:
        data.append_keyframe(y)
    data.save(tmp_path / 'data.npz')
    model_node = _fit(ctx, tmp_path, max_iter=100)
    policy = _policy(ctx, tmp_path, mode='td0', task='bimanual_arms', episodes=20, steps=50,
                     trials=2, rate=50.0, timeout=1.0)
    ok, message = ctx.call_trigger('/policy/start')
    assert not ok and 'train' in message  # no value function yet
    ok, message = ctx.call_trigger('/policy/train', timeout=120)
    assert ok, message
    summary = json.loads(message)
    assert summary['episodes'] == 20 and 0.0 <= summary['success_rate'] <= 1.0
    assert (tmp_path / 'value.npz').exists() and policy.controller is not None
    start = model_node.served.model.latent_[0]
    echo = _Echo(ctx, start)
    ctx.wait_for_subscribers(echo.pub, 1)
    wait_until(lambda: echo.publish_start() or policy.latest is not None, 5, 'a latent state')
    commands = ctx.collect('latent_command', JointState)
    assert ctx.call_trigger('/policy/start')[0]
    status = _status(ctx, 'policy', lambda s: s['last_run'] is not None, timeout=10)
    assert status['last_run']['ended'] in ('reached', 'timeout')
    assert len(commands) > 5
    steps = np.diff(np.array([m.position for m in commands.snapshot()]), axis=0)
    # every command is one look-ahead step from the previous (perfect tracking)
    controller = policy.controller
    step_size = np.abs(controller.dt * controller.actions * controller.scale).max()
    assert np.abs(steps).max() <= step_size + 1e-9


def test_event_driven_trigger_steps_once_per_latent_state(ros_context, tmp_path):
    ctx = ros_context
    model_node, Z, rows = _fitted_sequences(ctx, tmp_path)
    policy = _policy(ctx, tmp_path, trigger='latent_state', goal_tolerance=0.05)
    echo = _Echo(ctx, Z[rows[0]] + 0.05)
    ctx.wait_for_subscribers(echo.pub, 1)
    wait_until(lambda: echo.publish_start() or policy.latest is not None, 5, 'a latent state')
    assert ctx.call_trigger('/policy/start')[0]
    echo.publish_start()  # the first state after the start sets the loop going
    status = _status(ctx, 'policy', lambda s: s['last_run'] is not None, timeout=15)
    run = status['last_run']
    # every step comes from a latent_state callback: the echo's perfect tracking closes
    # the loop, the DMP (1 s at rate 50) ends after about 50 steps of 1 / rate each
    assert run['ended'] == 'reached' and run['reached'], run
    assert 50 <= run['ticks'] <= 60 and run['sent'] >= 45, run
