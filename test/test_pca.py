"""Tests for latent_control.pca.PCAModel (the PCA baseline)."""

from latent_control.initialisations import pca as pca_latent
from latent_control.pca import PCAModel
import numpy as np
import pytest


def _data(seed=0, n=120, dim=5):
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((n, 2))
    A = rng.standard_normal((2, dim))
    Y = Z @ A + 0.05 * rng.standard_normal((n, dim))
    return Y * np.array([1.0, 3.0, 0.5, 2.0, 1.0])[:dim] + np.arange(dim)


def test_latent_points_are_normalised_pca_init():
    Y = _data()
    model = PCAModel(2).fit(Y)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    np.testing.assert_allclose(model.latent_, pca_latent(Yn, 2), atol=1e-10)
    np.testing.assert_allclose(model.latent_.std(0), 1.0, atol=1e-12)
    assert model.latent_.shape == (120, 2)


def test_closed_form_components_and_noise():
    Y = _data(1)
    model = PCAModel(2).fit(Y)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    evals = np.sort(np.linalg.eigvalsh(Yn.T @ Yn / len(Y)))[::-1]
    np.testing.assert_allclose(model.eigenvalues_, evals[:2])
    assert model.noise_variance_ == pytest.approx(evals[2:].mean())
    assert model.explained_variance_ratio_ == pytest.approx(evals[:2].sum() / evals.sum())
    np.testing.assert_allclose(model.components_.T @ model.components_, np.eye(2),
                               atol=1e-12)


def test_decode_of_latent_is_projection_and_encode_inverts():
    Y = _data(2)
    model = PCAModel(2).fit(Y)
    mean, var = model.decode(model.latent_)
    assert mean.shape == Y.shape and var.shape == (len(Y),)
    np.testing.assert_allclose(var, model.noise_variance_)
    # reconstruction = projection of normalised data on the principal subspace
    Yn = (Y - Y.mean(0)) / Y.std(0)
    U = model.components_
    np.testing.assert_allclose(mean, (Yn @ U @ U.T) * Y.std(0) + Y.mean(0), atol=1e-10)
    np.testing.assert_allclose(model.encode(Y), model.latent_, atol=1e-10)
    np.testing.assert_allclose(model.encode(mean), model.latent_, atol=1e-10)
    rms = np.sqrt(np.mean(((mean - Y) / Y.std(0)) ** 2))
    assert rms < 0.1                               # the data are nearly planar


def test_single_point_shapes_and_grad():
    Y = _data(3)
    model = PCAModel(2).fit(Y)
    z = np.array([0.3, -0.2])
    mean, var = model.decode(z)
    assert mean.shape == (1, 5) and var.shape == (1,)
    assert model.encode(Y[0]).shape == (1, 2)
    m, v, dm, dv = model.decode_with_grad(z)
    h = 1e-6
    num = np.column_stack([(model.decode(z + h * e)[0][0] - model.decode(z - h * e)[0][0])
                           / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(dm, num, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(m, mean[0])
    assert v == pytest.approx(var[0]) and np.all(dv == 0)
    assert model.encode(Y[:3], method='gp').shape == (3, 2)


def test_log_likelihood_matches_gaussian_density():
    from scipy.stats import multivariate_normal
    Y = _data(4, n=50, dim=4)
    model = PCAModel(1).fit(Y)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    W = model.components_ * np.sqrt(model.eigenvalues_ - model.noise_variance_)
    C = W @ W.T + model.noise_variance_ * np.eye(4)
    expected = multivariate_normal(np.zeros(4), C).logpdf(Yn).sum()
    assert model.log_likelihood() == pytest.approx(expected, rel=1e-10)
    # the ML solution beats a perturbed covariance
    assert model.log_likelihood() > multivariate_normal(np.zeros(4), 1.1 * C).logpdf(Yn).sum()


def test_normalise_false_keeps_units():
    Y = _data(5)
    model = PCAModel(2, normalise=False).fit(Y)
    np.testing.assert_allclose(model.scale_, 1.0)
    Yc = Y - Y.mean(0)
    evals = np.sort(np.linalg.eigvalsh(Yc.T @ Yc / len(Y)))[::-1]
    np.testing.assert_allclose(model.eigenvalues_, evals[:2])


@pytest.mark.parametrize('latent_dim', [0, 2.0, True, -1])
def test_bad_latent_dim(latent_dim):
    with pytest.raises(ValueError, match='latent_dim'):
        PCAModel(latent_dim)


@pytest.mark.parametrize('Y, match', [
    (np.ones(4), '2-D'),
    (np.ones((1, 4)), 'at least 2 rows'),
    (np.full((5, 4), np.nan), 'finite'),
    (np.random.default_rng(0).standard_normal((5, 2)), 'smaller than D'),
    (np.outer(np.arange(6.0), [1.0, 2.0, 3.0]), 'rank'),
])
def test_bad_fit_input(Y, match):
    with pytest.raises(ValueError, match=match):
        PCAModel(2).fit(Y)


def test_bad_decode_encode_input_and_unfitted():
    model = PCAModel(2)
    with pytest.raises(RuntimeError, match='not fitted'):
        model.decode(np.zeros(2))
    model.fit(_data(6))
    with pytest.raises(ValueError, match='Q = 2'):
        model.decode(np.zeros(3))
    with pytest.raises(ValueError, match='D = 5'):
        model.encode(np.zeros((2, 4)))
    with pytest.raises(ValueError, match='shape'):
        model.decode_with_grad(np.zeros((1, 2)))
