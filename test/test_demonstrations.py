"""Demonstration sets: sizes, constraints, limits, continuity, determinism."""

from latent_control.demonstrations import (
    constraint_error, Demonstrations, LWR_ROTATION, make_demonstrations, TASKS)
from latent_control.robots import make_robot
import numpy as np
import pytest

SIZES = {'bimanual_hands': (200, 4, None), 'bimanual_arms': (123, 4, None),
         'lwr_plane': (100, 7, None), 'lwr_alpha': (720, 7, 36),
         'lwr_position': (720, 7, 36)}


@pytest.fixture(scope='module')
def sets():
    return {task: make_demonstrations(task) for task in TASKS}


@pytest.mark.parametrize('task', TASKS)
def test_sizes_and_fields(sets, task):
    demo = sets[task]
    n, d, n_seq = SIZES[task]
    assert isinstance(demo, Demonstrations)
    assert demo.Y.shape == (n, d)
    assert np.all(np.isfinite(demo.Y))
    assert demo.task == task
    robot = make_robot(demo.robot)
    assert demo.joint_names == robot.joint_names
    if n_seq is None:
        assert demo.sequences is None
    else:
        assert demo.sequences.shape == (n,)
        assert demo.n_sequences == n_seq
        assert np.all(np.diff(demo.sequences) >= 0)
        assert demo.sequence(3).shape == (20, 7)


@pytest.mark.parametrize('task', TASKS)
def test_constraint_holds_on_demonstrations(sets, task):
    assert np.max(constraint_error(task, sets[task].Y)) < 1e-9


@pytest.mark.parametrize('task, scale', [
    ('bimanual_hands', 0.05), ('bimanual_arms', 0.05), ('lwr_plane', 0.05),
    ('lwr_position', 0.05), ('lwr_alpha', 0.05)])
def test_constraint_error_detects_violations(sets, task, scale):
    y = sets[task].Y[:20]
    noisy = y + scale * np.random.default_rng(0).normal(size=y.shape)
    assert np.median(constraint_error(task, noisy)) > 1e-3


def test_constraint_error_closed_form():
    # Hands: right hand 0.1 m above instead of beside the left.
    assert constraint_error('bimanual_hands', np.array([0, 0, 0, 0.1])) == \
        pytest.approx(np.sqrt(0.02))
    # LWR straight up: flange at x = 0, i.e. 0.48 m from the plane x = 0.48.
    assert constraint_error('lwr_plane', np.zeros(7)) == pytest.approx(0.48)
    assert constraint_error('lwr_alpha', np.zeros(7)) == pytest.approx(np.hypot(0.48, 0.04))
    with pytest.raises(ValueError, match='q must have shape'):
        constraint_error('lwr_plane', np.zeros(4))
    with pytest.raises(ValueError, match='task must be one of'):
        constraint_error('juggling', np.zeros(4))


@pytest.mark.parametrize('task', ['bimanual_hands', 'bimanual_arms', 'lwr_plane',
                                  'lwr_position'])
def test_inside_limits(sets, task):
    demo = sets[task]
    robot = make_robot(demo.robot)
    assert np.all((demo.Y >= robot.lower) & (demo.Y <= robot.upper))


def test_alpha_set_limits_are_reported(sets):
    demo = sets['lwr_alpha']
    robot = make_robot('lwr')
    info = demo.info
    out = {r['value'] for r in info['alpha_out_of_limits']}
    # The thesis range 2.2..5.7 leaves the limits (joint 2) only at its top end.
    assert out == {5.5, 5.6, 5.7}
    assert len(info['alpha_within_limits']) == 33
    for s, alpha in enumerate(info['alphas']):
        inside = robot.within_limits(demo.sequence(s)).all()
        assert inside == (round(float(alpha), 1) not in out)


@pytest.mark.parametrize('task', ['lwr_alpha', 'lwr_position'])
def test_dlr_sets_match_task_space_and_swivel(sets, task):
    demo = sets[task]
    robot = make_robot('lwr')
    p, r = robot.pose(demo.Y)
    assert np.allclose(p, demo.info['task_positions'].reshape(-1, 3), atol=1e-9)
    assert np.allclose(r, LWR_ROTATION, atol=1e-9)
    assert np.allclose(robot.swivel(demo.Y), demo.info['swivel'], atol=1e-9)
    pts = demo.info['task_positions']
    # Straight upward: x, y constant along each trajectory, z increasing.
    assert np.allclose(np.diff(pts[:, :, :2], axis=1), 0)
    assert np.all(np.diff(pts[:, :, 2], axis=1) > 0)
    if task == 'lwr_alpha':
        assert np.allclose(demo.info['alphas'], np.arange(22, 58) / 10)
    else:
        assert np.allclose(pts[[0, -1], 0, :2], [[0.48, -0.41], [0.48, 0.49]])
        assert np.allclose(demo.info['alphas'], 4.2)


