"""Tests of the out-of-sample encoders (thesis 5.3.1)."""

from latent_control.encoders import GPEncoder, LLEncoder, MLEncoder
from latent_control.gplvm import GPLVM
from latent_control.kernels import kernel_matrix, KernelParams
import numpy as np
import pytest


@pytest.fixture(scope='module')
def model():
    rng = np.random.default_rng(0)
    t = np.linspace(-1.5, 1.5, 60)
    Z = np.column_stack([t, 0.6 * np.sin(2 * t)]) + 0.05 * rng.standard_normal((60, 2))
    K = kernel_matrix(Z, KernelParams(1.0, 1.2, 1e-6, 1e-6))
    Y = np.linalg.cholesky(K) @ rng.standard_normal((60, 6))
    return GPLVM(2, init=Z, seed=0).fit(Y, max_iter=100)


def _near_samples(model, n=60, seed=1):
    rng = np.random.default_rng(seed)
    Z = model.latent_
    return Z[rng.integers(len(Z), size=n)] + 0.1 * Z.std(0) * rng.standard_normal((n, 2))


def _nmse(Ze, Zt, Z):
    return np.mean((Ze - Zt) ** 2, axis=1) / np.mean(np.var(Z, axis=0))


def test_ml_recovers_decoded_points(model):
    Zs = _near_samples(model)
    Y, _ = model.decode(Zs)
    Ze = model.encode(Y, 'ml')
    assert Ze.shape == Zs.shape
    assert _nmse(Ze, Zs, model.latent_).max() < 1e-6
    enc = model.encoder('ml')
    assert enc.last_residual_.max() < 1e-10
    assert np.all(np.isfinite(enc.last_objective_))
    # one posture (D,) gives one row
    np.testing.assert_allclose(model.encode(Y[0], 'ml'), Ze[:1], atol=1e-8)


def test_ml_jacobian_matches_fd(model):
    enc = model.encoder('ml')
    z = np.array([[0.2, -0.1], [1.0, 0.3]])
    mu, J = enc._mean_jac(z)
    # (the fitted noise is tiny, so K^-1 Y is large and roundoff shows at ~1e-6)
    np.testing.assert_allclose(mu, model.predict_normalised(z)[0], rtol=1e-5, atol=1e-7)
    h = 1e-4
    for q in range(2):
        dz = np.zeros_like(z)
        dz[:, q] = h
        num = (enc._mean(z + dz) - enc._mean(z - dz)) / (2 * h)
        np.testing.assert_allclose(J[:, :, q], num, rtol=1e-6, atol=1e-8)


def test_ml_thesis_variant_single_start(model):
    Zs = _near_samples(model, n=20, seed=2)
    Yn = model._normalise_new(model.decode(Zs)[0])
    plain = MLEncoder(model.latent_, model._Yn, model._alpha, model._Kinv, model.kernel_,
                      retry_starts=0, grid_starts=0)
    Ze = plain.encode(Yn)
    # starts at the nearest training posture and never gets worse than that start
    _, idx = plain._tree.query(Yn)
    start_res = np.sum((Yn - model.predict_normalised(model.latent_[idx])[0]) ** 2, 1)
    assert np.all(plain.last_residual_ * Yn.shape[1] <= start_res + 1e-15)
    assert np.median(_nmse(Ze, Zs, model.latent_)) < 1e-6


def test_gp_encoder_regression(model):
    enc = model.encoder('gp')
    assert isinstance(enc, GPEncoder)
    Ztr = model.encode(model.decode(model.latent_)[0], 'gp')
    assert _nmse(Ztr, model.latent_, model.latent_).mean() < 0.05
    # continuity: a small change in posture gives a small change in latent point
    Y0, _ = model.decode(model.latent_[:1])
    dz = model.encode(Y0 + 1e-6, 'gp') - model.encode(Y0, 'gp')
    assert np.abs(dz).max() < 1e-3
    # far from the data it decays to the bias-driven latent mean
    far = model.encode(np.full((1, 6), 1e3), 'gp')
    np.testing.assert_allclose(far[0], enc._bias_term, atol=1e-8)
    # hyperparameters maximise the marginal likelihood (better than the start)
    start = GPEncoder(model._Yn, model.latent_, fit_hyperparameters=False)
    from latent_control.gplvm import gp_neg_log_likelihood
    nll0 = gp_neg_log_likelihood(model._Yn, start.kernel, model.latent_)[0]
    assert enc.nll_ <= nll0


def test_ll_encoder_weights(model):
    # a linear map is inverted exactly by affine (sum-to-one) neighbour weights
    rng = np.random.default_rng(4)
    Z = rng.uniform(-1, 1, size=(80, 2))
    A = rng.standard_normal((2, 6))
    enc = LLEncoder(Z @ A + 1.0, Z, k=8, reg=1e-12)
    Zq = rng.uniform(-0.5, 0.5, size=(10, 2))
    np.testing.assert_allclose(enc.encode(Zq @ A + 1.0), Zq, atol=1e-6)
    # the default regulariser keeps training postures close to their own points
    Ze = LLEncoder(model._Yn, model.latent_).encode(model._Yn[:10])
    assert _nmse(Ze, model.latent_[:10], model.latent_).max() < 0.05
    assert model.encode(model.decode(model.latent_[:3])[0], 'll').shape == (3, 2)


