"""Tests of the model node: fit/load answers, encoding, variance gate, bad input, files."""

import json
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import wait_until
from latent_control.dataset import Dataset
from latent_control.nodes.health import STATUS_QOS
from latent_control.nodes.messages import joint_state
from latent_control.nodes.model import (fit_model, LATCHED_QOS, ModelNode,
                                        save_model_atomically, stored_joint_names,
                                        warm_start_latent)
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.ros
NAMES = ['q1', 'q2', 'q3', 'q4']


def _postures(n, seed=0, offset=0.0):
    """Postures on a 2-D manifold in 4-D joint space (rad)."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, size=(n, 2)) + offset
    return np.column_stack([np.sin(t[:, 0]), np.cos(t[:, 0]) * t[:, 1],
                            0.5 * t[:, 1], t[:, 0] * t[:, 1]])


def _write_dataset(path, Y, names=NAMES):
    data = Dataset(names)
    for k, y in enumerate(Y):
        data.append_keyframe(y, stamp=float(k))
    data.save(path)
    return data


def _status(ctx, predicate=None, timeout=10.0):
    msg = ctx.wait_for_message('/model/status', String, timeout=timeout, qos=STATUS_QOS,
                               predicate=lambda m: predicate is None
                               or predicate(json.loads(m.data)))
    return json.loads(msg.data)


def _model(ctx, tmp_path, **params):
    values = {'dataset_path': str(tmp_path / 'data.npz'),
              'model_path': str(tmp_path / 'model.npz'), 'max_iter': 60}
    values.update(params)
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    return ctx.add_node(ModelNode(context=ctx.context, parameter_overrides=overrides))


def _fitted(ctx, tmp_path, n):
    """Fit a model node on ``n`` postures; return ``(node, Y)``."""
    Y = _postures(n)
    _write_dataset(tmp_path / 'data.npz', Y)
    node = _model(ctx, tmp_path)
    assert ctx.call_trigger('/model/fit', timeout=60)[0]
    return node, Y


def _encoding_io(ctx):
    """Return a collector of latent_state and a matched joint_states publisher."""
    latent = ctx.collect('latent_state', JointState)
    js = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(js)
    return latent, js


def _stamped(names, values, sec):
    msg = joint_state(names, values)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = 123
    return msg


def test_services_fail_without_data_or_model(ros_context, tmp_path):
    ctx = ros_context
    node = _model(ctx, tmp_path)
    ok, message = ctx.call_trigger('/model/fit')
    assert not ok and 'no data to fit' in message
    ok, message = ctx.call_trigger('/model/load')
    assert not ok and 'cannot load model' in message
    _write_dataset(tmp_path / 'data.npz', _postures(2))
    ok, message = ctx.call_trigger('/model/fit')
    assert not ok and 'at least 3' in message
    commands = ctx.collect('joint_command', JointState)
    pub = ctx.publisher('latent_command', JointState, 10)
    ctx.wait_for_subscribers(pub)
    pub.publish(joint_state(['latent_0', 'latent_1'], [0.0, 0.0]))
    wait_until(lambda: node.health.counters.get('latent_command_without_model'), 5,
               'the command without a model to be counted')
    assert len(commands) == 0


def test_fit_encode_decode_gate_and_bad_input(ros_context, tmp_path):
    ctx = ros_context
    Y = _postures(40)
    _write_dataset(tmp_path / 'data.npz', Y)
    node = _model(ctx, tmp_path, max_variance=0.2)
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert ok, message
    summary = json.loads(message)
    assert (summary['N'], summary['D'], summary['Q']) == (40, 4, 2)
    assert np.isfinite(summary['log_likelihood']) and summary['seconds'] > 0
    assert summary['init'] == 'pca'
    assert (tmp_path / 'model.npz').exists()
    # the joint names are in the model file itself (metadata), no side file
    from latent_control.gplvm import load_model
    assert load_model(str(tmp_path / 'model.npz')).metadata_['joint_names'] == NAMES
    assert not (tmp_path / 'model.npz.joints.json').exists()
    model = node.served.model

    latent = ctx.collect('latent_state', JointState)
    commands = ctx.collect('joint_command', JointState)
    js = ctx.publisher('joint_states', JointState, 10)
    lc = ctx.publisher('latent_command', JointState, 10)
    ctx.wait_for_subscribers(js)
    ctx.wait_for_subscribers(lc)

    # encoding: stamp copied, point = the model's encoder output
    js.publish(_stamped(NAMES, Y[3], 17))
    out = latent.wait_for(1, 5)[0]
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (17, 123)
    assert list(out.name) == ['latent_0', 'latent_1']
    np.testing.assert_allclose(out.position, model.encode(Y[3])[0], atol=1e-9)
    # names in another order are matched by name
    order = [2, 0, 3, 1]
    js.publish(_stamped([NAMES[i] for i in order], Y[3][order], 18))
    out = latent.wait_for(2, 5)[1]
    np.testing.assert_allclose(out.position, model.encode(Y[3])[0], atol=1e-9)

    # decoding near the data: the posture, stamp copied
    z = model.latent_[5]
    lc.publish(_stamped(['latent_0', 'latent_1'], z, 21))
    cmd = commands.wait_for(1, 5)[0]
    assert cmd.header.stamp.sec == 21 and list(cmd.name) == NAMES
    np.testing.assert_allclose(cmd.position, model.decode(z)[0][0], atol=1e-9)
    assert np.abs(np.asarray(cmd.position) - Y[5]).max() < 0.2

    # far from the data: gated, counted, nothing sent
    far = [30.0, -30.0]
    assert model.decode(np.array(far))[1][0] > 0.2
    bad_latent = [
        _stamped(['latent_0', 'latent_1'], far, 30),
        _stamped(['latent_0', 'latent_1'], [np.nan, 0.0], 31),
        _stamped(['latent_0', 'latent_1', 'latent_2'], [0.0, 0.0, 0.0], 32),
        _stamped(['latent_0'], [0.0], 33),
        _stamped(['latent_0', 'latent_9'], [0.0, 0.0], 34),
        _stamped(['latent_0', 'latent_1'], [0.0], 35),
    ]
    bad_joints = [
        _stamped(NAMES, [np.nan, 0, 0, 0], 40),
        _stamped(NAMES[:3], [0, 0, 0], 41),
        _stamped(NAMES + ['extra'], [0, 0, 0, 0, 0], 42),
        _stamped(NAMES, [0, 0, 0], 43),
        _stamped(NAMES, [np.inf, 0, 0, 0], 44),
    ]
    # one at a time: latent_command is a keep-last-1 stream (a burst keeps the newest)
    for pub, msg in [(lc, m) for m in bad_latent] + [(js, m) for m in bad_joints]:
        before = sum(node.health.rejections.values())
        pub.publish(msg)
        wait_until(lambda: sum(node.health.rejections.values()) > before, 5,
                   f'the rejection of the message stamped {msg.header.stamp.sec}')
    status = _status(ctx, lambda s: s['rejected_total'] >= len(bad_latent) + len(bad_joints))
    reasons = set(status['rejections'])
    assert {'latent_command:variance', 'latent_command:non_finite',
            'latent_command:wrong_dimension', 'latent_command:unknown_name',
            'latent_command:length_mismatch', 'joint_states:non_finite',
            'joint_states:missing_name', 'joint_states:unknown_name',
            'joint_states:length_mismatch'} <= reasons
    assert status['counters']['variance_rejections'] == 1
    # a good command after the bad ones is still served: the node is up and nothing
    # bad reached joint_command
    lc.publish(_stamped(['latent_0', 'latent_1'], z, 50))
    commands.wait_for(1, 5, predicate=lambda m: m.header.stamp.sec == 50)
    assert sorted(m.header.stamp.sec for m in commands.snapshot()) == [21, 50]
    assert len(latent) == 2

    diag = ctx.wait_for_message(
        '/diagnostics', DiagnosticArray, timeout=5, predicate=lambda m: any(
            kv.key == 'rejected_total' and int(kv.value) >= 11
            for st in m.status for kv in st.values))
    assert diag.status[0].name.endswith('model')

    grid = ctx.wait_for_message('/model/latent_map', OccupancyGrid, timeout=5, qos=LATCHED_QOS)
    assert grid.header.frame_id == 'latent' and grid.info.width == 100
    data = np.asarray(grid.data).reshape(100, 100)
    assert data.min() == 0 and data.max() == 100  # certain near the data, gated far away
    markers = ctx.wait_for_message('/model/demonstrations', MarkerArray, timeout=5,
                                   qos=LATCHED_QOS)
    spheres = [m for m in markers.markers if m.ns == 'keyframes'][0]
    assert len(spheres.points) == 40


def test_fit_on_worker_thread_keeps_serving_then_swaps(ros_context, tmp_path):
    ctx = ros_context
    node, Y = _fitted(ctx, tmp_path, 40)
    first = node.served
    # a bigger, slower refit, warm-started
    Y2 = np.vstack([Y, _postures(160, seed=1)])
    _write_dataset(tmp_path / 'data.npz', Y2)
    node.params['max_iter'] = 300
    latent, js = _encoding_io(ctx)

    result = {}

    def call():
        result['answer'] = ctx.call_trigger('/model/fit', timeout=120)

    import threading
    caller = threading.Thread(target=call)
    caller.start()
    wait_until(lambda: node._fit_thread is not None and node._fit_thread.is_alive(), 10,
               'the fit to start')
    ok, message = ctx.call_trigger('/model/fit')
    assert not ok and 'already running' in message
    sent = 0
    served_during_fit = 0
    while node._fit_thread.is_alive() and sent < 400:
        sent += 1
        js.publish(_stamped(NAMES, Y[sent % 40], sent))
        time.sleep(0.005)
        if node._fit_thread.is_alive() and node.served is first:
            served_during_fit = len(latent)
    caller.join(timeout=120)
    ok, message = result['answer']
    assert ok, message
    assert served_during_fit >= 5, 'latent_state stopped flowing during the fit'
    summary = json.loads(message)
    assert summary['init'] == 'warm' and summary['N'] == 200
    assert summary['warm_start']['old_postures'] == 40
    assert summary['warm_start']['new_postures'] == 160
    assert 0.0 <= summary['warm_start']['moved_rms'] <= summary['warm_start']['moved_max']
    assert node.served is not first and node.served.version == first.version + 1
    status = _status(ctx, lambda s: s['model_version'] == first.version + 1)
    assert status['N'] == 200 and not status['fitting']


def test_failed_fit_and_corrupt_files_keep_serving(ros_context, tmp_path):
    ctx = ros_context
    node, Y = _fitted(ctx, tmp_path, 30)
    first = node.served
    model_bytes = (tmp_path / 'model.npz').read_bytes()
    # a fit that fails inside the worker (latent_dim >= D)
    _write_dataset(tmp_path / 'data.npz', Y[:, :2], names=['q1', 'q2'])
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert not ok and 'fit failed' in message and 'still serving' in message
    assert node.served is first
    assert (tmp_path / 'model.npz').read_bytes() == model_bytes
    # a corrupt data set
    (tmp_path / 'data.npz').write_bytes(b'garbage')
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert not ok and 'no data to fit' in message
    # a corrupt model file: ~/load fails clearly, the previous model keeps serving
    (tmp_path / 'model.npz').write_bytes(model_bytes[:len(model_bytes) // 3])
    ok, message = ctx.call_trigger('/model/load')
    assert not ok and 'cannot load model' in message and 'previous model' in message
    assert node.served is first
    latent, js = _encoding_io(ctx)
    js.publish(_stamped(NAMES, Y[0], 5))
    latent.wait_for(1, 5)
    status = _status(ctx, lambda s: s['level'] == 'error')
    assert 'cannot load model' in status['message']


def test_process_with_corrupt_model_stays_up_then_params_from_yaml_and_p(
        ros_context, launch_node, params_file, tmp_path):
    ctx = ros_context
    (tmp_path / 'model.npz').write_bytes(b'PK\x03\x04 not really a model')
    yaml_path = params_file({'model_path': str(tmp_path / 'model.npz'),
                             'dataset_path': str(tmp_path / 'data.npz'), 'max_iter': 40,
                             'command_format': 'joint_state'})
    node = launch_node('model', params_file=yaml_path,
                       params={'command_format': 'float64_multi_array',
                               'joints': ['q3', 'q1']})
    status = _status(ctx, lambda s: s['level'] == 'error', timeout=20)
    assert 'cannot load model' in status['message'] and not status['model_loaded']
    diag = ctx.wait_for_message('/diagnostics', DiagnosticArray, timeout=10,
                                predicate=lambda m: m.status
                                and m.status[0].level == DiagnosticStatus.ERROR)
    assert 'cannot load model' in diag.status[0].message
    assert node.alive()
    _write_dataset(tmp_path / 'data.npz', _postures(30))
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert ok, message
    assert json.loads(message)['N'] == 30
    commands = ctx.collect('joint_command', Float64MultiArray)
    lc = ctx.publisher('latent_command', JointState, 10)
    ctx.wait_for_subscribers(lc, timeout=10)
    lc.publish(joint_state(['latent_0', 'latent_1'], [0.0, 0.0]))
    cmd = commands.wait_for(1, 10)[0]
    assert len(cmd.data) == 2  # -p overrode the YAML: Float64MultiArray of q3, q1
    status = _status(ctx, lambda s: s['model_loaded'])
    assert status['command_format'] == 'float64_multi_array' and status['level'] == 'ok'


def test_warm_start_latent_helper():
    from latent_control.gplvm import GPLVM
    Y = _postures(30)
    model = GPLVM(2, seed=0).fit(Y, max_iter=30)
    new = _postures(5, seed=3)
    Z0, rows, index = warm_start_latent(model, np.vstack([new[:2], Y, new[2:]]))
    assert rows.tolist() == list(range(2, 32)) and index.tolist() == list(range(30))
    np.testing.assert_array_equal(Z0[2:32], model.latent_)
    np.testing.assert_allclose(Z0[:2], model.encode(new[:2]))


def test_joint_trajectory_command_format(ros_context, tmp_path):
    from trajectory_msgs.msg import JointTrajectory
    ctx = ros_context
    _write_dataset(tmp_path / 'data.npz', _postures(30))
    node = _model(ctx, tmp_path, command_format='joint_trajectory', joints=['q4', 'q2'],
                  trajectory_time=0.25)
    assert ctx.call_trigger('/model/fit', timeout=60)[0]
    commands = ctx.collect('joint_command', JointTrajectory)
    lc = ctx.publisher('latent_command', JointState, 10)
    ctx.wait_for_subscribers(lc)
    z = node.served.model.latent_[2]
    lc.publish(joint_state([], z))  # no names: axis order
    cmd = commands.wait_for(1, 5)[0]
    assert list(cmd.joint_names) == ['q4', 'q2'] and len(cmd.points) == 1
    mean = node.served.model.decode(z)[0][0]
    np.testing.assert_allclose(cmd.points[0].positions, mean[[3, 1]], atol=1e-9)
    t = cmd.points[0].time_from_start
    assert (t.sec, t.nanosec) == (0, 250000000)
    assert (cmd.header.stamp.sec, cmd.header.stamp.nanosec) == (0, 0)  # start now


def test_fit_model_sparse_forced_auto_and_off(tmp_path):
    from latent_control.gplvm import GPLVM, load_model
    from latent_control.sparse_gplvm import SparseGPLVM
    data = _write_dataset(tmp_path / 'data.npz', _postures(40))
    settings = {'latent_dim': 2, 'init': 'pca', 'max_iter': 20, 'seed': 0,
                'template_prior': False, 'sequence_length': 0, 'n_inducing': 8,
                'encoder': 'gp'}
    model, summary = fit_model(data, sparse='true', **settings)
    assert isinstance(model, SparseGPLVM) and summary['sparse']
    assert model.inducing_.shape == (8, 2) and np.isfinite(summary['log_likelihood'])
    model.save(str(tmp_path / 'sparse.npz'))
    loaded = load_model(str(tmp_path / 'sparse.npz'))
    assert isinstance(loaded, SparseGPLVM)
    np.testing.assert_allclose(loaded.decode(model.latent_[:3])[0],
                               model.decode(model.latent_[:3])[0], atol=1e-9)
    for choice in ('auto', 'false'):  # 40 postures: the full model
        model, summary = fit_model(data, sparse=choice, **settings)
        assert isinstance(model, GPLVM) and not summary['sparse']
    with pytest.raises(ValueError, match='sparse'):
        fit_model(data, sparse='sometimes', **settings)


def test_process_fits_sparse_when_forced_serves_and_stops_on_sigint(
        ros_context, launch_node, tmp_path):
    ctx = ros_context
    _write_dataset(tmp_path / 'data.npz', _postures(30))
    node = launch_node('model', params={'model_path': str(tmp_path / 'model.npz'),
                                        'dataset_path': str(tmp_path / 'data.npz'),
                                        'max_iter': 30,
                                        'sparse': 'true', 'n_inducing': 10})
    ok, message = ctx.call_trigger('/model/fit', timeout=60)
    assert ok, message
    assert json.loads(message)['sparse']
    latent = ctx.collect('latent_state', JointState)
    js = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(js, timeout=10)
    # published until answered: under load the process's latent_state publisher may
    # match the collector only after the first posture went out
    wait_until(lambda: js.publish(_stamped(NAMES, _postures(1)[0], 7)) or len(latent), 20,
               'latent_state from the process', period=0.2)
    assert latent.snapshot()[0].header.stamp.sec == 7
    t0 = time.monotonic()
    assert node.stop(timeout=10) == 0  # SIGINT: a clean exit, no SIGKILL needed
    assert time.monotonic() - t0 < 5


def test_joint_names_from_metadata_else_legacy_side_file(tmp_path):
    from latent_control.gplvm import load_model
    data = _write_dataset(tmp_path / 'data.npz', _postures(20))
    settings = {'latent_dim': 2, 'init': 'pca', 'max_iter': 5, 'seed': 0,
                'template_prior': False, 'sequence_length': 0, 'n_inducing': 8,
                'encoder': 'gp', 'sparse': 'false'}
    model, _ = fit_model(data, **settings)
    path = tmp_path / 'model.npz'
    side = tmp_path / 'model.npz.joints.json'
    # an older model file: no metadata, joint names in the side file
    model.save(str(path))
    old = load_model(str(path))
    assert old.metadata_ == {} and stored_joint_names(old, path) is None
    side.write_text(json.dumps({'joint_names': ['a', 'b', 'c', 'd']}))
    assert stored_joint_names(load_model(str(path)), path) == ['a', 'b', 'c', 'd']
    # a new one: the metadata wins over a stale side file, other metadata kept
    model.metadata_ = {'note': 'kept'}
    save_model_atomically(model, path, joint_names=NAMES)
    new = load_model(str(path))
    assert new.metadata_ == {'note': 'kept', 'joint_names': NAMES}
    assert stored_joint_names(new, path) == NAMES
    side.write_text('not json')
    assert stored_joint_names(new, path) == NAMES
    with pytest.raises(ValueError, match='joint names'):
        stored_joint_names(old, path)
