"""The test harness itself: domains, in-process graph, service calls, params files."""

import os

from harness import ros_args, wait_until, write_params_file
from latent_control.ros_domains import acquire_domain_id, FIRST_ID, LAST_ID
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
import yaml


def test_domain_leases_are_exclusive(tmp_path, monkeypatch):
    monkeypatch.setenv('LATENT_CONTROL_DOMAIN_DIR', str(tmp_path))
    leases = [acquire_domain_id() for _ in range(LAST_ID - FIRST_ID + 1)]
    ids = sorted(lease.domain_id for lease in leases)
    assert ids == list(range(FIRST_ID, LAST_ID + 1))
    with pytest.raises(RuntimeError, match='leased'):
        acquire_domain_id()
    leases[0].release()
    again = acquire_domain_id()
    assert again.domain_id == leases[0].domain_id
    for lease in leases[1:] + [again]:
        lease.release()


def test_ros_domain_fixture_sets_environment(ros_domain):
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert os.path.isfile(os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'])


def test_ros_args_quotes_strings_and_lists():
    args = ros_args(params={'robot': 'lwr', 'joints': ['y', 'n'], 'rate': 50.0, 'on': True},
                    remaps={'joint_states': 'js'}, name='drv')
    assert args[:3] == ['--ros-args', '-r', '__node:=drv']
    assert '-p' in args and "joints:=['y', 'n']" in args
    assert "robot:='lwr'" in args and 'rate:=50.0' in args and 'on:=true' in args
    assert 'joint_states:=js' in args


def test_params_file_round_trip(tmp_path):
    path = write_params_file(tmp_path / 'p.yaml', {'rate': 10.0, 'robot': 'lwr'})
    assert yaml.safe_load(path.read_text()) == {
        '/**': {'ros__parameters': {'rate': 10.0, 'robot': 'lwr'}}}


def test_in_process_publish_subscribe_and_service(ros_context):
    node = ros_context.node('echo')
    calls = []

    def on_trigger(request, response):
        calls.append(1)
        response.success = True
        response.message = 'pong'
        return response

    node.create_service(Trigger, '~/ping', on_trigger)
    received = ros_context.collect('chatter', JointState)
    pub = ros_context.publisher('chatter', JointState)
    ros_context.wait_for_subscribers(pub, 1, timeout=10)

    def publish_until_received():
        msg = JointState(name=['a'], position=[1.5])
        pub.publish(msg)
        return len(received) > 0
    wait_until(publish_until_received, 10, 'a message on chatter', period=0.05)
    assert received.snapshot()[0].position[0] == 1.5
    assert ros_context.call_trigger('/echo/ping', timeout=10) == (True, 'pong')
    assert calls == [1]


def test_call_to_missing_service_times_out(ros_context):
    with pytest.raises(TimeoutError, match='not available'):
        ros_context.call_trigger('/nobody/here', timeout=0.5)
