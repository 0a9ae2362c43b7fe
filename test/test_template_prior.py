"""Tests of latent_control.template_prior (TmP-GPLVM prior, thesis eq. 4.4-4.8)."""

from gradcheck import assert_value_and_grad
from latent_control.template_prior import diagonal_template, TemplatePrior
import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sequence_data import smooth_sequences


def _interleaved_sequences(S, T, rng):
    """Labels of S sequences of length T, rows shuffled but time order kept per sequence."""
    seq = np.repeat(np.arange(S) * 3 + 1, T)
    return seq[rng.permutation(seq.size)]


def test_diagonal_template():
    Zbar = diagonal_template(5, 3, scale=2.0)
    assert Zbar.shape == (5, 3)
    np.testing.assert_allclose(Zbar[:, 0], [-2, -1, 0, 1, 2])
    np.testing.assert_array_equal(Zbar[:, 0], Zbar[:, 2])


@pytest.mark.parametrize('sigma2', [1e-3, 0.3])
def test_value_equals_sum_of_multivariate_normal_logpdfs(sigma2):
    rng = np.random.default_rng(0)
    S, T, Q = 3, 5, 2
    seq = _interleaved_sequences(S, T, rng)
    template = rng.standard_normal((T, Q))
    prior = TemplatePrior(seq, Q, template=template, sigma2=sigma2)
    Z = rng.standard_normal((S * T, Q)) * 0.3
    value, _ = prior.value_and_grad(Z)
    Khat = np.ones((T, T)) + sigma2 * np.eye(T)
    expected = 0.0
    for label in np.unique(seq):
        rows = np.flatnonzero(seq == label)                   # time order = row order
        for i in range(Q):
            expected -= multivariate_normal(template[:, i], Khat).logpdf(Z[rows, i])
    np.testing.assert_allclose(value, expected, rtol=1e-10)


@pytest.mark.parametrize('sigma2', [1e-7, 1e-3, 1.0])
def test_gradient_matches_finite_differences(sigma2):
    rng = np.random.default_rng(1)
    S, T, Q = 3, 6, 2
    seq = _interleaved_sequences(S, T, rng)
    prior = TemplatePrior(seq, Q, sigma2=sigma2)
    Z = prior.initial_latent() + 1e-2 * rng.standard_normal((S * T, Q))
    assert_value_and_grad(prior.value_and_grad, Z, h=1e-3 * np.sqrt(sigma2), rtol=1e-5)


def test_translated_copies_minimise_for_given_sequence_means():
    rng = np.random.default_rng(2)
    S, T, Q = 4, 7, 3
    seq = np.repeat(np.arange(S), T)
    prior = TemplatePrior(seq, Q, sigma2=1e-3)
    Z = rng.standard_normal((S * T, Q))
    # the translated copy of the template with the same per-sequence mean as Z
    R = Z[prior.index] - prior.template[None]
    Zc = np.empty_like(Z)
    Zc[prior.index] = prior.template[None] + R.mean(axis=1, keepdims=True)
    v, _ = prior.value_and_grad(Z)
    vc, gc = prior.value_and_grad(Zc)
    assert vc < v
    np.testing.assert_allclose(prior.deviation(Zc), 0.0, atol=1e-12)
    # at a translated copy the gradient is constant along each sequence: no deviation
    # from the template shape is favoured, only a weak pull (variance 1) on the offsets
    G = gc[prior.index]
    np.testing.assert_allclose(G - G.mean(axis=1, keepdims=True), 0.0, atol=1e-8)
    np.testing.assert_allclose(G[:, 0], R.mean(axis=1) / (T + 1e-3), rtol=1e-9)
    # any zero-mean perturbation of the shape raises the value by |d|^2 / (2 sigma2)
    d = rng.standard_normal(Z.shape)
    D = d[prior.index]
    D -= D.mean(axis=1, keepdims=True)
    d[prior.index] = D
    vd, _ = prior.value_and_grad(Zc + d)
    np.testing.assert_allclose(vd - vc, 0.5 * np.sum(d ** 2) / 1e-3, rtol=1e-9)
    # the global minimum is the template itself (zero offsets)
    v0, g0 = prior.value_and_grad(prior.initial_latent(spread=0.0))
    np.testing.assert_allclose(g0, 0.0, atol=1e-12)
    assert v0 < vc