def test_bootstrap_encoder_extends_training_set(model):
    enc = model.encoder('gp+ml')
    assert enc.X.shape[0] > model.latent_.shape[0]
    Zs = _near_samples(model, seed=3)
    Y, _ = model.decode(Zs)
    err_boot = _nmse(model.encode(Y, 'gp+ml'), Zs, model.latent_)
    err_gp = _nmse(model.encode(Y, 'gp'), Zs, model.latent_)
    assert np.mean(err_boot) <= np.mean(err_gp) * 1.05


def test_encode_bad_shapes(model):
    with pytest.raises(ValueError, match='D = 6'):
        model.encoder('gp').encode(np.zeros((2, 5)))
    with pytest.raises(ValueError, match='n_starts'):
        MLEncoder(model.latent_, model._Yn, model._alpha, model._Kinv, model.kernel_,
                  n_starts=0)


def _gp_encoder_checks(model, Y):
    """Training postures encode close by; the map is not constant and continuous."""
    Z = model.latent_
    spread = np.sqrt(np.sum(np.var(Z, axis=0)))
    Ze = model.encode(Y, 'gp')
    err = np.linalg.norm(Ze - Z, axis=1)
    assert err.max() < 0.1 * spread, (err.max(), spread)
    assert np.all(np.std(Ze, axis=0) > 0.5 * np.std(Z, axis=0))
    # between two training postures the encoding moves gradually (no jumps)
    i, j = 0, len(Y) // 2
    t = np.linspace(0.0, 1.0, 201)[:, None]
    Zl = model.encode((1 - t) * Y[i] + t * Y[j], 'gp')
    steps = np.linalg.norm(np.diff(Zl, axis=0), axis=1)
    assert steps.max() < 0.05 * spread, steps.max()
    return err.max() / spread


def test_gp_encoder_training_postures_synthetic(model):
    Y = model.decode(model.latent_)[0]
    _gp_encoder_checks(model, Y)
    # a small synthetic model fitted from PCA
    rng = np.random.default_rng(0)
    Zt = rng.standard_normal((30, 2))
    K = kernel_matrix(Zt, KernelParams(1.0, 1.0, 1e-8, 1e-4))
    Ys = np.linalg.cholesky(K) @ rng.standard_normal((30, 5))
    small = GPLVM(2, seed=0).fit(Ys, max_iter=200)
    _gp_encoder_checks(small, Ys)
    enc = small.encoder('gp')
    assert enc.kernel.noise <= 1e-4 * np.mean(np.var(small.latent_, axis=0)) * (1 + 1e-9)


def test_gp_encoder_lwr_position_tmp_random_start():
    """A random-start TmP-GPLVM (once: encoder noise 0.08, training errors up to 2.1)."""
    from latent_control.demonstrations import make_demonstrations
    demo = make_demonstrations('lwr_position')
    keep = np.isin(demo.sequences, np.unique(demo.sequences)[::3])
    Y, seq = demo.Y[keep], demo.sequences[keep]
    model = GPLVM(2, init='random', seed=0, template_prior=True).fit(Y, seq, 100)
    _gp_encoder_checks(model, Y)


def test_gp_encoder_bimanual_training_postures():
    from latent_control.demonstrations import make_demonstrations
    demo = make_demonstrations('bimanual_arms')
    model = GPLVM(2, seed=0).fit(demo.Y, max_iter=150)
    _gp_encoder_checks(model, demo.Y)


def test_ml_grid_refine_nearest_grid_points(model):
    """The grid retry refines the grid points decoding nearest; 4 of 64 find the preimage."""
    enc = MLEncoder(model.latent_, model._Yn, model._alpha, model._Kinv, model.kernel_,
                    retry_starts=0, grid_refine=4)
    Zs = _near_samples(model, n=40, seed=3)
    Yn = model.predict_normalised(Zs)[0]
    starts = enc._grid_starts(Yn)
    assert starts.shape == (40, 4, 2)
    d = np.sum((Yn[:, None, :] - enc._mean(enc._grid)[None]) ** 2, axis=2)
    nearest = np.sort(np.argsort(d, axis=1)[:, :4], axis=1)
    got = np.array([[np.flatnonzero(np.all(enc._grid == s, axis=1))[0] for s in row]
                    for row in starts])
    np.testing.assert_array_equal(np.sort(got, axis=1), nearest)
    full = MLEncoder(model.latent_, model._Yn, model._alpha, model._Kinv, model.kernel_,
                     retry_starts=0, grid_refine=64)
    np.testing.assert_allclose(enc.encode(Yn), full.encode(Yn), atol=1e-6)
