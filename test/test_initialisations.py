"""Tests for latent_control.initialisations (PCA, GPLVM-MDS, Isomap, random, lines)."""

from latent_control import initialisations as ini
from latent_control.procrustes import procrustes_error
import numpy as np
import pytest


def _rng(seed=0):
    return np.random.default_rng(seed)


def _se(Z, lengthscale):
    d2 = np.sum((Z[:, None, :] - Z[None, :, :]) ** 2, axis=-1)
    return np.exp(-d2 / (2.0 * lengthscale ** 2))


def _exact_data(Z, lengthscale, n_dims=None):
    """Y with Y Y^T / D equal to the SE kernel of Z (up to round-off)."""
    K = _se(Z, lengthscale)
    evals, evecs = np.linalg.eigh(K)
    Y = evecs * np.sqrt(np.maximum(evals, 0.0))
    return Y * np.sqrt(Y.shape[1])


# ---------------------------------------------------------------------------- PCA

def test_pca_matches_closed_form_svd():
    rng = _rng(1)
    Y = rng.standard_normal((60, 6)) @ rng.standard_normal((6, 6))
    Z = ini.initialise('pca', Y, 3)
    Yc = Y - Y.mean(axis=0)
    U, s, Vt = np.linalg.svd(Yc, full_matrices=False)
    expected = np.sqrt(Y.shape[0]) * U[:, :3]       # Y U L^-1/2 with L = s^2 / N
    for q in range(3):
        sign = np.sign(expected[:, q] @ Z[:, q])
        np.testing.assert_allclose(Z[:, q], sign * expected[:, q], atol=1e-9)