def test_translations_and_initial_latent():
    S, T, Q = 5, 8, 2
    seq = np.repeat(np.arange(S), T)
    prior = TemplatePrior(seq, Q, sigma2=1e-3)
    Z = prior.initial_latent(spread=2.0)
    np.testing.assert_allclose(prior.deviation(Z), 0.0, atol=1e-12)
    b = prior.translations(Z)
    # offsets orthogonal to the diagonal, evenly spaced, symmetric
    np.testing.assert_allclose(b @ np.ones(Q), 0.0, atol=1e-9)
    direction = b[-1] / np.linalg.norm(b[-1])
    np.testing.assert_allclose(b @ direction, np.linspace(-2, 2, S) * T / (T + 1e-3), atol=1e-9)
    rng = np.random.default_rng(0)
    Zj = prior.initial_latent(spread=2.0, rng=rng, jitter=0.1)
    assert 0.05 < np.std(Zj - Z) < 0.2
    with pytest.raises(ValueError, match='rng'):
        prior.initial_latent(jitter=0.1)


def test_one_dimensional_latent_space():
    prior = TemplatePrior(np.repeat([0, 1], 4), 1)
    Z = prior.initial_latent()
    assert Z.shape == (8, 1)
    np.testing.assert_allclose(prior.deviation(Z), 0.0, atol=1e-12)


def test_unequal_lengths_point_to_resampling():
    seq = np.array([0, 0, 0, 1, 1])
    with pytest.raises(ValueError, match='resample_sequences'):
        TemplatePrior(seq, 2)


