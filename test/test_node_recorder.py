"""Tests of the recorder node: in-process service answers and a real process killed."""

import json
import threading

from harness import wait_until
from latent_control.dataset import Dataset
from latent_control.nodes.health import STATUS_QOS
from latent_control.nodes.messages import joint_state
from latent_control.nodes.recorder import RecorderNode
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.ros
NAMES = ['j1', 'j2', 'j3']


def _status(ctx, node_name='recorder', predicate=None, timeout=5.0):
    msg = ctx.wait_for_message(f'/{node_name}/status', String, timeout=timeout, qos=STATUS_QOS,
                               predicate=lambda m: predicate is None
                               or predicate(json.loads(m.data)))
    return json.loads(msg.data)


class _Streamer:
    """Publish joint_states at ~200 Hz from a thread; position j1 counts messages."""

    def __init__(self, ctx, names=NAMES, period=0.005):
        self.pub = ctx.publisher('joint_states', JointState, 50)
        self.names = names
        self.count = 0
        self._period = period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.wait(self._period):
            self.count += 1
            msg = joint_state(self.names, [float(self.count), 0.5, -0.5])
            msg.header.stamp.sec = self.count
            self.pub.publish(msg)

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)


def _recorder(ctx, path, **params):
    overrides = [Parameter('dataset_path', value=str(path))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ctx.add_node(RecorderNode(context=ctx.context, parameter_overrides=overrides))


def test_services_success_and_failure(ros_context, tmp_path):
    ctx = ros_context
    path = tmp_path / 'demo.npz'
    _recorder(ctx, path, flush_interval=0.05)
    assert ctx.call_trigger('/recorder/stop') == (False, 'not recording')
    ok, message = ctx.call_trigger('/recorder/capture')
    assert not ok and 'no joint_states' in message
    ok, message = ctx.call_trigger('/recorder/start')
    assert not ok and 'no joint_states' in message

    pub = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(pub)
    pub.publish(joint_state(NAMES, [0.1, 0.2, 0.3]))
    wait_until(lambda: ctx.call_trigger('/recorder/capture')[0], 5, 'a first capture')
    assert len(Dataset.load(path)) == 1  # on disk before the answer

    streamer = _Streamer(ctx).start()
    try:
        ok, message = ctx.call_trigger('/recorder/start')
        assert ok and json.loads(message)['sequence'] == 0
        ok, message = ctx.call_trigger('/recorder/start')
        assert not ok and 'already recording' in message
        ok, message = ctx.call_trigger('/recorder/capture')
        assert not ok and '~/stop' in message
        ok, message = ctx.call_trigger('/recorder/clear')
        assert not ok and 'recording' in message
        wait_until(lambda: len(Dataset.load(path)) > 10, 10, 'frames written while recording')
        ok, message = ctx.call_trigger('/recorder/stop')
    finally:
        streamer.stop()
    assert ok
    answer = json.loads(message)
    data = Dataset.load(path)
    assert answer['frames'] == data.sequence_length(0) > 10
    assert data.open_sequence is None and data.joint_names == NAMES
    # frames of one sequence are in time order, none repeated
    stamps = data.stamps[data.sequences == 0]
    assert np.all(np.diff(stamps) > 0)
    status = _status(ctx, predicate=lambda s: not s['recording'])
    assert status['postures'] == len(data) and status['sequences'] == 1

    ok, message = ctx.call_trigger('/recorder/clear')
    assert ok
    backup = json.loads(message)['backup']
    assert len(Dataset.load(backup)) == len(data)
    assert len(Dataset.load(path)) == 0


def test_bad_input_rejected_and_counted(ros_context, tmp_path):
    ctx = ros_context
    path = tmp_path / 'demo.npz'
    _recorder(ctx, path, joints=['j1', 'j3'], min_interval=0.0)
    pub = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(pub)
    bad = [
        joint_state(NAMES, [np.nan, 0.0, 0.0]),  # NaN in a recorded joint
        joint_state(['j1', 'j2'], [0.0, 0.0]),  # j3 missing
        joint_state(NAMES, [0.0, 0.0]),  # lengths differ
    ]
    for msg in bad:
        pub.publish(msg)
    status = _status(ctx, predicate=lambda s: s['rejected_total'] >= 3, timeout=10)
    reasons = {k.split(':')[1] for k in status['rejections']}
    assert reasons == {'non_finite', 'missing_name', 'length_mismatch'}
    ok, message = ctx.call_trigger('/recorder/capture')
    assert not ok  # nothing valid arrived
    # extra joints beyond the recorded ones are ignored; j2's NaN does not matter
    pub.publish(joint_state(NAMES, [1.0, np.nan, 3.0]))
    wait_until(lambda: ctx.call_trigger('/recorder/capture')[0], 5, 'a capture')
    data = Dataset.load(path)
    assert data.joint_names == ['j1', 'j3']
    np.testing.assert_array_equal(data.postures, [[1.0, 3.0]])


def test_corrupt_file_reported_and_clear_recovers(ros_context, tmp_path):
    ctx = ros_context
    path = tmp_path / 'demo.npz'
    path.write_bytes(b'this is not a data set')
    _recorder(ctx, path)
    status = _status(ctx, predicate=lambda s: s['level'] == 'error')
    assert 'cannot read data set' in status['message']
    pub = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(pub)
    pub.publish(joint_state(NAMES, [0.0, 0.0, 0.0]))
    ok, message = ctx.call_trigger('/recorder/capture')
    assert not ok and 'cannot read' in message
    assert path.read_bytes() == b'this is not a data set'  # never overwritten
    ok, message = ctx.call_trigger('/recorder/clear')
    assert ok
    backup = json.loads(message)['backup']
    with open(backup, 'rb') as handle:
        assert handle.read() == b'this is not a data set'
    pub.publish(joint_state(NAMES, [0.0, 0.0, 0.0]))
    wait_until(lambda: ctx.call_trigger('/recorder/capture')[0], 5, 'a capture after clear')


def test_sigkill_mid_recording_keeps_every_written_posture(ros_context, launch_node, tmp_path):
    ctx = ros_context
    path = tmp_path / 'demo.npz'
    params = {'dataset_path': str(path), 'flush_interval': 0.05}
    recorder = launch_node('recorder', params=params)
    streamer = _Streamer(ctx)
    ctx.wait_for_subscribers(streamer.pub, timeout=20)
    streamer.start()
    try:
        wait_until(lambda: ctx.call_trigger('/recorder/capture', timeout=20)[0], 20,
                   'the first keyframe')
        assert ctx.call_trigger('/recorder/start')[0]
        wait_until(lambda: path.exists() and len(Dataset.load(path)) > 40, 20,
                   'frames on disk')
        before = Dataset.load(path)
        recorder.kill()
    finally:
        streamer.stop()
    after = Dataset.load(path)  # complete and readable, never half-written
    assert len(after) >= len(before)
    np.testing.assert_array_equal(after.postures[:len(before)], before.postures)
    assert after.open_sequence == 0
    # the recorded j1 values count the streamed messages: increasing, a prefix of the stream
    frames = after.postures[after.sequences == 0, 0]
    assert np.all(np.diff(frames) > 0)

    launch_node('recorder', params=params)
    status = _status(ctx, predicate=lambda s: s.get('interrupted_sequence') == 0, timeout=20)
    assert status['postures'] == len(after)
    assert status['level'] in ('ok', 'warn')
    pub = ctx.publisher('joint_states', JointState, 10)
    ctx.wait_for_subscribers(pub, timeout=20)

    def capture():
        pub.publish(joint_state(NAMES, [9.0, 9.0, 9.0]))
        return ctx.call_trigger('/recorder/capture')[0]

    wait_until(capture, 10, 'a capture after restart', period=0.1)
    final = Dataset.load(path)
    assert len(final) == len(after) + 1
    np.testing.assert_array_equal(final.postures[:len(after)], after.postures)
