"""
Fixtures shared by every test.

One ROS domain per test, in-process nodes on a private context, and real node
processes started through their console scripts.
"""

import os

# pytest puts this directory on sys.path (rootdir conftest, prepend import mode).
from harness import (
    FAST_DISCOVERY_PROFILE, LaunchedNode, ros_args, RosTestContext, write_params_file)
from latent_control.ros_domains import acquire_domain_id
import pytest


@pytest.fixture
def ros_domain(monkeypatch):
    """
    Lease a ROS domain id for this test and put it in the environment.

    Also sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the quick-discovery Fast
    DDS profile, which child processes inherit. Returns the id.
    """
    lease = acquire_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', str(FAST_DISCOVERY_PROFILE))
    for var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
        monkeypatch.setenv(var, '1')
    try:
        yield lease.domain_id
    finally:
        lease.release()


@pytest.fixture
def ros_context(ros_domain):
    """Yield a :class:`harness.RosTestContext` in this test's domain, shut down afterwards."""
    ctx = RosTestContext(ros_domain)
    try:
        yield ctx
    finally:
        ctx.shutdown()


@pytest.fixture
def launch_node(ros_domain, tmp_path):
    """
    Start nodes as subprocesses through their console scripts.

    The fixture is a function ``launch_node(executable, params_file=None, params=None,
    remaps=None, name=None, extra_args=())`` returning a :class:`harness.LaunchedNode`.
    Every process started here is stopped (SIGINT, then SIGKILL) at teardown.
    """
    launched = []

    def launch(executable, params_file=None, params=None, remaps=None, name=None,
               extra_args=()):
        env = dict(os.environ)
        env['PYTHONUNBUFFERED'] = '1'
        args = list(extra_args) + ros_args(params_file, params, remaps, name)
        log = tmp_path / f'{name or executable}-{len(launched)}.log'
        node = LaunchedNode(executable, args, env, log)
        launched.append(node)
        return node

    try:
        yield launch
    finally:
        for node in launched:
            node.stop(timeout=5.0)


@pytest.fixture
def params_file(tmp_path):
    """
    Write ROS 2 parameter YAML files into the test's temporary directory.

    The fixture is a function ``params_file(params, node='/**', name='params.yaml')``
    returning the path.
    """
    def write(params, node='/**', name='params.yaml'):
        return write_params_file(tmp_path / name, params, node)
    return write