@pytest.mark.parametrize('task, max_step, max_across', [
    ('lwr_alpha', 0.2, 0.6), ('lwr_position', 0.2, 0.2)])
def test_dlr_trajectories_continuous_without_branch_flips(sets, task, max_step, max_across):
    demo = sets[task]
    Q = demo.Y.reshape(36, 20, 7)
    assert np.abs(np.diff(Q, axis=1)).max() < max_step
    assert np.abs(np.diff(Q, axis=0)).max() < max_across
    # Refining 4x gives the same postures at the shared heights and steps 4x smaller:
    # a branch flip would show as a jump that does not shrink.
    fine = make_demonstrations(task, samples=77).Y.reshape(36, 77, 7)
    assert np.allclose(fine[:, ::4], Q, atol=1e-9)
    assert np.abs(np.diff(fine, axis=1)).max() < max_step / 3
    signs = np.sign(Q[:, :, [1, 3]])
    assert np.all(signs == signs[0, 0])


def test_plane_set_on_one_smooth_branch(sets):
    demo = sets['lwr_plane']
    robot = make_robot('lwr')
    p, r = robot.pose(demo.Y)
    assert np.allclose(r, LWR_ROTATION, atol=1e-9)
    assert np.allclose(robot.swivel(demo.Y), 4.2, atol=1e-9)
    assert np.all((p[:, 1] >= -0.41) & (p[:, 1] <= 0.49) & (p[:, 2] >= 0.4) & (p[:, 2] <= 0.8))
    # Same branch as the position set, which covers the same plane region.
    pos = sets['lwr_position'].Y
    nearest = np.min(np.linalg.norm(demo.Y[:, None] - pos[None], axis=-1), axis=1)
    assert nearest.max() < 0.3


def test_arms_set_geometry(sets):
    demo = sets['bimanual_arms']
    hands = make_robot('bimanual_arms').end_effectors(demo.Y)
    r = np.linalg.norm(hands[..., :2], axis=-1)
    assert np.all((r >= 0.4 - 1e-9) & (r <= 2.1 + 1e-9))
    assert np.all(hands[:, 0, 1] >= 0)
    assert np.all(demo.Y[:, [1, 3]] > 0)


def test_hands_set_box(sets):
    y = sets['bimanual_hands'].Y
    assert np.all((y >= -0.5) & (y <= 1.5))
    # Spread over the box, not clumped.
    assert y[:, 0].min() < -0.3 and y[:, 0].max() > 1.2


@pytest.mark.parametrize('task', ['bimanual_hands', 'bimanual_arms', 'lwr_plane'])
def test_deterministic_from_seed(task):
    a = make_demonstrations(task, seed=5, n=10)
    b = make_demonstrations(task, seed=5, n=10)
    c = make_demonstrations(task, seed=6, n=10)
    assert a.Y.shape[0] == 10
    assert np.array_equal(a.Y, b.Y)
    assert not np.allclose(a.Y, c.Y)


def test_noise_and_n_for_sequences():
    clean = make_demonstrations('lwr_position', n=4)
    assert clean.Y.shape == (80, 7) and clean.n_sequences == 4
    noisy = make_demonstrations('lwr_position', n=4, noise=0.01, seed=1)
    again = make_demonstrations('lwr_position', n=4, noise=0.01, seed=1)
    assert np.array_equal(noisy.Y, again.Y)
    assert np.array_equal(noisy.info['Y_clean'], clean.Y)
    ratio = (noisy.Y - clean.Y).std(axis=0) / clean.Y.std(axis=0)
    assert np.all((ratio > 0.005) & (ratio < 0.02))


@pytest.mark.parametrize('kwargs, match', [
    ({'task': 'nope'}, 'task must be one of'), ({'task': 'lwr_plane', 'n': 0}, 'n must be'),
    ({'task': 'lwr_alpha', 'samples': 1}, 'samples'),
    ({'task': 'lwr_alpha', 'noise': -1}, 'noise')])
def test_bad_arguments(kwargs, match):
    task = kwargs.pop('task')
    with pytest.raises(ValueError, match=match):
        make_demonstrations(task, **kwargs)
