"""Tests of the node runner: executor choice, and node processes under both executors."""

import json
import os
import signal
import threading

from diagnostic_msgs.msg import DiagnosticArray
from harness import wait_until
from latent_control.config_files import config_file
from latent_control.dataset import Dataset
from latent_control.nodes.health import STATUS_QOS
from latent_control.nodes.messages import joint_state
from latent_control.nodes.runner import executor_name, EXECUTORS, make_executor
import pytest
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.ros


def test_executor_name_default_choice_and_invalid():
    assert executor_name({}) == 'events'
    assert executor_name({'LATENT_CONTROL_EXECUTOR': ' Single '}) == 'single'
    assert executor_name({'LATENT_CONTROL_EXECUTOR': ''}) == 'events'
    with pytest.raises(ValueError, match='LATENT_CONTROL_EXECUTOR'):
        executor_name({'LATENT_CONTROL_EXECUTOR': 'multi'})
    with pytest.raises(ValueError, match='name'):
        make_executor('multi')


def _status(ctx, name, predicate=None, timeout=10.0):
    msg = ctx.wait_for_message(f'/{name}/status', String, timeout=timeout, qos=STATUS_QOS,
                               predicate=lambda m: predicate is None
                               or predicate(json.loads(m.data)))
    return json.loads(msg.data)


def _gone(node):
    """Return True if no process of the node's process group is left."""
    try:
        os.killpg(node.pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_invalid_executor_exits_one(monkeypatch, launch_node):
    monkeypatch.setenv('LATENT_CONTROL_EXECUTOR', 'multi')
    node = launch_node('sim_driver')
    assert node.proc.wait(timeout=30) == 1
    assert 'LATENT_CONTROL_EXECUTOR must be one of' in node.output()


@pytest.mark.parametrize('executor', EXECUTORS)
def test_sim_driver_timer_service_parameters_and_sigterm(
        executor, monkeypatch, launch_node, ros_context):
    ctx = ros_context
    monkeypatch.setenv('LATENT_CONTROL_EXECUTOR', executor)
    states = ctx.collect('joint_states', JointState)
    node = launch_node('sim_driver', params_file=config_file('sim_driver_lwr.yaml'),
                       params={'rate': 200.0})
    states.wait_for(20, timeout=20.0)
    status = _status(ctx, 'sim_driver', lambda s: s.get('ticks', 0) > 0)
    assert status['robot'] == 'lwr'
    ok, message = ctx.call_trigger('/sim_driver/reset')
    assert ok and message.startswith('reset to lwr_joint_1=')
    request = GetParameters.Request(names=['rate', 'robot'])
    answer = ctx.call('/sim_driver/get_parameters', GetParameters, request)
    assert answer.values[0].double_value == 200.0 and answer.values[1].string_value == 'lwr'
    os.killpg(node.pid, signal.SIGTERM)
    assert node.proc.wait(timeout=20) == 0, node.output()
    assert _gone(node)


@pytest.mark.parametrize('executor', EXECUTORS)
def test_model_and_policy_deferred_services_stream_diagnostics_and_sigint(
        executor, monkeypatch, launch_node, params_file, ros_context, tmp_path):
    from latent_control.demonstrations import make_demonstrations
    ctx = ros_context
    monkeypatch.setenv('LATENT_CONTROL_EXECUTOR', executor)
    demos = make_demonstrations('bimanual_arms')
    data = Dataset(demos.joint_names)
    for y in demos.Y:
        data.append_keyframe(y)
    data.save(tmp_path / 'data.npz')
    paths = {'dataset_path': str(tmp_path / 'data.npz'),
             'model_path': str(tmp_path / 'model.npz')}
    model = launch_node('model', params_file=params_file(dict(paths, max_iter=60)),
                        params={'max_variance': 10.0})
    policy = launch_node('policy', params={
        'model_path': paths['model_path'], 'mode': 'td0', 'task': 'bimanual_arms',
        'episodes': 10, 'steps': 30, 'value_path': str(tmp_path / 'value.npz')})
    diagnostics = ctx.collect('/diagnostics', DiagnosticArray)
    # ~/fit answers from the worker thread's result, handed back to the executor
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert ok, message
    assert json.loads(message)['N'] == len(demos.Y)
    latent = ctx.collect('latent_state', JointState)
    commands = ctx.collect('joint_command', JointState)
    js = ctx.publisher('joint_states', JointState, 10)
    lc = ctx.publisher('latent_command', JointState, 10)
    ctx.wait_for_subscribers(js, 1)
    ctx.wait_for_subscribers(lc, 1)
    # resent until it flows: a best-effort sample sent before both sides matched is lost
    wait_until(lambda: js.publish(joint_state(demos.joint_names, demos.Y[0]))
               or len(latent), 15, 'latent_state from the model process')
    z = latent.snapshot()[0].position
    wait_until(lambda: lc.publish(joint_state(['latent_0', 'latent_1'], z))
               or len(commands), 15, 'joint_command from the model process')
    cmd = commands.snapshot()[0]
    assert list(cmd.name) == list(demos.joint_names)
    assert max(abs(a - b) for a, b in zip(cmd.position, demos.Y[0])) < 0.2
    # the policy reloads the new model (status subscription), then trains on a worker
    _status(ctx, 'policy', lambda s: s['model_loaded'], timeout=20)
    ok, message = ctx.call_trigger('/policy/train', timeout=120)
    assert ok, message
    assert json.loads(message)['episodes'] == 10
    assert (tmp_path / 'value.npz').exists()
    # periodic /diagnostics from both nodes' 1 s timers
    diagnostics.wait_for(1, 10, lambda m: m.status and m.status[0].name == '/model')
    diagnostics.wait_for(1, 10, lambda m: m.status and m.status[0].name == '/policy')
    for node in (model, policy):
        os.killpg(node.pid, signal.SIGINT)
    for node in (model, policy):
        assert node.proc.wait(timeout=20) == 0, node.output()
        assert _gone(node)
        assert 'Traceback' not in node.output()


@pytest.mark.parametrize('executor', EXECUTORS)
def test_deferred_answer_comes_later_from_the_executor_thread(executor, ros_context):
    import time
    import rclpy
    from latent_control.nodes.deferred import call_on_executor, create_deferred_service, \
        Deferred
    from rclpy.node import Node
    from std_srvs.srv import Trigger
    ctx = ros_context
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ctx.domain_id)
    node = Node('deferred_test', context=context)
    release = threading.Event()
    state = {'ticks': 0, 'busy': False, 'thread': None}

    def finish(response, answer):
        state['thread'] = threading.get_ident()
        state['busy'] = False
        response.success = True
        response.message = 'done'
        answer.answer(response)

    def on_slow(request, response):
        if state['busy']:
            response.success = False
            response.message = 'busy'
            return response
        state['busy'] = True
        answer = Deferred()

        def work():
            release.wait(30)
            call_on_executor(node, finish, response, answer)
        threading.Thread(target=work, daemon=True).start()
        return answer

    create_deferred_service(node, Trigger, '~/slow', on_slow)
    node.create_timer(0.01, lambda: state.update(ticks=state['ticks'] + 1))
    spinner = make_executor(executor, context=context)
    spinner.add_node(node)
    answers = []
    callers = [threading.Thread(target=lambda: answers.append(
        ctx.call_trigger('/deferred_test/slow', timeout=30))) for _ in range(2)]

    def spin_until(condition, timeout):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            spinner.spin_once(timeout_sec=0.01)
        return condition()

    try:
        callers[0].start()
        assert spin_until(lambda: state['busy'], 20), 'the first call never arrived'
        callers[1].start()
        assert spin_until(lambda: answers, 20), 'the second call was not answered'
        assert answers[0] == (False, 'busy')
        ticks = state['ticks']
        assert spin_until(lambda: state['ticks'] >= ticks + 20, 10), 'timer stopped'
        assert len(answers) == 1  # the first call is still pending meanwhile
        release.set()
        assert spin_until(lambda: len(answers) == 2, 20), 'the deferred answer never came'
        assert answers[1] == (True, 'done')
        assert state['thread'] == threading.get_ident()  # finished on the spinning thread
    finally:
        release.set()
        for caller in callers:
            if caller.is_alive() or caller.ident is not None:
                caller.join(timeout=30)
        spinner.shutdown()
        node.destroy_node()
        context.try_shutdown()


