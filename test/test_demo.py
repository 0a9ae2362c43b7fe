"""The demo end to end (``latent-control-demo --quick``), every node a real process."""

import importlib.util
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _have(module):
    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:
        return False


@pytest.mark.timeout(150)
def test_quick_demo_runs_reports_and_cleans_up(tmp_path):
    out = tmp_path / 'out'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', OMP_NUM_THREADS='1',
               OPENBLAS_NUM_THREADS='1', MKL_NUM_THREADS='1')
    demo = Path(sys.executable).parent / 'latent-control-demo'
    proc = subprocess.run([str(demo), '--quick', '--out', str(out)], env=env,
                          capture_output=True, text=True, timeout=140)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['seconds'] < 90, log
    rows = summary['rows']
    assert {r['scenario'] for r in rows} == {'bimanual_arms', 'lwr'}
    assert 'scenario' in log and 'task err [m]' in log  # the table is printed
    # no node process survives the demo
    ps = subprocess.run(['ps', '-eo', 'pid,args'], capture_output=True, text=True).stdout
    for line in ps.splitlines():
        assert str(out) not in line, f'a process of the demo is still running: {line}'
    if not _have('latent_control.nodes.sim_driver'):
        # without the simulated robot the demo cannot run: it must say so, loudly
        assert all(r['note'].startswith('FAILED') for r in rows), rows
        assert summary['failed']
        return
    failed = [r for r in rows if str(r.get('note', '')).startswith('FAILED')]
    assert not failed, log
    runs = [r for r in rows if r.get('task_error_m') is not None]
    assert len(runs) >= 3  # 2 quick starts + the DMP run
    for r in runs:
        assert r['loop_rate_hz'] > 5 and r['constraint_error_m'] >= 0
    dmp = [r for r in runs if r['scenario'] == 'lwr'][0]
    assert dmp['reached'], log
    assert (out / 'bimanual_arms_dataset.npz').exists() and (out / 'lwr_model.npz').exists()
    # the joint names are in the model files' metadata: no side files any more
    assert not list(out.glob('*.joints.json'))


def test_closed_loop_option_parses():
    from latent_control.demo import parse_args
    assert parse_args([]).closed_loop == 'config'
    assert parse_args(['--closed-loop', 'true']).closed_loop == 'true'
    with pytest.raises(SystemExit):
        parse_args(['--closed-loop', 'maybe'])
