"""Tests of latent_control.gpdm (GPDM dynamics prior, thesis 2.2.2.2)."""

from gradcheck import assert_value_and_grad
from latent_control.gpdm import GPDMPrior, transitions
import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sequence_data import smooth_sequences


def _naive_kernel(X, prior):
    M = X.shape[0]
    K = np.empty((M, M))
    for i in range(M):
        for j in range(M):
            d2 = np.sum((X[i] - X[j]) ** 2)
            K[i, j] = (prior.se_variance * np.exp(-d2 / (2 * prior.lengthscale ** 2))
                       + prior.linear_variance * X[i] @ X[j] + prior.noise * (i == j))
    return K


def _smooth_sequences(S, T, rng):
    t = np.linspace(0, 1, T)
    Z = np.concatenate([np.stack([np.cos(2 * t + s), np.sin(3 * t) + 0.5 * s], 1)
                        for s in range(S)])
    return Z + 0.01 * rng.standard_normal(Z.shape)


def test_transitions_drop_cross_sequence_links():
    seq = np.array([3, 3, 1, 3, 1, 1])
    src, dst = transitions(seq, 6)
    assert sorted(zip(src.tolist(), dst.tolist())) == [(0, 1), (1, 3), (2, 4), (4, 5)]
    src, dst = transitions(None, 4)
    assert src.tolist() == [0, 1, 2] and dst.tolist() == [1, 2, 3]


