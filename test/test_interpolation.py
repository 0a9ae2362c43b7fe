"""Tests of the interpolation experiments (thesis 2.3 and 4.4.1): scoring and shape."""

import sys
import types

from latent_control.experiments import interpolation as ip
from latent_control.robots import make_robot
import numpy as np
import pytest

DOWN = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope='module')
def robot():
    return make_robot('lwr')


@pytest.fixture(scope='module')
def small_set(robot):
    """Build a small position set: 9 upward lines at y in [-0.2, 0.2], swivel 4.2, 10 poses."""
    trajs = []
    for y in np.linspace(-0.2, 0.2, 9):
        ref, tr = None, []
        for z in np.linspace(0.3, 0.6, 10):
            ref = robot.ik([0.48, y, z], DOWN, 4.2, reference=ref)
            tr.append(ref)
        trajs.append(tr)
    return np.array(trajs)


@pytest.fixture
def fake_demos(monkeypatch, small_set):
    """Serve the small set as both LWR sets (the experiment only reads Y, sequences)."""
    def make_demonstrations(task, *, seed=0, n=None):
        s, t, d = small_set.shape
        return types.SimpleNamespace(Y=small_set.reshape(s * t, d),
                                     sequences=np.repeat(np.arange(s), t),
                                     joint_names=[f'j{i}' for i in range(d)], robot='lwr',
                                     task=task, info={})
    module = types.ModuleType('latent_control.demonstrations')
    module.make_demonstrations = make_demonstrations
    monkeypatch.setitem(sys.modules, 'latent_control.demonstrations', module)


def test_leave_out_widths():
    kept, targets = ip.leave_out(36, 1)
    np.testing.assert_array_equal(kept, list(range(0, 36, 2)) + [35])
    np.testing.assert_array_equal(targets, range(1, 35, 2))  # the gap 34-35 is empty
    kept, targets = ip.leave_out(36, 34)
    np.testing.assert_array_equal(kept, [0, 35])
    np.testing.assert_array_equal(targets, range(1, 35))
    kept, targets = ip.leave_out(36, 5)
    np.testing.assert_array_equal(kept, [0, 6, 12, 18, 24, 30, 35])
    assert targets.size == 25 and 31 not in targets  # short last gap kept, not scored
    for bad in (0, 35):
        with pytest.raises(ValueError, match='width'):
            ip.leave_out(36, bad)


def test_interpolate_between_is_exact_on_linear_and_cubic_data():
    kept = np.array([0, 3, 6, 9])
    targets = np.array([1, 2, 4, 8])
    lin = np.stack([2.0 * kept + 1.0, -kept], axis=-1)[:, None, :]  # (K, 1, 2)
    out = ip.interpolate_between(kept, lin, targets, 'linear')
    np.testing.assert_allclose(out[:, 0], np.c_[2.0 * targets + 1.0, -targets])
    cubic = (0.1 * kept ** 3 - kept)[:, None]
    out = ip.interpolate_between(kept, cubic, targets, 'spline')
    np.testing.assert_allclose(out[:, 0], 0.1 * targets ** 3 - targets, atol=1e-12)
    lin_on_cubic = ip.interpolate_between(kept, cubic, targets, 'linear')
    assert np.abs(lin_on_cubic[:, 0] - (0.1 * targets ** 3 - targets)).max() > 0.5
    with pytest.raises(ValueError, match='extrapolation'):
        ip.interpolate_between(kept, cubic, np.array([10]), 'linear')
    with pytest.raises(ValueError, match='kind'):
        ip.interpolate_between(kept, cubic, targets, 'cubic')


def test_score_perfect_interpolation_succeeds(robot, small_set):
    score = ip.score_trajectories(robot, small_set, small_set)
    assert score['success'].all()
    np.testing.assert_allclose(score['task_rmse'], 0.0, atol=1e-12)


def test_score_task_error_fails(robot, small_set):
    wrong = small_set.copy()
    wrong[..., 0] += 0.02  # base joint off by 0.02 rad: about 1 cm at the flange
    score = ip.score_trajectories(robot, wrong, small_set)
    assert not score['success'].any()
    assert (score['task_rmse'] > ip.TASK_RMSE_MAX).all()


def test_score_swivel_error_fails_with_correct_task_space(robot, small_set):
    # same flange poses, elbow swivelled by 0.05 rad: only the alpha criterion fails
    truth = small_set[:1]
    pos = robot.pose(truth[0])[0]
    wrong, ref = [], None
    for p in pos:
        ref = robot.ik(p, DOWN, 4.25, reference=ref)
        wrong.append(ref)
    score = ip.score_trajectories(robot, np.array([wrong]), truth)
    assert score['task_rmse'][0] < 1e-9
    assert abs(score['alpha_rmse'][0] - 0.05) < 1e-6
    assert not score['success'][0]


