"""Behavioural tests of the discrete DMP (thesis eq. 4.1-4.3, Fig. 4.2, Fig. 4.3)."""

import math

from latent_control.dmp import DMP, transition
import numpy as np
import pytest
from scipy.linalg import expm


def _demo(n=100, duration=1.0):
    """Smooth 2-D demonstration of n samples (the benchmark curve)."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    Y = np.c_[0.5 * np.sin(np.pi * s) + s, 0.3 * np.cos(1.5 * np.pi * s) - s ** 2]
    return t, Y


def _rest_demo(n=100):
    """2-D demonstration starting at rest (zero start velocity), for exact scaling."""
    t = np.linspace(0.0, 1.0, n)
    mj = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    bump = 16 * t ** 2 * (1 - t) ** 2
    return t, np.c_[mj + 0.3 * bump, -0.5 * mj + 0.4 * bump]


def _rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_transition_matches_matrix_exponential():
    # closed-form 2x2 transition == expm of the augmented system, for critical,
    # over- and under-damped constants
    for a_v, b_v in ((25.0, 25.0 / 4), (25.0, 2.0), (10.0, 10.0)):
        h = 0.037
        big = np.zeros((3, 3))
        big[0, 1] = 1.0
        big[1, 0], big[1, 1], big[1, 2] = -a_v * b_v, -a_v, 1.0
        ref = expm(big * h)
        p00, p01, p10, p11, g0, g1 = transition(h, a_v, b_v)
        np.testing.assert_allclose([[p00, p01, g0], [p10, p11, g1]], ref[:2], atol=1e-12)


def test_reproduces_demonstration():
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    out = dmp.rollout()
    assert out.shape == Y.shape
    # far below the interpolation success criterion (0.0032) and the 0.002 target
    assert _rmse(out, Y) < 2e-4
    np.testing.assert_allclose(out[0], Y[0])


def test_reproduces_non_uniform_sampling():
    t = np.sort(np.r_[0.0, np.random.default_rng(0).uniform(0, 1, 148), 1.0])
    Y = np.c_[np.sin(2 * t), t ** 2]
    out = DMP().fit(t, Y).rollout(n_steps=200)
    ref = np.c_[np.sin(2 * np.linspace(0, 1, 200)), np.linspace(0, 1, 200) ** 2]
    assert _rmse(out, ref) < 2e-3


def test_reproduces_short_demonstration():
    # 20 samples for 40 basis functions (the LWR trajectories): the spline-sampled
    # forcing target keeps the reproduction exact at and between the samples
    t, Y = _demo(n=20)
    dmp = DMP().fit(t, Y)
    assert _rmse(dmp.rollout(), Y) < 1e-4
    fine_t = np.linspace(0.0, 1.0, 199)
    ref = np.c_[0.5 * np.sin(np.pi * fine_t) + fine_t,
                0.3 * np.cos(1.5 * np.pi * fine_t) - fine_t ** 2]
    assert _rmse(dmp.rollout(n_steps=199), ref) < 2e-3


def test_coarse_output_steps_are_substepped():
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    fine = dmp.rollout(dt=0.002, n_steps=501)
    coarse = dmp.rollout(dt=0.05, n_steps=21)  # 2.5 basis spacings per output step
    np.testing.assert_allclose(coarse, fine[::25], atol=5e-4)
    dmp.reset()
    stepped = [dmp.step(0.05) for _ in range(20)]
    np.testing.assert_allclose(np.array(stepped), coarse[1:], atol=1e-9)


def test_cached_fit_map_equals_direct_regression():
    # the first fit on a time grid regresses directly, later ones use the cached
    # linear map samples -> weights: same weights
    t = np.linspace(0.0, 1.3, 37)
    Y = np.c_[np.sin(2 * t), np.cos(t), t ** 3]
    first = DMP().fit(t, Y).weights_
    second = DMP().fit(t, Y).weights_
    third = DMP().fit(t, 2 * Y).weights_
    np.testing.assert_allclose(second, first, rtol=1e-9, atol=1e-9 * np.abs(first).max())
    np.testing.assert_allclose(third, 2 * first, rtol=1e-9, atol=1e-9 * np.abs(first).max())


def test_reaches_goal_also_when_modulated():
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    goal = Y[-1] + np.array([0.3, -0.2])
    out = dmp.rollout(y0=Y[0] - 0.1, goal=goal, n_steps=301, dt=0.01)  # 3 durations
    np.testing.assert_allclose(out[-1], goal, atol=1e-6)
    assert np.abs(out[-1] - out[-2]).max() < 1e-7  # at rest


def test_translation_translates_the_trajectory():
    # Fig. 4.3(a): start and goal moved by the same offset
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    offset = np.array([0.7, -1.3])
    out = dmp.rollout(y0=Y[0] + offset, goal=Y[-1] + offset)
    np.testing.assert_allclose(out, dmp.rollout() + offset, atol=1e-12)


@pytest.mark.parametrize('factor', [0.5, 2.0, -1.0])
def test_scaling_scales_the_trajectory(factor):
    # Fig. 4.3(b, c): (g - y0) scaled -> trajectory scaled about its start
    t, Y = _rest_demo()
    dmp = DMP().fit(t, Y)
    base = dmp.rollout()
    goal = Y[0] + factor * (Y[-1] - Y[0])
    # the start velocity (from the first two samples) is kept fixed by default;
    # scaled with the rest, the whole trajectory scales exactly
    out = dmp.rollout(goal=goal, v0=factor * dmp.v0_)
    np.testing.assert_allclose(out - Y[0], factor * (base - Y[0]), atol=1e-9)
    # with the fixed start velocity only the first part differs, and little
    fixed = dmp.rollout(goal=goal)
    assert np.abs(fixed - out)[30:].max() < 2e-3


def test_recovers_from_perturbations():
    # Fig. 4.2: kicked at the start and during the movement, the DMP returns to the
    # learnt trajectory and reaches the goal (attractor property)
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    dt = t[1] - t[0]
    dense = dmp.rollout(dt=dt, n_steps=300)
    rng = np.random.default_rng(3)
    dmp.reset()  # y0 (and so the scale) as learnt; the state is then perturbed
    path = [Y[0] + np.array([0.1, -0.15])]
    for k in range(299):
        y = path[-1] if k == 0 else None
        if k in (20, 45):
            y = path[-1] + rng.normal(0.0, 0.1, 2)
        path.append(dmp.step(dt, y=y))
    path = np.array(path[1:])
    err = np.linalg.norm(path - dense[1:], axis=1)
    assert err[0] > 0.1
    assert err[25] > 0.02  # the kick was felt
    assert err[90:].max() < 5e-3  # and forgotten 0.45 s later
    assert err[200:].max() < 1e-5
    np.testing.assert_allclose(path[-1], Y[-1], atol=1e-4)


@pytest.mark.parametrize('tau', [0.5, 2.0])
def test_tau_changes_speed(tau):
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    dt = t[1] - t[0]
    fast = dmp.rollout(tau=tau, dt=dt / tau)  # same number of samples, time / tau
    assert fast.shape == Y.shape
    np.testing.assert_allclose(fast, dmp.rollout(), atol=1e-10)
    # default sampling covers duration / tau
    assert abs(dmp.rollout(tau=tau, dt=dt).shape[0] - (99 / tau + 1)) <= 1


def test_step_velocity_scales_with_tau():
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    v = {}
    for tau in (1.0, 2.0):
        dmp.reset(tau=tau)
        for _ in range(20):
            dmp.step(0.01 / tau)
        v[tau] = dmp.velocity
    np.testing.assert_allclose(v[2.0], 2 * v[1.0], rtol=1e-6)


def test_degenerate_goal_guard_rotates():
    # second dimension returns to its start: g* - y0* ~ 0 there
    t = np.linspace(0, 1, 100)
    Y = np.c_[t, 0.3 * np.sin(np.pi * t) + 1e-4 * t]
    guarded = DMP().fit(t, Y)
    rot = guarded.rotation_
    np.testing.assert_allclose(rot @ rot.T, np.eye(2), atol=1e-12)
    assert math.isclose(np.linalg.det(rot), 1.0)
    dw = rot @ (Y[-1] - Y[0])
    np.testing.assert_allclose(np.abs(dw), np.linalg.norm(Y[-1] - Y[0]) / math.sqrt(2))
    assert _rmse(guarded.rollout(), Y) < 2e-4  # reproduction unaffected
    goal = Y[-1] + np.array([0.0, 0.1])
    bounded = guarded.rollout(goal=goal, n_steps=301, dt=0.01)
    assert np.abs(bounded).max() < 2.0
    np.testing.assert_allclose(bounded[-1], goal, atol=1e-5)
    # without the guard the amplitude explodes (scale 0.1 / 1e-4 = 1000)
    raw = DMP(rotate=False).fit(t, Y).rollout(goal=goal)
    assert np.abs(raw).max() > 20.0


def test_exactly_degenerate_uses_unit_scale():
    # 1-D demo returning to its start: no rotation possible, scale fixed to 1
    t = np.linspace(0, 1, 100)
    Y = (0.3 * np.sin(np.pi * t))[:, None]
    dmp = DMP().fit(t, Y)
    assert _rmse(dmp.rollout(), Y) < 2e-4
    out = dmp.rollout(goal=[0.1], n_steps=301, dt=0.01)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out[-1], [0.1], atol=1e-5)


def test_step_equals_rollout():
    t, Y = _demo()
    dmp = DMP().fit(t, Y)
    y0, goal, tau, dt = Y[0] + [0.05, 0.1], Y[-1] - [0.2, 0.0], 1.3, 0.004
    ref = dmp.rollout(y0=y0, goal=goal, tau=tau, dt=dt, n_steps=400)
    dmp.reset(y0=y0, goal=goal, tau=tau)
    out = [dmp.step(dt) for _ in range(399)]
    np.testing.assert_allclose(np.array(out), ref[1:], atol=1e-9)
    assert math.isclose(dmp.time, 399 * dt)
    assert 0 < dmp.phase < 1


def test_step_equals_rollout_in_rotated_frame():
    t = np.linspace(0, 1, 50)
    Y = np.c_[t, np.sin(np.pi * t), 0.5 * t]
    dmp = DMP(rotate=True).fit(t, Y)
    ref = dmp.rollout(goal=Y[-1] + 0.1, dt=0.01, n_steps=120)
    dmp.reset(goal=Y[-1] + 0.1)
    out = [dmp.step(0.01) for _ in range(119)]
    np.testing.assert_allclose(np.array(out), ref[1:], atol=1e-9)


@pytest.mark.parametrize('kwargs', [
    {'n_basis': 1}, {'n_basis': 2.5}, {'a_v': 0.0}, {'b_v': -1.0}, {'a_xi': np.nan},
    {'overlap': 1.0}, {'rotate': 'yes'}, {'reg': -1.0},
])
def test_constructor_checks(kwargs):
    with pytest.raises(ValueError):
        DMP(**kwargs)


@pytest.mark.parametrize('t, Y, word', [
    (np.linspace(0, 1, 2), np.zeros((2, 2)), 't'),
    (np.linspace(0, 1, 10), np.zeros(10), 'Y'),
    (np.linspace(0, 1, 10), np.zeros((9, 2)), 'Y'),
    (np.r_[0, 1, 1, 2.0], np.zeros((4, 1)), 'increasing'),
    (np.linspace(0, 1, 4), np.full((4, 1), np.nan), 'finite'),
])
def test_fit_input_checks(t, Y, word):
    with pytest.raises(ValueError, match=word):
        DMP().fit(t, Y)


def test_rollout_and_step_input_checks():
    t, Y = _demo()
    with pytest.raises(RuntimeError):
        DMP().rollout()
    dmp = DMP().fit(t, Y)
    for kwargs, word in (({'y0': [0.0]}, 'y0'), ({'goal': np.zeros(3)}, 'goal'),
                         ({'tau': 0.0}, 'tau'), ({'dt': -0.1}, 'dt'),
                         ({'n_steps': 0}, 'n_steps'), ({'tau': 'x'}, 'tau')):
        with pytest.raises(ValueError, match=word):
            dmp.rollout(**kwargs)
    with pytest.raises(RuntimeError):
        dmp.step(0.01)
    dmp.reset()
    with pytest.raises(ValueError, match='dt'):
        dmp.step(0.0)
    with pytest.raises(ValueError, match='y'):
        dmp.step(0.01, y=np.zeros(3))