@pytest.mark.parametrize('mode', ['differences', 'next'])
def test_value_equals_multivariate_normal_closed_form(mode):
    rng = np.random.default_rng(0)
    S, T, Q = 2, 6, 2
    seq = np.repeat([0, 1], T)
    prior = GPDMPrior(seq, Q, mode=mode, se_variance=0.5, linear_variance=0.2, noise=0.05)
    Z = _smooth_sequences(S, T, rng)
    value, _ = prior.value_and_grad(Z)
    rows = [np.arange(T), np.arange(T, 2 * T)]
    X_in = np.concatenate([Z[r[:-1]] for r in rows])
    X_next = np.concatenate([Z[r[1:]] for r in rows])
    X_out = X_next - X_in if mode == 'differences' else X_next
    K = _naive_kernel(X_in, prior)
    expected = -sum(multivariate_normal(np.zeros(len(X_in)), K).logpdf(X_out[:, i])
                    for i in range(Q))
    np.testing.assert_allclose(value, expected, rtol=1e-10)
    np.testing.assert_allclose(prior.kernel(X_in)[0], K, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('mode', ['differences', 'next'])
@pytest.mark.parametrize('params', [
    {},                                                   # thesis defaults
    {'lengthscale': 0.7, 'se_variance': 1.0, 'linear_variance': 0.3, 'noise': 1e-2},
])
def test_gradient_matches_finite_differences(mode, params):
    rng = np.random.default_rng(1)
    S, T, Q = 3, 5, 2
    seq = np.repeat([4, 2, 9], T)[rng.permutation(S * T)]
    prior = GPDMPrior(seq, Q, mode=mode, **params)
    Z = rng.standard_normal((S * T, Q))
    assert_value_and_grad(prior.value_and_grad, Z, h=1e-6, rtol=1e-4)


def test_three_latent_dims_gradient():
    rng = np.random.default_rng(5)
    prior = GPDMPrior(None, 3, n_rows=8, lengthscale=1.0, se_variance=1.0, noise=1e-3)
    Z = rng.standard_normal((8, 3))
    assert_value_and_grad(prior.value_and_grad, Z, h=1e-6, rtol=1e-4)


def test_smooth_sequences_are_more_probable_than_shuffled():
    rng = np.random.default_rng(2)
    S, T = 3, 15
    seq = np.repeat(np.arange(S), T)
    prior = GPDMPrior(seq, 2)
    Z = _smooth_sequences(S, T, rng)
    shuffled = Z[rng.permutation(S * T)]
    assert prior.value_and_grad(Z)[0] < prior.value_and_grad(shuffled)[0] - 100.0


def test_cross_sequence_transitions_do_not_count():
    rng = np.random.default_rng(3)
    T = 8
    prior = GPDMPrior(np.repeat([0, 1], T), 2)
    Z = _smooth_sequences(2, T, rng)
    v, _ = prior.value_and_grad(Z)
    # moving the whole second sequence far away changes no transition output, and the
    # SE links between the sequences vanish; only the linear kernel part changes the value
    prior_se = GPDMPrior(np.repeat([0, 1], T), 2, linear_variance=0.0)
    v1, _ = prior_se.value_and_grad(Z)
    Z2 = Z.copy()
    Z2[T:] += 50.0
    v2, _ = prior_se.value_and_grad(Z2)
    # with one sequence label the jump between them is a transition and costs a lot
    joint = GPDMPrior(None, 2, n_rows=2 * T)
    assert joint.value_and_grad(Z2)[0] > v2 + 1e3
    # far apart, the two sequences' kernel blocks decouple: sum of separate priors
    parts = [GPDMPrior(None, 2, n_rows=T, linear_variance=0.0).value_and_grad(Z2[r])[0]
             for r in (slice(0, T), slice(T, 2 * T))]
    np.testing.assert_allclose(v2, sum(parts), rtol=1e-9)
    assert np.isfinite(v) and np.isfinite(v1)


def test_predict_next_follows_training_dynamics():
    T = 40
    t = np.linspace(0, 1, T)
    Z = np.stack([t, 0.5 * t], 1)                          # constant step
    prior = GPDMPrior(None, 2, n_rows=T, lengthscale=1.0, se_variance=1.0, noise=1e-6)
    step = Z[1] - Z[0]
    np.testing.assert_allclose(prior.predict_next(Z, Z[10]), Z[10] + step, atol=1e-4)
    batch = prior.predict_next(Z, Z[[5, 20]])
    assert batch.shape == (2, 2)
    with pytest.raises(ValueError, match='z must have shape'):
        prior.predict_next(Z, np.zeros(3))


def test_duplicate_points_recovered_with_jitter():
    Z = np.zeros((6, 2))                                    # all inputs identical
    prior = GPDMPrior(None, 2, n_rows=6, noise=1e-300, linear_variance=0.0)
    value, grad = prior.value_and_grad(Z)
    assert np.isfinite(value) and np.all(np.isfinite(grad))
    assert prior.last_jitter > 0


@pytest.mark.parametrize('kwargs, match', [
    ({'latent_dim': 0}, 'latent_dim'),
    ({'lengthscale': 0.0}, 'lengthscale'),
    ({'noise': -1.0}, 'noise'),
    ({'se_variance': np.nan}, 'se_variance'),
    ({'mode': 'velocity'}, 'mode'),
    ({'sequences': None}, 'n_rows is required'),
    ({'sequences': np.zeros((4, 1), int)}, r'shape \(N,\)'),
    ({'sequences': np.arange(4)}, 'at least one sequence with 2'),
    ({'n_rows': 5}, r'shape \(5,\)'),
])
def test_input_checks(kwargs, match):
    args = {'sequences': np.repeat([0, 1], 2), 'latent_dim': 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        GPDMPrior(args.pop('sequences'), args.pop('latent_dim'), **args)


def test_wrong_latent_shape():
    prior = GPDMPrior(np.repeat([0, 1], 4), 2)
    with pytest.raises(ValueError, match=r'Z must have shape \(N, Q\) = \(8, 2\)'):
        prior.value_and_grad(np.zeros((8, 1)))


def test_gpdm_gplvm_smooths_latent_sequences():
    gplvm = pytest.importorskip('latent_control.gplvm')
    Y, seq = smooth_sequences()
    plain = gplvm.GPLVM(2, init='pca', seed=0).fit(Y, seq, 300)
    dyn = gplvm.GPLVM(2, init='pca', seed=0, dynamics='gpdm').fit(Y, seq, 300)
    prior = GPDMPrior(seq, 2)
    v_plain, _ = prior.value_and_grad(plain.latent_)
    v_dyn, _ = prior.value_and_grad(dyn.latent_)
    assert v_dyn < v_plain - 100.0
    # the total log posterior includes the dynamics prior
    assert dyn.log_likelihood() == pytest.approx(dyn.log_likelihood(False) - v_dyn
                                                 - _gauss_prior(dyn.latent_), rel=1e-9)
    # smoother sequences: second differences of the latent paths, relative to the steps
    assert _roughness(dyn.latent_, seq) < 0.5 * _roughness(plain.latent_, seq)
    mean, _ = dyn.decode(dyn.latent_)
    assert np.sum((mean - Y) ** 2) / np.sum((Y - Y.mean(0)) ** 2) < 1e-2


def _gauss_prior(Z):
    return 0.5 * np.sum(Z ** 2) + 0.5 * Z.size * np.log(2 * np.pi)


def _roughness(Z, seq):
    r = []
    for s in np.unique(seq):
        z = Z[seq == s]
        r.append(np.linalg.norm(np.diff(z, 2, axis=0)) / np.linalg.norm(np.diff(z, axis=0)))
    return np.mean(r)