def test_composed_model_and_policy_in_one_process(ros_domain, ros_context, tmp_path):
    import subprocess
    import sys
    from harness import write_params_file
    ctx = ros_context
    yaml_path = write_params_file(tmp_path / 'composed.yaml', {
        'model': {'model_path': str(tmp_path / 'none.npz'), 'max_variance': 0.25},
        'policy': {'model_path': str(tmp_path / 'none.npz'), 'max_variance': 0.75}},
        node=None)
    log = open(tmp_path / 'composed.log', 'wb')
    proc = subprocess.Popen([sys.executable, '-m', 'latent_control.nodes.composed',
                             '--ros-args', '--params-file', str(yaml_path)],
                            stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ),
                            start_new_session=True)
    try:
        # each node got its own section of the file
        assert _status(ctx, 'model', timeout=20)['max_variance'] == 0.25
        request = GetParameters.Request(names=['max_variance'])
        answer = ctx.call('/policy/get_parameters', GetParameters, request)
        assert answer.values[0].double_value == 0.75
        ok, message = ctx.call_trigger('/model/fit')
        assert not ok and 'no data' in message
        ok, message = ctx.call_trigger('/policy/start')
        assert not ok and 'no model' in message
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=20)
        log.close()
    assert code == 0, (tmp_path / 'composed.log').read_text()
    try:
        os.killpg(proc.pid, 0)
        assert False, 'a process of the composed group is left'
    except ProcessLookupError:
        pass
