"""demonstrator against an in-process sim_driver and a fake recorder; and as a process."""

import threading
import time

from latent_control.config_files import config_file
from latent_control.demonstrations import make_demonstrations
from latent_control.nodes.demonstrator import DemonstratorNode
from latent_control.nodes.messages import JOINT_STATES_QOS
from latent_control.nodes.sim_driver import SimDriverNode
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros


def _node(cls, ctx, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ctx.add_node(cls(context=ctx.context, parameter_overrides=overrides))


class FakeRecorder:
    """Trigger services ``recorder/{capture,start,stop}`` that log the current posture."""

    def __init__(self, ctx, fail_capture=False):
        self.calls = []
        self.latest = None
        self._lock = threading.Lock()
        node = ctx.node('fake_recorder')
        node.create_subscription(JointState, 'joint_states', self._on_state, JOINT_STATES_QOS)
        for name in ('capture', 'start', 'stop'):
            node.create_service(Trigger, f'/recorder/{name}', self._handler(name, fail_capture))

    def _on_state(self, msg):
        self.latest = np.array(msg.position)

    def _handler(self, name, fail_capture):
        def handle(request, response):
            with self._lock:
                self.calls.append((name, None if self.latest is None else self.latest.copy()))
            response.success = not (fail_capture and name == 'capture')
            response.message = f'{name} {len(self.calls)}'
            return response
        return handle


def _run(node, timeout):
    deadline = time.monotonic() + timeout
    while not node.finished:
        assert time.monotonic() < deadline, f'demonstrator did not finish: {node.results}'
        time.sleep(0.02)


def test_keyframes_reached_and_captured(ros_context):
    ctx = ros_context
    _node(SimDriverNode, ctx, robot='bimanual_arms', time_constant=0.02)
    recorder = FakeRecorder(ctx)
    demo = _node(DemonstratorNode, ctx, task='bimanual_arms', n=3, tolerance=0.002,
                 settle_timeout=3.0)
    _run(demo, 20.0)
    assert demo.exit_code == 0
    assert [r['reached'] for r in demo.results] == [True] * 3
    assert [r['recorded'] for r in demo.results] == [True] * 3
    assert [c[0] for c in recorder.calls] == ['capture'] * 3
    # Each capture happened with the robot at the demonstrated posture.
    expected = make_demonstrations('bimanual_arms', n=3).Y
    for (_, posture), y in zip(recorder.calls, expected):
        assert np.max(np.abs(posture - y)) < 0.003


def test_sequences_streamed_between_start_and_stop(ros_context):
    ctx = ros_context
    _node(SimDriverNode, ctx, robot='lwr', time_constant=0.02)
    recorder = FakeRecorder(ctx)
    demo = _node(DemonstratorNode, ctx, task='lwr_position', n=2, samples=5, rate=25.0,
                 tolerance=0.003)
    _run(demo, 20.0)
    assert demo.exit_code == 0
    assert [c[0] for c in recorder.calls] == ['start', 'stop', 'start', 'stop']
    seqs = make_demonstrations('lwr_position', n=2, samples=5)
    for k in range(2):
        start, stop = recorder.calls[2 * k][1], recorder.calls[2 * k + 1][1]
        assert np.max(np.abs(start - seqs.sequence(k)[0])) < 0.004
        assert np.max(np.abs(stop - seqs.sequence(k)[-1])) < 0.004
    assert all(r['reached'] for r in demo.results)


def test_without_recorder_only_drives_and_reports_unreached(ros_context):
    ctx = ros_context
    # A slow driver (tau 1 s) and a short settle timeout: postures are not reached, the
    # run still ends (exit 0 by default), each miss is reported.
    _node(SimDriverNode, ctx, robot='bimanual_hands', time_constant=1.0)
    demo = _node(DemonstratorNode, ctx, task='bimanual_hands', n=2, settle_timeout=0.2,
                 use_recorder='false', tolerance=0.001)
    _run(demo, 10.0)
    assert demo.exit_code == 0
    assert [r['reached'] for r in demo.results] == [False, False]
    assert [r['recorded'] for r in demo.results] == [None, None]


def test_required_recorder_missing_fails(ros_context):
    ctx = ros_context
    _node(SimDriverNode, ctx, robot='bimanual_hands')
    demo = _node(DemonstratorNode, ctx, task='bimanual_hands', n=1, use_recorder='true',
                 driver_timeout=1.0)
    _run(demo, 10.0)
    assert demo.exit_code == 1
    assert demo.results == []


def test_console_script_drives_sim_driver_and_exits_zero(launch_node):
    launch_node('sim_driver', params_file=config_file('sim_driver_lwr.yaml'),
                params={'time_constant': 0.02})
    demo = launch_node('demonstrator', params_file=config_file('demonstrator.yaml'),
                       params={'task': 'lwr_alpha', 'n': 2, 'samples': 4, 'rate': 20.0,
                               'use_recorder': 'auto', 'recorder_wait': 0.5})
    code = demo.proc.wait(timeout=40)
    out = demo.output()
    assert code == 0, out
    assert 'no recorder: only driving' in out
    assert '[1/2] sequence 0 (alpha 2.2 rad): 4 postures streamed at 20 Hz; done in' in out
    assert 'first and last postures reached' in out
    assert '[2/2] sequence 1 (alpha 2.3 rad)' in out
    assert 'done: 2/2 reached' in out


def test_wrong_robot_reported(ros_context):
    ctx = ros_context
    _node(SimDriverNode, ctx, robot='bimanual_arms')
    demo = _node(DemonstratorNode, ctx, task='lwr_plane', n=1, driver_timeout=0.5)
    _run(demo, 10.0)
    assert demo.exit_code == 1
    assert 'wrong robot' in demo.health.message
