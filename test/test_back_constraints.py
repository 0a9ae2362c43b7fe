"""Tests of latent_control.back_constraints (KBR back-constraints, thesis L277)."""

from latent_control.back_constraints import BackConstraint, rbf_kernel, THESIS_LENGTHSCALE
import numpy as np
import pytest
from scipy.optimize import check_grad
from sequence_data import smooth_sequences


def _data(N=30, D=5, seed=0):
    """Normalised data on a smooth 1-D curve in D dims and its true latent coordinate."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(-1, 1, N))
    Y = np.stack([np.sin((k + 1) * t) + 0.3 * k * t for k in range(D)], 1)
    Y = (Y - Y.mean(0)) / Y.std(0)
    return Y, t


def test_rbf_kernel_matches_naive_loop():
    rng = np.random.default_rng(0)
    A, B = rng.standard_normal((4, 3)), rng.standard_normal((5, 3))
    K = rbf_kernel(A, B, 1.7)
    naive = np.array([[np.exp(-np.sum((a - b) ** 2) / (2 * 1.7 ** 2)) for b in B] for a in A])
    np.testing.assert_allclose(K, naive, rtol=1e-12)


def test_defaults_and_median_lengthscale():
    Y, _ = _data()
    assert BackConstraint(Y, 2).lengthscale == pytest.approx(2.236, abs=1e-3)
    assert THESIS_LENGTHSCALE == pytest.approx(2.236, abs=1e-3)
    bc = BackConstraint(Y, 2, lengthscale='median')
    d = np.sqrt(((Y[:, None] - Y[None]) ** 2).sum(-1))[np.triu_indices(len(Y), 1)]
    assert bc.lengthscale == pytest.approx(np.median(d))


@pytest.mark.parametrize('bias', [False, True])
def test_gradient_matches_finite_differences(bias):
    Y, _ = _data(N=12)
    rng = np.random.default_rng(1)
    bc = BackConstraint(Y, 2, lengthscale=1.3, bias=bias)
    W = rng.standard_normal((12, 2))
    # a nonlinear scalar function of Z, so the chain rule is tested, not just linearity
    f = lambda th: np.sum(np.sin(bc.latent(th)) * W)                 # noqa: E731
    g = lambda th: bc.grad(th, np.cos(bc.latent(th)) * W)            # noqa: E731
    theta = rng.standard_normal(bc.n_params) * 0.3
    assert bc.n_params == (12 + bias) * 2
    err = check_grad(f, g, theta, epsilon=1e-6)
    assert err < 1e-6 * max(1.0, np.linalg.norm(g(theta)))


@pytest.mark.parametrize('bias', [False, True])
def test_initial_params_reproduce_smooth_initial_latent(bias):
    Y, t = _data(N=40)
    Z0 = np.stack([t, t ** 2], 1) + (3.0 if bias else 0.0)
    bc = BackConstraint(Y, 2, ridge=1e-6, bias=bias)
    theta = bc.initial_params(Z0)
    np.testing.assert_allclose(bc.latent(theta), Z0, atol=1e-3)
    # with a large ridge the map is smoother but no longer interpolates
    rough = BackConstraint(Y, 2, ridge=10.0, bias=bias)
    err_rough = np.abs(rough.latent(rough.initial_params(Z0)) - Z0).max()
    assert err_rough > 1e-2


def test_encoder_reproduces_training_latent_points_and_is_smooth():
    Y, t = _data(N=40)
    bc = BackConstraint(Y, 2, bias=True)
    rng = np.random.default_rng(2)
    theta = rng.standard_normal(bc.n_params)
    Z = bc.latent(theta)
    np.testing.assert_allclose(bc.encode(Y, theta), Z, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(bc.encode(Y[7], theta), Z[7], rtol=1e-12, atol=1e-12)
    # continuity: a small change of the posture gives a small change of the latent point
    dz = bc.encode(Y[7] + 1e-6, theta) - Z[7]
    assert np.linalg.norm(dz) < 1e-3


@pytest.mark.parametrize('kwargs, match', [
    ({'Yn': np.zeros(5)}, r'Yn must have shape \(N, D\)'),
    ({'Yn': np.full((4, 2), np.nan)}, 'finite'),
    ({'latent_dim': 0}, 'latent_dim'),
    ({'lengthscale': -1.0}, 'lengthscale'),
    ({'lengthscale': 'mean'}, 'lengthscale'),
    ({'ridge': -1.0}, 'ridge'),
])
def test_constructor_input_checks(kwargs, match):
    args = {'Yn': np.random.default_rng(0).standard_normal((6, 3)), 'latent_dim': 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        BackConstraint(args.pop('Yn'), args.pop('latent_dim'), **args)


def test_method_input_checks():
    Y, _ = _data(N=6, D=3)
    bc = BackConstraint(Y, 2)
    theta = np.zeros(bc.n_params)
    with pytest.raises(ValueError, match=r'theta must have shape \(n_params,\) = \(12,\)'):
        bc.latent(np.zeros(13))
    with pytest.raises(ValueError, match=r'Z0 must have shape \(N, Q\) = \(6, 2\)'):
        bc.initial_params(np.zeros((6, 3)))
    with pytest.raises(ValueError, match='Z0 must be finite'):
        bc.initial_params(np.full((6, 2), np.nan))
    with pytest.raises(ValueError, match=r'dZ must have shape'):
        bc.grad(theta, np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r'Y_new must have shape \(D,\) or \(M, D\) with D = 3'):
        bc.encode(np.zeros(4), theta)
    with pytest.raises(ValueError, match='Y_new must be finite'):
        bc.encode(np.full(3, np.inf), theta)


def test_bc_gplvm_encoder_reproduces_training_latent_points(tmp_path):
    gplvm = pytest.importorskip('latent_control.gplvm')
    Y, seq = smooth_sequences()
    model = gplvm.GPLVM(2, init='pca', seed=0, back_constraints=True).fit(Y, seq, 200)
    assert model.n_iter_ > 10
    Z = model.encode(Y, method='bc')
    np.testing.assert_allclose(Z, model.latent_, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.encode(Y[3], method='bc').reshape(-1), model.latent_[3],
                               rtol=1e-9, atol=1e-9)
    # the fitted latent points are the back-constraint map of the data
    bc = BackConstraint((Y - model.mean_) / model.scale_, 2)
    theta = bc.initial_params(model.latent_)
    np.testing.assert_allclose(bc.latent(theta), model.latent_, atol=1e-2)
    # the encoder is continuous: nearby postures map to nearby latent points
    Y_mid = 0.5 * (Y[:-1] + Y[1:])[seq[:-1] == seq[1:]]
    Z_mid = model.encode(Y_mid, method='bc')
    Z_pairs = 0.5 * (Z[:-1] + Z[1:])[seq[:-1] == seq[1:]]
    step = np.median(np.linalg.norm(np.diff(Z, axis=0), axis=1))
    assert np.max(np.linalg.norm(Z_mid - Z_pairs, axis=1)) < step
    # and survives a save / load round trip
    path = tmp_path / 'bc.npz'
    model.save(path)
    loaded = gplvm.GPLVM.load(path)
    np.testing.assert_allclose(loaded.encode(Y_mid, method='bc'), Z_mid, rtol=1e-9, atol=1e-12)