@pytest.mark.parametrize('kwargs, match', [
    ({'sequences': None}, 'needs sequences'),
    ({'sequences': np.zeros((4, 1), int)}, r'shape \(N,\)'),
    ({'sequences': np.array([0, 1])}, 'at least 2'),
    ({'latent_dim': 0}, 'latent_dim'),
    ({'sigma2': 0.0}, 'sigma2'),
    ({'sigma2': np.nan}, 'sigma2'),
    ({'template': np.zeros((3, 2))}, r'template must have shape \(T, Q\) = \(4, 2\)'),
    ({'template': np.full((4, 2), np.inf)}, 'finite'),
])
def test_input_checks(kwargs, match):
    args = {'sequences': np.repeat([0, 1], 4), 'latent_dim': 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        TemplatePrior(args.pop('sequences'), args.pop('latent_dim'), **args)


def test_wrong_latent_shape():
    prior = TemplatePrior(np.repeat([0, 1], 4), 2)
    with pytest.raises(ValueError, match=r'Z must have shape \(N, Q\) = \(8, 2\)'):
        prior.value_and_grad(np.zeros((8, 3)))


def _interleave(seq, rng):
    """Row order that interleaves the sequences but keeps time order inside each."""
    slots = rng.permutation(len(seq))
    order = np.empty(len(seq), int)
    for label in np.unique(seq):
        rows = np.flatnonzero(seq == label)
        order[np.sort(slots[rows])] = rows
    return order


def test_project_gives_translated_copies_with_the_same_means():
    rng = np.random.default_rng(4)
    seq = np.repeat([0, 1, 2], 6)[_interleave(np.repeat([0, 1, 2], 6), rng)]
    prior = TemplatePrior(seq, 2)
    Z = rng.standard_normal((18, 2))
    P = prior.project(Z)
    np.testing.assert_allclose(prior.deviation(P), 0.0, atol=1e-12)
    for label in range(3):
        rows = seq == label
        np.testing.assert_allclose(P[rows].mean(0), Z[rows].mean(0), atol=1e-12)
    assert prior.value_and_grad(P)[0] < prior.value_and_grad(Z)[0]


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_tmp_gplvm_from_random_init_gives_translated_copies(seed):
    gplvm = pytest.importorskip('latent_control.gplvm')
    initialisations = pytest.importorskip('latent_control.initialisations')
    Y, seq = smooth_sequences(S=5)
    order = _interleave(seq, np.random.default_rng(seed))   # rows of sequences interleaved
    Y, seq = Y[order], seq[order]
    prior = TemplatePrior(seq, 2, sigma2=1e-3)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    Z0 = initialisations.initialise('random', Yn, 2, rng=np.random.default_rng(seed))
    tmp = gplvm.GPLVM(2, init=prior.project(Z0), template_prior=True).fit(Y, seq, 300)
    raw = gplvm.GPLVM(2, init=Z0, template_prior=True).fit(Y, seq, 300)
    plain = gplvm.GPLVM(2, init=Z0).fit(Y, seq, 300)
    dev_tmp, dev_raw = prior.deviation(tmp.latent_), prior.deviation(raw.latent_)
    dev_plain = prior.deviation(plain.latent_)
    # template: a diagonal of half width 1 per axis (RMS 0.82 from its centre);
    # sigma_T = 0.032 per axis gives an expected deviation of about 0.045
    assert dev_tmp.max() < 0.2, dev_tmp
    assert dev_raw.max() < 0.2, dev_raw          # near copies even from the raw start
    assert dev_plain.min() > 2 * dev_tmp.max(), (dev_plain, dev_tmp)
    # the sequences are separated by a fair part of the kernel lengthscale
    b = prior.translations(tmp.latent_)
    gaps = np.linalg.norm(b[:, None] - b[None], axis=-1)[np.triu_indices(5, 1)]
    assert tmp.kernel_.lengthscale > 0.3
    assert gaps.min() > 0.1 * tmp.kernel_.lengthscale, gaps
    # and the model still represents the data
    mean, _ = tmp.decode(tmp.latent_)
    nmse = np.sum((mean - Y) ** 2) / np.sum((Y - Y.mean(0)) ** 2)
    assert nmse < 1e-3, nmse


def test_tmp_gplvm_translated_template_interpolates_lwr_position_set():
    """Thesis 4.4.1 in miniature: translating one latent trajectory gives the others."""
    gplvm = pytest.importorskip('latent_control.gplvm')
    demonstrations = pytest.importorskip('latent_control.demonstrations')
    robots = pytest.importorskip('latent_control.robots')
    from scipy.interpolate import CubicSpline
    demo = demonstrations.make_demonstrations('lwr_position')
    robot = robots.make_robot('lwr')
    labels = list(dict.fromkeys(demo.sequences.tolist()))
    Q = np.stack([demo.Y[demo.sequences == s] for s in labels])       # (36, T, 7)
    kept = np.append(np.arange(0, 36, 4), 35)                          # width 3
    targets = np.array([j for a, b in zip(kept[:-1], kept[1:]) if b - a == 4
                        for j in range(a + 1, b)])
    k, T, D = Q[kept].shape
    Y, seq = Q[kept].reshape(-1, D), np.repeat(kept, T)
    success = {}
    for sigma2 in (1e-3, 1e-5):
        model = gplvm.GPLVM(2, init='lines', seed=0,
                            template_prior={'sigma2': sigma2}).fit(Y, seq, 150)
        Z = model.latent_.reshape(k, T, 2)
        # ideal DMP modulation: the first latent trajectory translated to each
        # spline-interpolated start (a DMP with the same start-goal difference)
        starts = CubicSpline(kept, Z[:, 0], axis=0)(targets)
        Zi = Z[0][None] + (starts[:, None] - Z[0, 0])
        q = model.decode(Zi.reshape(-1, 2))[0].reshape(len(targets), T, D)
        err = np.sqrt(np.mean(np.sum((robot.pose(q)[0] - robot.pose(Q[targets])[0]) ** 2,
                                     axis=-1), axis=-1))
        success[sigma2] = np.mean(err < 0.0032)                        # thesis criterion
    assert success[1e-5] >= 0.9, success
    assert success[1e-3] < 0.5, success      # sigma_T^2 = 1e-3 is too loose for this set