def test_score_input_check(robot, small_set):
    with pytest.raises(ValueError, match='q_pred'):
        ip.score_trajectories(robot, small_set[0], small_set[0])


def test_joint_space_spline_beats_linear(robot, small_set):
    kept, targets = ip.leave_out(small_set.shape[0], 1)
    errs = {}
    for kind in ('linear', 'spline'):
        q = ip.interpolate_between(kept, small_set[kept], targets, kind)
        errs[kind] = ip.score_trajectories(robot, q, small_set[targets])['task_rmse'].mean()
    assert errs['spline'] < errs['linear']


def _args(**kw):
    base = {'quick': True, 'seed': 0, 'json': None, 'figures': None,
            'methods': 'joint,pca,gplvm-lines', 'sets': 'alpha,position', 'noise': 'both',
            'widths': '1,3', 'max_iter': 15, 'subsample': 1, 'figure_width': 3}
    base.update(kw)
    return types.SimpleNamespace(**base)


def test_quick_interpolation_shape(fake_demos):
    res = ip.run_interpolation(_args())
    assert res['widths'] == [1, 3]
    keys = {'joint/linear', 'joint/spline', 'pca/linear', 'pca/spline', 'gplvm-lines/linear',
            'gplvm-lines/spline'}
    for set_name in ('alpha', 'position'):
        for tag in ('noise-free', 'noisy'):
            ratio = res['ratio'][set_name][tag]
            assert set(ratio) == keys
            for vals in ratio.values():
                assert len(vals) == 2 and all(0.0 <= v <= 1.0 for v in vals)
            assert res['n_targets'][set_name][tag] == [4, 6]
            latent_keys = keys - {'joint/linear', 'joint/spline'}
            assert set(res['p_value'][set_name][tag]) == latent_keys
    free = res['ratio']['position']['noise-free']
    assert free['joint/spline'][0] == 1.0  # dense, noise-free: spline interpolation works
    # noise (1/100 of each joint's std) raises the joint-space interpolation error
    rmse = res['task_rmse']['position']
    assert rmse['noisy']['joint/spline'][0] > 2 * rmse['noise-free']['joint/spline'][0]
    assert 'position/noise-free' in res['tables']


def test_quick_dmp_interpolation_shape(fake_demos):
    res = ip.run_dmp_interpolation(_args(methods='joint,tmp-gplvm-random', sets='position',
                                         noise='noisy', max_iter=10))
    ratio = res['ratio']['position']['noisy']
    assert set(ratio) == {'joint/dmp', 'tmp-gplvm-random/dmp'}
    assert all(len(v) == 2 for v in ratio.values())
    assert set(res['p_value']['position']['noisy']) == {'tmp-gplvm-random/dmp'}


def test_methods_parsing():
    assert ip._parse_methods('joint,gpdm')[1:] == [f'gpdm-{i}' for i in ip.INITS]
    with pytest.raises(ValueError, match='unknown method'):
        ip._parse_methods('umap')


def test_cli_registers_both_subcommands():
    from latent_control.experiments.cli import build_parser
    parser = build_parser()
    for name in ('interpolation', 'dmp-interpolation'):
        args = parser.parse_args([name, '--quick', '--methods', 'joint'])
        assert args.func is not None and args.quick


def test_make_continuous_keeps_kinematics_and_removes_branch_jumps(robot, small_set):
    flipped = small_set.copy()
    # FK-equivalent branch flips and 2 pi shifts on some postures
    flipped[2:5, :, 0] += np.pi
    flipped[2:5, :, 1] *= -1.0
    flipped[2:5, :, 2] += np.pi
    flipped[6, 3:, 4] += np.pi
    flipped[6, 3:, 5] *= -1.0
    flipped[6, 3:, 6] += np.pi - 2 * np.pi
    np.testing.assert_allclose(robot.pose(flipped)[0], robot.pose(small_set)[0], atol=1e-12)
    assert np.abs(np.diff(flipped, axis=0)).max() > 3.0
    smooth = ip.make_continuous(flipped)
    np.testing.assert_allclose(smooth, small_set, atol=1e-9)
    np.testing.assert_allclose(robot.swivel(smooth), robot.swivel(flipped), atol=1e-9)


def test_failed_fit_is_recorded_as_no_success(fake_demos, monkeypatch):
    real = ip._Fitted

    def flaky(method, train, **kw):
        if method == 'pca':
            raise np.linalg.LinAlgError('not positive definite')
        return real(method, train, **kw)
    monkeypatch.setattr(ip, '_Fitted', flaky)
    res = ip.run_interpolation(_args(methods='joint,pca', sets='position', noise='free'))
    assert res['ratio']['position']['noise-free']['pca/linear'] == [0.0, 0.0]
    assert len(res['failures']) == 2 and res['failures'][0]['method'] == 'pca'
    assert res['ratio']['position']['noise-free']['joint/spline'][0] == 1.0
