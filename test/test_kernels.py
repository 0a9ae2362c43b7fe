"""Tests of the SE + bias + white kernel and its analytic gradients."""

from latent_control.kernels import (
    cross_kernel, cross_kernel_grads, kernel_grads, kernel_matrix, KernelParams, se,
    se_grad_input, sq_dist)
import numpy as np
import pytest


def _loop_kernel(A, B, p, white):
    K = np.zeros((len(A), len(B)))
    for i in range(len(A)):
        for j in range(len(B)):
            r2 = np.sum((A[i] - B[j]) ** 2)
            K[i, j] = p.variance * np.exp(-r2 / (2 * p.lengthscale ** 2)) + p.bias
            if white and i == j:
                K[i, j] += p.noise
    return K


@pytest.fixture
def data():
    rng = np.random.default_rng(0)
    return rng.normal(size=(7, 2)), rng.normal(size=(5, 2)), KernelParams(1.3, 0.8, 0.2, 0.05)


def test_matches_loop_oracle(data):
    A, B, p = data
    np.testing.assert_allclose(kernel_matrix(A, p), _loop_kernel(A, A, p, True), rtol=1e-12)
    np.testing.assert_allclose(cross_kernel(A, B, p), _loop_kernel(A, B, p, False), rtol=1e-12)
    np.testing.assert_allclose(sq_dist(A, B), ((A[:, None] - B[None]) ** 2).sum(-1), atol=1e-12)


def test_psd_and_symmetric(data):
    A, _, p = data
    K = kernel_matrix(A, p)
    np.testing.assert_allclose(K, K.T, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(np.diag(K), p.variance + p.bias + p.noise)
    assert np.linalg.eigvalsh(K).min() >= p.noise * (1 - 1e-9)


def test_log_packing_round_trip():
    p = KernelParams(2.0, 0.5, 0.1, 1e-3)
    q = KernelParams.from_log(p.to_log())
    np.testing.assert_allclose(q.to_log(), p.to_log(), rtol=1e-14)
    np.testing.assert_allclose([q.variance, q.noise], [2.0, 1e-3], rtol=1e-14)
    assert p.with_log(1, 0.0).lengthscale == 1.0
    assert KernelParams().as_dict() == {'variance': 1.0, 'lengthscale': 1.0, 'bias': 0.135,
                                        'noise': 0.01}


@pytest.mark.parametrize('bad', [0.0, -1.0, np.nan, np.inf])
def test_invalid_params(bad):
    with pytest.raises(ValueError, match='variance'):
        KernelParams(variance=bad)


def _num_grad(f, x, h=1e-6):
    g = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        xp = x.copy()
        xm = x.copy()
        xp[idx] += h
        xm[idx] -= h
        g[idx] = (f(xp) - f(xm)) / (2 * h)
    return g


def test_kernel_grads_fd(data):
    A, _, p = data
    rng = np.random.default_rng(1)
    G = rng.normal(size=(len(A), len(A)))
    G = G + G.T

    def f(Z, theta):
        return np.sum(G * kernel_matrix(Z, KernelParams.from_log(theta)))

    dZ, dlog = kernel_grads(A, p, G)
    np.testing.assert_allclose(dZ, _num_grad(lambda Z: f(Z, p.to_log()), A), rtol=1e-6,
                               atol=1e-7)
    np.testing.assert_allclose(dlog, _num_grad(lambda t: f(A, t), p.to_log()), rtol=1e-6,
                               atol=1e-7)


def test_cross_kernel_grads_fd(data):
    A, B, p = data
    G = np.random.default_rng(2).normal(size=(len(A), len(B)))

    def f(A_, B_, theta):
        return np.sum(G * cross_kernel(A_, B_, KernelParams.from_log(theta)))

    dA, dB, dlog = cross_kernel_grads(A, B, p, G)
    t = p.to_log()
    np.testing.assert_allclose(dA, _num_grad(lambda X: f(X, B, t), A), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(dB, _num_grad(lambda X: f(A, X, t), B), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(dlog, _num_grad(lambda x: f(A, B, x), t), rtol=1e-6, atol=1e-7)


def test_se_grad_input_fd(data):
    A, B, p = data
    z = A[0]
    dk = se_grad_input(z, B, p)
    num = np.stack([_num_grad(lambda x: se(x[None], B, p.variance, p.lengthscale)[0, j], z)
                    for j in range(len(B))])
    np.testing.assert_allclose(dk, num, rtol=1e-6, atol=1e-8)


def test_shape_errors():
    with pytest.raises(ValueError, match='same Q'):
        sq_dist(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match='2-D'):
        sq_dist(np.zeros(3))


def test_se_rows_matches_se():
    from latent_control.kernels import se, se_rows
    rng = np.random.default_rng(7)
    A, B = rng.standard_normal((5, 3)), rng.standard_normal((9, 3))
    K = se_rows(A, np.ascontiguousarray(B.T), np.sum(B ** 2, axis=1), -0.5 / 1.3 ** 2)
    np.testing.assert_allclose(K, se(A, B, 1.0, 1.3), rtol=1e-12, atol=1e-15)
    assert K.flags['C_CONTIGUOUS'] and K.shape == (5, 9)


def test_check_names_accepts_one_or_several_and_rejects_unknown():
    assert KernelParams.check_names('noise', 'fixed') == ('noise',)
    assert KernelParams.check_names(['variance', 'bias'], 'fixed') == ('variance', 'bias')
    assert KernelParams.check_names((), 'fixed') == ()
    with pytest.raises(ValueError, match='warmup_fixed names must be in'):
        KernelParams.check_names(('noise', 'scale'), 'warmup_fixed')