def test_pca_unit_std_zero_mean_uncorrelated():
    rng = _rng(2)
    Y = rng.standard_normal((80, 5)) * np.array([5.0, 2.0, 1.0, 0.5, 0.1]) + 3.0
    Z = ini.pca(Y, 4)
    np.testing.assert_allclose(Z.std(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(Z.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(Z.T @ Z / len(Z), np.eye(4), atol=1e-10)


def test_pca_projects_on_leading_eigenvectors():
    rng = _rng(3)
    Y = rng.standard_normal((100, 4)) * np.array([3.0, 1.0, 0.3, 0.1])
    Z = ini.pca(Y, 1)
    Yc = Y - Y.mean(axis=0)
    evals, evecs = np.linalg.eigh(Yc.T @ Yc / len(Y))
    u = evecs[:, -1]
    np.testing.assert_allclose(np.abs(Z[:, 0]), np.abs(Yc @ u / np.sqrt(evals[-1])),
                               atol=1e-10)


def test_pca_rank_deficient_gives_zero_column():
    rng = _rng(4)
    Y = np.outer(rng.standard_normal(20), [1.0, 2.0, -1.0])
    Z = ini.pca(Y, 2)
    np.testing.assert_allclose(Z[:, 0].std(), 1.0)
    np.testing.assert_allclose(Z[:, 1], 0.0, atol=1e-12)


def test_pca_latent_dim_above_D_raises():
    with pytest.raises(ValueError, match='latent_dim'):
        ini.pca(np.ones((10, 2)) + np.arange(20).reshape(10, 2), 3)


# ---------------------------------------------------------------------------- random, lines

def test_random_reproducible_and_shaped():
    Y = np.zeros((30, 4))
    a = ini.initialise('random', Y, 2, rng=np.random.default_rng(5))
    b = ini.initialise('random', Y, 2, rng=np.random.default_rng(5))
    c = ini.initialise('random', Y, 2, rng=6)
    assert a.shape == (30, 2)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    u = ini.random(Y, 3, rng=1, distribution='uniform', scale=2.0)
    assert np.all(np.abs(u) <= 2.0)


def test_lines_parallel_ordered_and_spaced():
    seq = np.repeat([3, 1, 2], 10)           # labels out of order: sorted labels order lines
    Y = np.zeros((30, 5))
    Z = ini.initialise('lines', Y, 2, sequences=seq)
    assert Z.shape == (30, 2)
    np.testing.assert_allclose(np.sqrt(np.mean(Z ** 2)), 1.0)
    offsets = []
    for label in (1, 2, 3):
        pts = Z[seq == label]
        steps = np.diff(pts, axis=0)
        # equally spaced along the diagonal, in row order
        np.testing.assert_allclose(steps, np.tile(steps[0], (9, 1)), atol=1e-12)
        np.testing.assert_allclose(steps[0][0], steps[0][1], atol=1e-12)
        assert steps[0][0] > 0
        length = np.linalg.norm(pts[-1] - pts[0])
        offsets.append(pts.mean(axis=0) @ np.array([1.0, -1.0]) / np.sqrt(2.0))
    gaps = np.diff(offsets)
    np.testing.assert_allclose(gaps, gaps[0], atol=1e-12)
    np.testing.assert_allclose(length / abs(gaps[0]), 10.0, rtol=1e-10)


def test_lines_one_dimension_and_no_sequences():
    Y = np.zeros((12, 3))
    Z = ini.lines(Y, 1, sequences=np.repeat([0, 1], 6))
    assert np.all(np.diff(Z[:, 0]) > 0)
    length = Z[5, 0] - Z[0, 0]
    assert (Z[6, 0] - Z[5, 0]) / length == pytest.approx(0.1)
    Z1 = ini.initialise('lines', Y, 2)
    assert np.all(np.diff(Z1[:, 0]) > 0)


# ---------------------------------------------------------------------------- Stress

@pytest.mark.parametrize('stacked', [False, True])
def test_stress_gradient_matches_finite_differences(stacked):
    rng = _rng(7)
    n = 12
    Zt = rng.standard_normal((n, 2))
    d = np.sqrt(np.sum((Zt[:, None] - Zt[None]) ** 2, -1)) * 1.1
    w = (rng.uniform(size=(n, n)) > 0.3).astype(float)
    w = np.triu(w, 1)
    w = w + w.T
    Z = rng.standard_normal((3, n, 2) if stacked else (n, 2))
    E, G = ini.stress_squared_and_grad(Z, d, w)
    num = np.zeros_like(Z)
    h = 1e-6
    for idx in np.ndindex(*Z.shape):
        Zp, Zm = Z.copy(), Z.copy()
        Zp[idx] += h
        Zm[idx] -= h
        num[idx] = (np.sum(ini.stress_squared_and_grad(Zp, d, w)[0])
                    - np.sum(ini.stress_squared_and_grad(Zm, d, w)[0])) / (2 * h)
    np.testing.assert_allclose(G, num, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.sqrt(E), ini.stress(Z, d, w))


def test_stress_zero_at_truth_and_formula():
    rng = _rng(8)
    Z = rng.standard_normal((10, 2))
    d = np.sqrt(np.sum((Z[:, None] - Z[None]) ** 2, -1))
    w = 1.0 - np.eye(10)
    assert ini.stress(Z, d, w) == pytest.approx(0.0, abs=1e-7)
    Z2 = 2.0 * Z                                   # all distances doubled: Stress 1
    assert ini.stress(Z2, d, w) == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize('batch', [1, 5])
def test_stress_mds_recovers_planar_configuration_full_distances(batch):
    rng = _rng(9)
    Z = rng.standard_normal((40, 2))
    d = np.sqrt(np.sum((Z[:, None] - Z[None]) ** 2, -1))
    w = 1.0 - np.eye(40)
    Zs, stresses, iters = ini.stress_mds(d, w, 2, rng=1, n_starts=5, batch=batch)
    assert len(iters) == 5 // batch
    best = Zs[np.argmin(stresses)]
    assert stresses.min() < 1e-4
    assert procrustes_error(Z, best) < 1e-6


def test_stress_mds_robust_to_missing_large_distances():
    # thesis 3.2.3: with up to ~20 % of the largest distances missing Stress-MDS still
    # reconstructs the configuration
    rng = _rng(10)
    Z = rng.standard_normal((50, 2))
    d = np.sqrt(np.sum((Z[:, None] - Z[None]) ** 2, -1))
    w = (d < np.quantile(d[np.triu_indices(50, 1)], 0.8)).astype(float)
    np.fill_diagonal(w, 0.0)
    Zs, stresses, _ = ini.stress_mds(d, w, 2, rng=2, n_starts=10)
    assert procrustes_error(Z, Zs[np.argmin(stresses)]) < 1e-3


# ---------------------------------------------------------------------------- GPLVM-MDS

def test_mds_dissimilarities_invert_se_kernel():
    rng = _rng(11)
    Z = rng.standard_normal((25, 2))
    Y = _exact_data(Z, 1.41)
    d, w = ini.mds_dissimilarities(Y, lengthscale=1.41)
    true = np.sqrt(np.sum((Z[:, None] - Z[None]) ** 2, -1))
    mask = w > 0
    assert mask.sum() == 25 * 24                   # SE correlations are all positive
    np.testing.assert_allclose(d[mask], true[mask], rtol=1e-5, atol=1e-5)
    assert np.all(np.diag(w) == 0)


def test_mds_recovers_latent_points_from_exact_covariance():
    rng = _rng(12)
    Z = rng.standard_normal((30, 2))
    Y = _exact_data(Z, 1.0)
    Zm, info = ini.initialise('mds', Y, 2, rng=3, lengthscale=1.0, n_starts=5,
                              return_info=True)
    assert info['stress'] < 1e-3
    assert procrustes_error(Z, Zm) < 1e-5
    np.testing.assert_allclose(np.sqrt(np.mean(Zm ** 2)), 1.0)      # scale='unit'
    # scale=None: the scale matches the lengthscale, distances equal the true ones
    for lengthscale in (1.0, 2.0):
        Yl = _exact_data(Z / lengthscale, 1.0)         # SE(Z, l) == SE(Z / l, 1)
        Zl = ini.mds(Yl, 2, rng=3, lengthscale=lengthscale, n_starts=5, scale=None)
        np.testing.assert_allclose(np.sum(Zl ** 2), np.sum((Z - Z.mean(0)) ** 2),
                                   rtol=1e-3)


def test_mds_missing_correlations_are_weight_zero_and_result_finite():
    rng = _rng(13)
    Y = rng.standard_normal((30, 4))               # independent postures: many r_ij < 0
    Y[5] = 0.0                                     # a posture at the mean: no correlations
    d, w = ini.mds_dissimilarities(Y)
    S = Y @ Y.T / Y.shape[1]
    off = ~np.eye(30, dtype=bool)
    assert np.all(w[(S <= 0) & off] == 0)
    assert np.all(w[5] == 0) and np.all(w[:, 5] == 0)
    assert 0.3 < 1.0 - w[off].mean() < 0.8
    Zm, info = ini.mds(Y, 2, rng=1, n_starts=3, return_info=True)
    assert np.all(np.isfinite(Zm))
    assert info['missing_fraction'] == pytest.approx(1.0 - w[off].mean())
    np.testing.assert_allclose(Zm[5], Zm[np.arange(30) != 5].mean(axis=0), atol=1e-9)


def test_mds_beats_pca_on_nonlinear_synthetic_data():
    rng = _rng(14)
    Z = rng.standard_normal((60, 2))
    K = _se(Z, 1.41) + 1e-8 * np.eye(60)
    Y = np.linalg.cholesky(K) @ rng.standard_normal((60, 100))
    err_mds = procrustes_error(Z, ini.mds(Y, 2, lengthscale=1.41, rng=1, n_starts=5))
    err_pca = procrustes_error(Z, ini.pca(Y, 2))
    assert err_mds < 0.1
    assert err_mds < 0.5 * err_pca


def test_mds_select_by_likelihood_uses_score():
    rng = _rng(15)
    Y = _exact_data(rng.standard_normal((20, 2)), 1.0)
    calls = []

    def score(Z):
        calls.append(Z.copy())
        return -abs(Z[0, 0])

    Zm, info = ini.mds(Y, 2, rng=0, n_starts=4, select='likelihood', score=score,
                       return_info=True)
    assert len(calls) == 4
    assert info['best_start'] == int(np.argmax(info['scores']))
    Zl = ini.mds(Y, 2, rng=0, n_starts=4, select='likelihood')
    assert Zl.shape == (20, 2)


# ---------------------------------------------------------------------------- Isomap

def _swiss_strip(n=300, seed=16):
    rng = _rng(seed)
    t = rng.uniform(1.5 * np.pi, 3.0 * np.pi, n)
    h = rng.uniform(0.0, 6.0, n)
    Y = np.column_stack([t * np.cos(t), h, t * np.sin(t)])
    # arc length of the spiral r = t: s(t) = (t sqrt(1+t^2) + asinh t) / 2
    s = 0.5 * (t * np.sqrt(1 + t ** 2) + np.arcsinh(t))
    return Y, np.column_stack([s, h])


def test_isomap_unrolls_swiss_strip():
    Y, truth = _swiss_strip()
    Yn = (Y - Y.mean(0)) / Y.std()        # one scale: keep the geometry
    Z = ini.initialise('isomap', Yn, 2, n_neighbors=8)
    err_iso = procrustes_error(truth, Z)
    err_pca = procrustes_error(truth, ini.pca(Yn, 2))
    assert err_iso < 0.02
    assert err_pca > 0.1
    np.testing.assert_allclose(np.sqrt(np.mean(Z ** 2)), 1.0)


def test_isomap_selects_k_by_likelihood():
    Y, truth = _swiss_strip(200)
    Yn = (Y - Y.mean(0)) / Y.std()        # one scale: keep the geometry
    Z, info = ini.isomap(Yn, 2, n_neighbors=(5, 8, 60), return_info=True)
    scores = {c['k']: c['score'] for c in info['candidates']}
    assert info['n_neighbors'] == max(scores, key=scores.get)
    expected = ini.gplvm_log_likelihood(Z, Yn)
    assert scores[info['n_neighbors']] == pytest.approx(expected)
    # the short-circuiting k = 60 graph folds the roll: lower likelihood
    assert scores[60] < max(scores[5], scores[8])


def test_geodesics_join_disconnected_graph():
    rng = _rng(17)
    a = rng.standard_normal((15, 2))
    Y = np.vstack([a, a + 100.0])
    G, n_comp = ini.geodesic_distances(Y, 3)
    assert n_comp >= 2
    assert np.all(np.isfinite(G))
    assert G[0, 20] > 90.0
    Z = ini.isomap(Y, 2, n_neighbors=3)
    assert np.all(np.isfinite(Z))


def test_classical_mds_exact_for_euclidean():
    rng = _rng(18)
    Z = rng.standard_normal((20, 3))
    D2 = np.sum((Z[:, None] - Z[None]) ** 2, -1)
    assert procrustes_error(Z, ini.classical_mds(D2, 3)) < 1e-12


def test_gplvm_log_likelihood_closed_form():
    rng = _rng(19)
    Z = rng.standard_normal((8, 2))
    Y = rng.standard_normal((8, 3))
    kernel = {'variance': 1.3, 'lengthscale': 0.7, 'bias': 0.1, 'noise': 0.05}
    K = 1.3 * _se(Z, 0.7) + 0.1 + 0.05 * np.eye(8)
    from scipy.stats import multivariate_normal
    expected = sum(multivariate_normal(np.zeros(8), K).logpdf(Y[:, d]) for d in range(3))
    prior = multivariate_normal(np.zeros(2), np.eye(2)).logpdf(Z).sum()
    got = ini.gplvm_log_likelihood(Z, Y, kernel=kernel, latent_prior=False)
    assert got == pytest.approx(expected, rel=1e-10)
    got = ini.gplvm_log_likelihood(Z, Y, kernel=kernel)
    assert got == pytest.approx(expected + prior, rel=1e-10)


# ---------------------------------------------------------------------------- input errors

@pytest.mark.parametrize('method', ini.METHODS)
def test_every_method_returns_finite_n_by_q(method):
    rng = _rng(20)
    Y = np.linalg.cholesky(_se(rng.standard_normal((30, 2)), 1.0) + 1e-6 * np.eye(30)) \
        @ rng.standard_normal((30, 8))
    kwargs = {'n_starts': 3} if method == 'mds' else {}
    Z = ini.initialise(method, Y, 2, sequences=np.repeat([0, 1, 2], 10), rng=1, **kwargs)
    assert Z.shape == (30, 2)
    assert np.all(np.isfinite(Z))


@pytest.mark.parametrize('kwargs, match', [
    ({'method': 'umap'}, 'method'),
    ({'Y': np.ones(5)}, 'Y must be a 2-D'),
    ({'Y': np.array([[1.0, np.nan], [0.0, 1.0], [2.0, 1.0]])}, 'finite'),
    ({'Y': np.ones((1, 3))}, 'at least 2 rows'),
    ({'latent_dim': 0}, 'latent_dim'),
    ({'latent_dim': 2.5}, 'latent_dim'),
    ({'latent_dim': 10}, 'latent_dim'),
    ({'sequences': np.zeros(3, dtype=int)}, 'sequences'),
    ({'sequences': np.full(10, 0.5)}, 'sequences'),
    ({'rng': 'seed'}, 'rng'),
])
def test_initialise_rejects_bad_input(kwargs, match):
    args = {'method': 'random', 'Y': np.arange(30.0).reshape(10, 3), 'latent_dim': 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ini.initialise(args.pop('method'), args.pop('Y'), args.pop('latent_dim'), **args)


@pytest.mark.parametrize('opts, match', [
    ({'n_starts': 0}, 'n_starts'),
    ({'batch': 0}, 'batch'),
    ({'select': 'best'}, 'select'),
    ({'lengthscale': -1.0}, 'lengthscale'),
    ({'scale': 2.0}, 'scale'),
    ({'select': 'likelihood', 'score': 3}, 'score'),
    ({'select': 'likelihood', 'kernel': {'width': 1.0}}, 'kernel'),
])
def test_mds_rejects_bad_options(opts, match):
    rng = _rng(21)
    Y = _exact_data(rng.standard_normal((10, 2)), 1.0)
    with pytest.raises(ValueError, match=match):
        ini.mds(Y, 2, **opts)


def test_mds_without_positive_correlations_raises():
    Y = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]) * 0.0
    Y[0, 0] = 1.0
    with pytest.raises(ValueError, match='no positive correlations'):
        ini.mds(Y, 1)


@pytest.mark.parametrize('k', [0, 10, [3, 0]])
def test_isomap_rejects_bad_neighbours(k):
    Y = _rng(22).standard_normal((10, 3))
    with pytest.raises(ValueError, match='n_neighbors'):
        ini.isomap(Y, 2, n_neighbors=k)


def test_initialise_per_method_options():
    rng = _rng(23)
    Y = _exact_data(rng.standard_normal((20, 2)), 1.0)
    opts = {'mds': {'n_starts': 2}, 'isomap': {'n_neighbors': 5}, 'random': {'scale': 0.1}}
    for method in ('pca', 'mds', 'isomap', 'random'):
        Z = ini.initialise(method, Y, 2, rng=1, **opts)
        assert Z.shape == (20, 2)
    assert np.all(np.abs(ini.initialise('random', Y, 2, rng=1, **opts)) < 1.0)
    np.testing.assert_array_equal(ini.initialise('isomap', Y, 2, **opts),
                                  ini.isomap(Y, 2, n_neighbors=5))
    with pytest.raises(ValueError, match='mds'):
        ini.initialise('pca', Y, 2, mds=3)


# ---------------------------------------------------------------------------- Procrustes

def test_procrustes_invariances_and_scipy_agreement():
    from scipy.spatial import procrustes as scipy_procrustes

    from latent_control.procrustes import procrustes_align
    rng = _rng(24)
    X = rng.standard_normal((30, 2))
    theta = 0.7
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    Y = 3.0 * X @ R @ np.diag([1.0, -1.0]) + 5.0      # rotate, reflect, scale, shift
    aligned, err = procrustes_align(X, Y)
    assert err < 1e-20
    np.testing.assert_allclose(aligned, X, atol=1e-12)
    noisy = X + 0.2 * rng.standard_normal(X.shape)
    assert procrustes_error(X, noisy) == pytest.approx(scipy_procrustes(X, noisy)[2],
                                                       rel=1e-10)
    # by definition: residual SSE over the centred reference's sum of squares
    aligned, err = procrustes_align(X, noisy)
    assert err == pytest.approx(np.sum((aligned - X) ** 2) / np.sum((X - X.mean(0)) ** 2))
    assert procrustes_error(X, rng.standard_normal((30, 2))) > 0.5


def test_procrustes_options_and_padding():
    rng = _rng(25)
    X = rng.standard_normal((20, 2))
    mirrored = X * np.array([1.0, -1.0])
    assert procrustes_error(X, mirrored) < 1e-20
    assert procrustes_error(X, mirrored, reflection=False) > 0.1
    assert procrustes_error(X, 2.0 * X, scaling=False) > 0.5
    padded = np.column_stack([X[:, 0], np.zeros(20)])
    assert procrustes_error(X, X[:, :1]) == pytest.approx(procrustes_error(X, padded))
    assert 0.0 < procrustes_error(X, X[:, :1]) < 1.0


@pytest.mark.parametrize('ref, other, match', [
    (np.ones(5), np.ones((5, 2)), 'reference'),
    (np.ones((5, 2)), np.ones((4, 2)), 'other'),
    (np.ones((5, 2)), np.ones((5, 2)), 'all points equal'),
    (np.full((5, 2), np.nan), np.ones((5, 2)), 'finite'),
])
def test_procrustes_rejects_bad_input(ref, other, match):
    with pytest.raises(ValueError, match=match):
        procrustes_error(ref, other)


def test_fast_stress_objective_matches_reference():
    rng = _rng(26)
    n = 15
    d = np.abs(rng.standard_normal((n, n)))
    d = d + d.T
    np.fill_diagonal(d, 0.0)
    w = np.triu((rng.uniform(size=(n, n)) > 0.4).astype(float), 1)
    w = w + w.T
    Z = rng.standard_normal((3, n, 2))
    Z[0, 1] = Z[0, 0]                              # coincident points
    value, grad = ini._stress_objective(d, w, Z.shape)(Z.ravel())
    E, G = ini.stress_squared_and_grad(Z, d, w)
    assert value == pytest.approx(np.sum(E), rel=1e-10)
    np.testing.assert_allclose(grad.reshape(Z.shape), G, rtol=1e-9, atol=1e-12)


def test_completed_classical_start_exact_without_missing_and_finite_with():
    rng = _rng(27)
    Z = rng.standard_normal((30, 2))
    d = np.sqrt(np.sum((Z[:, None] - Z[None]) ** 2, -1))
    full = 1.0 - np.eye(30)
    assert procrustes_error(Z, ini.completed_classical_start(d, full, 2)) < 1e-12
    w = (d < np.quantile(d, 0.7)).astype(float)
    np.fill_diagonal(w, 0.0)
    Zc = ini.completed_classical_start(d, w, 2)
    assert np.all(np.isfinite(Zc))
    assert procrustes_error(Z, Zc) < 0.1           # a good start, refined by Stress
    Zs, stresses, _ = ini.stress_mds(d, w, 2, n_starts=1, classical_start=True)
    assert procrustes_error(Z, Zs[0]) < 1e-3


@pytest.mark.parametrize('n, expected', [(50, 20), (200, 20), (400, 5), (2000, 3)])
def test_auto_starts(n, expected):
    assert ini.auto_starts(n) == expected


def test_mds_decentring_recovers_centred_gp_data():
    from latent_control.initialisations import mds
    from latent_control.kernels import kernel_matrix, KernelParams
    from latent_control.procrustes import procrustes_error
    rng = np.random.default_rng(0)
    Z = rng.standard_normal((100, 2))
    K = kernel_matrix(Z, KernelParams(1.0, 1.41, 1e-12, 1e-7))
    Y = np.linalg.cholesky(K) @ rng.standard_normal((100, 65))
    Y = (Y - Y.mean(0)) / Y.std(0)
    plain = procrustes_error(Z, mds(Y, 2, rng=0, n_starts=5, decentre=0))
    Zd, info = mds(Y, 2, rng=0, n_starts=5, return_info=True)
    assert info['decentre_steps'] == 4
    assert procrustes_error(Z, Zd) < 0.5 * plain
    np.testing.assert_allclose(np.sqrt(np.mean(Zd ** 2)), 1.0)
    assert mds(Y + 1.0, 2, rng=0, n_starts=2, decentre='auto', return_info=True)[1][
        'decentre_steps'] == 0
    for bad in ('yes', -1, True):
        with pytest.raises(ValueError, match='decentre'):
            mds(Y, 2, rng=0, n_starts=1, decentre=bad)
