"""Tests of the sparse GPLVM: bound, gradients, exactness at U = Z, fitting, encoders, I/O."""

from latent_control.gplvm import gp_neg_log_likelihood, GPLVM, load_model
from latent_control.kernels import cross_kernel, kernel_matrix, KernelParams
from latent_control.model_file import ModelFileError
from latent_control.sparse_gplvm import (
    BoundWorkspace, default_max_iter, kmeans_inducing, make_gplvm, SPARSE_ABOVE, sparse_bound,
    sparse_posterior, SparseGPLVM)
import numpy as np
import pytest

PARAMS = KernelParams(1.3, 0.8, 0.2, 0.05)


def _problem(N=40, D=5, Q=2, M=7, seed=0):
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((N, Q))
    U = rng.standard_normal((M, Q))
    W = rng.standard_normal((Q, D))
    Y = np.sin(Z @ W) + 0.1 * rng.standard_normal((N, D))
    return Y - Y.mean(0), Z, U


def _synthetic(N=200, D=8, seed=0, noise=0.05):
    """Smooth 2-D latent curve mapped through a random smooth function, plus noise."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0 * np.pi, N)
    Zt = np.c_[np.sin(t) * 1.5, np.sin(2 * t)]
    Y = np.tanh(Zt @ rng.standard_normal((2, D)) + 0.3 * rng.standard_normal(D))
    return Y + noise * rng.standard_normal((N, D)), Zt


def _dense_bound(Y, Z, U, p, jitter):
    """Naive O(N^3) oracle: log N(Y | 0, Qnn + s2 I) - D / (2 s2) tr(Knn - Qnn)."""
    N, D = Y.shape
    Kfu = cross_kernel(Z, U, p)
    Kuu = cross_kernel(U, U, p) + jitter * np.eye(len(U))
    Qnn = Kfu @ np.linalg.solve(Kuu, Kfu.T)
    C = Qnn + p.noise * np.eye(N)
    _, logdet = np.linalg.slogdet(C)
    fit = np.trace(np.linalg.solve(C, Y @ Y.T))
    trace = N * (p.variance + p.bias) - np.trace(Qnn)
    return -0.5 * (N * D * np.log(2 * np.pi) + D * logdet + fit) - 0.5 * D / p.noise * trace


def _num_grad(f, x, h=1e-6):
    g = np.zeros(x.size)
    flat = x.ravel()
    for i in range(x.size):
        xp = flat.copy()
        xm = flat.copy()
        xp[i] += h
        xm[i] -= h
        g[i] = (f(xp.reshape(x.shape)) - f(xm.reshape(x.shape))) / (2 * h)
    return g.reshape(x.shape)


# ---------------------------------------------------------------------- the bound
def test_bound_matches_dense_oracle():
    Y, Z, U = _problem()
    F = sparse_bound(Y, Z, U, PARAMS, jitter=1e-6, grad=False)
    assert F == pytest.approx(_dense_bound(Y, Z, U, PARAMS, 1e-6), rel=1e-9)


@pytest.mark.parametrize('block', ['Z', 'U', 'log'])
def test_bound_gradients_match_finite_differences(block):
    Y, Z, U = _problem()
    F, dZ, dU, dlog = sparse_bound(Y, Z, U, PARAMS)
    if block == 'Z':
        num = _num_grad(lambda a: sparse_bound(Y, a, U, PARAMS, grad=False), Z)
        ana = dZ
    elif block == 'U':
        num = _num_grad(lambda a: sparse_bound(Y, Z, a, PARAMS, grad=False), U)
        ana = dU
    else:
        num = _num_grad(lambda t: sparse_bound(Y, Z, U, KernelParams.from_log(t), grad=False),
                        PARAMS.to_log())
        ana = dlog
    np.testing.assert_allclose(ana, num, rtol=1e-5, atol=1e-6 * np.abs(num).max())


@pytest.mark.parametrize('name', KernelParams.NAMES)
def test_each_log_hyperparameter_gradient(name):
    Y, Z, U = _problem(N=25, M=5, seed=1)
    k = KernelParams.NAMES.index(name)
    theta = PARAMS.to_log()
    _, _, _, dlog = sparse_bound(Y, Z, U, PARAMS)

    def f(v):
        t = theta.copy()
        t[k] = v
        return sparse_bound(Y, Z, U, KernelParams.from_log(t), grad=False)
    h = 1e-6
    num = (f(theta[k] + h) - f(theta[k] - h)) / (2 * h)
    assert dlog[k] == pytest.approx(num, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize('seed', range(4))
def test_bound_below_exact_likelihood(seed):
    Y, Z, U = _problem(N=30, M=6, seed=seed)
    exact = -gp_neg_log_likelihood(Z, PARAMS, Y)[0]
    F = sparse_bound(Y, Z, U, PARAMS, jitter=1e-8, grad=False)
    assert F < exact
    # more inducing points (a superset) give a tighter bound
    U2 = np.vstack([U, Z[:10]])
    F2 = sparse_bound(Y, Z, U2, PARAMS, jitter=1e-8, grad=False)
    assert F < F2 < exact


def test_bound_equals_exact_when_inducing_points_are_training_points():
    Y, Z, _ = _problem(N=30)
    exact = -gp_neg_log_likelihood(Z, PARAMS, Y)[0]
    F = sparse_bound(Y, Z, Z.copy(), PARAMS, jitter=1e-10, grad=False)
    assert F == pytest.approx(exact, rel=1e-7)


def test_posterior_equals_exact_prediction_at_full_inducing_set():
    Y, Z, _ = _problem(N=30)
    post = sparse_posterior(Y, Z, Z.copy(), PARAMS, jitter=1e-10)
    K = kernel_matrix(Z, PARAMS)
    Zs = np.random.default_rng(5).standard_normal((7, 2))
    ks = cross_kernel(Zs, Z, PARAMS)
    mean_exact = ks @ np.linalg.solve(K, Y)
    var_exact = PARAMS.variance + PARAMS.bias - np.einsum('ij,ji->i', ks,
                                                          np.linalg.solve(K, ks.T))
    mean, var = post.predict(Zs)
    np.testing.assert_allclose(mean, mean_exact, atol=1e-6)
    np.testing.assert_allclose(var, var_exact, atol=1e-6)


def test_bound_memory_is_linear_in_n():
    """N = 20,000: an N x N matrix would take 3.2 GB; the bound needs a few (N, M)."""
    import tracemalloc
    rng = np.random.default_rng(0)
    N, M, D = 20000, 20, 5
    Z = rng.standard_normal((N, 2))
    Y = rng.standard_normal((N, D))
    U = rng.standard_normal((M, 2))
    tracemalloc.start()
    sparse_bound(Y, Z, U, KernelParams())
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 12 * N * M * 8 + 4 * N * D * 8   # ~ 45 MB


def test_kmeans_inducing_is_seeded_and_covers_data():
    Z = np.random.default_rng(0).standard_normal((500, 2))
    U1 = kmeans_inducing(Z, 20, rng=3)
    U2 = kmeans_inducing(Z, 20, rng=3)
    np.testing.assert_array_equal(U1, U2)
    assert U1.shape == (20, 2)
    assert len(np.unique(np.round(U1, 9), axis=0)) == 20

    def quantisation_error(U):
        return np.mean(np.min(np.sum((Z[:, None] - U[None]) ** 2, axis=2), axis=1))
    subset = Z[np.random.default_rng(3).choice(500, 20, replace=False)]
    assert quantisation_error(U1) < 0.7 * quantisation_error(subset)
    np.testing.assert_array_equal(kmeans_inducing(Z[:5], 10), Z[:5])


# ---------------------------------------------------------------------- the model
def test_objective_gradient_of_model_every_block():
    """The optimiser's objective (bound + latent prior + 1/l^2 prior) vs differences."""
    Y, _ = _synthetic(N=40, D=5)
    model = SparseGPLVM(2, n_inducing=6, seed=0, inv_lengthscale_prior=(0.0, 1.0))
    model.fit(Y, max_iter=3)
    model._ws = BoundWorkspace(model._Yn, 6, 2)
    x = np.concatenate([model._latent_params, model.inducing_.ravel(),
                        model.kernel_.to_log()])
    x = x + 0.05 * np.random.default_rng(1).standard_normal(x.size)
    _, g = model._fun(x)
    # h = 1e-4: K_uu of 6 inducing points at lengthscale ~3 is ill-conditioned, so
    # round-off dominates smaller central differences (the truncation error is O(h^2))
    num = _num_grad(lambda v: model._fun(v)[0], x, h=1e-4)
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-5 * np.abs(num).max())


def test_max_iter_zero_matches_exact_model_with_full_inducing_set():
    Y, _ = _synthetic(N=40, D=6)
    Z0 = np.random.default_rng(2).standard_normal((40, 2))   # well-conditioned K_uu
    kern = {'variance': 1.1, 'lengthscale': 0.9, 'bias': 0.135, 'noise': 0.02}
    full = GPLVM(2, init=Z0, kernel=kern, latent_prior=False).fit(Y, max_iter=0)
    sp = SparseGPLVM(2, init=Z0, kernel=kern, latent_prior=False, inducing=Z0, jitter=1e-10)
    sp.fit(Y, max_iter=0)
    assert sp.log_likelihood() == pytest.approx(full.log_likelihood(), rel=1e-7)
    Zs = Z0[::7] + 0.1
    m1, v1 = full.decode(Zs)
    m2, v2 = sp.decode(Zs)
    np.testing.assert_allclose(m2, m1, atol=1e-6)
    np.testing.assert_allclose(v2, v1, atol=1e-6)


def test_fit_increases_bound_and_stays_below_exact():
    Y, _ = _synthetic(N=150, D=6)
    m0 = SparseGPLVM(2, n_inducing=20, seed=0).fit(Y, max_iter=0)
    m = SparseGPLVM(2, n_inducing=20, seed=0).fit(Y, max_iter=150)
    assert m.log_likelihood() > m0.log_likelihood() + 50
    assert m.n_fev_ > 10
    assert m.inducing_.shape == (20, 2)
    assert not np.allclose(m.inducing_, m0.inducing_)     # inducing inputs optimised
    exact = GPLVM(2, init=m.latent_, kernel=m.kernel_, latent_prior=False,
                  unwrap=False).fit(Y, max_iter=0)
    assert m.log_likelihood(include_priors=False) <= exact.log_likelihood(
        include_priors=False) + 1e-6


def test_sparse_close_to_full_model_on_synthetic_data():
    """
    Per-point log-likelihood and reconstruction stay near the full model's.

    Small N here; N = 1,000 with 100 inducing points is in bench/bench_sparse.py.
    """
    Y, _ = _synthetic(N=300, D=8, noise=0.05)
    full = GPLVM(2, seed=0).fit(Y, max_iter=150)
    sp = SparseGPLVM(2, n_inducing=60, seed=0).fit(Y, max_iter=300)
    lf = full.log_likelihood(include_priors=False) / len(Y)
    ls = sp.log_likelihood(include_priors=False) / len(Y)
    assert abs(ls - lf) <= 0.03 * abs(lf)
    rf = np.sqrt(np.mean((full.decode(full.latent_)[0] - Y) ** 2))
    rs = np.sqrt(np.mean((sp.decode(sp.latent_)[0] - Y) ** 2))
    assert rs <= 1.1 * rf + 1e-3


def test_decode_with_grad_matches_differences_and_decode():
    Y, _ = _synthetic(N=80, D=5)
    m = SparseGPLVM(2, n_inducing=15, seed=0).fit(Y, max_iter=40)
    z = m.latent_[3] + 0.05
    mean, var, dmean, dvar = m.decode_with_grad(z)
    mb, vb = m.decode(z)
    np.testing.assert_allclose(mean, mb[0], atol=1e-12)
    assert var == pytest.approx(vb[0], abs=1e-12)
    num_m = np.stack([(m.decode(z + h)[0][0] - m.decode(z - h)[0][0]) / 2e-4
                      for h in np.eye(2) * 1e-4], axis=1)
    num_v = np.array([(m.decode(z + h)[1][0] - m.decode(z - h)[1][0]) / 2e-4
                      for h in np.eye(2) * 1e-4])
    np.testing.assert_allclose(dmean, num_m, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(dvar, num_v, rtol=1e-5, atol=1e-8)
    means, vars_ = m.decode(m.latent_[:4])
    assert means.shape == (4, 5) and vars_.shape == (4,)
    assert np.all(vars_ >= 0)


@pytest.mark.parametrize('method', ['gp', 'ml', 'll', 'gp+ml'])
def test_encoders_reconstruct_training_postures(method):
    Y, _ = _synthetic(N=120, D=6, noise=0.01)
    m = SparseGPLVM(2, n_inducing=25, seed=0,
                    encoder_options={'gp+ml': {'n_random': 30, 'n_noisy': 30}})
    m.fit(Y, max_iter=100)
    Z = m.encode(Y[::6], method)
    assert Z.shape == (20, 2)
    err = np.sqrt(np.mean((m.decode(Z)[0] - Y[::6]) ** 2))
    limit = {'ml': 0.03, 'll': 0.06, 'gp': 0.15, 'gp+ml': 0.15}[method]
    assert err < limit
    assert m.encode(Y[0], method).shape == (1, 2)


def test_ml_encoder_recovers_latent_points_of_decoded_postures():
    Y, _ = _synthetic(N=120, D=6, noise=0.01)
    m = SparseGPLVM(2, n_inducing=25, seed=0).fit(Y, max_iter=100)
    Zt = m.latent_[5::10] + 0.02
    Yt, _ = m.decode(Zt)
    Z = m.encode(Yt, 'ml')
    assert np.max(np.linalg.norm(Z - Zt, axis=1)) < 1e-3


def test_encoder_subset_for_large_n():
    Y, _ = _synthetic(N=400, D=5)
    m = SparseGPLVM(2, n_inducing=20, seed=0, encoder_points=100).fit(Y, max_iter=20)
    enc = m.encoder('gp')
    assert enc.X.shape == (100, 5)


# ---------------------------------------------------------------------- I/O
def test_save_load_round_trip(tmp_path):
    Y, _ = _synthetic(N=100, D=5)
    seq = np.repeat(np.arange(4), 25)
    m = SparseGPLVM(2, n_inducing=12, seed=0,
                    encoder_options={'gp+ml': {'n_random': 20, 'n_noisy': 20}})
    m.fit(Y, sequences=seq, max_iter=30)
    Ynew = Y[::9] + 0.01
    before = {meth: m.encode(Ynew, meth) for meth in ('gp', 'ml', 'll', 'gp+ml')}
    path = tmp_path / 'sparse.npz'
    m.save(path)
    for loaded in (SparseGPLVM.load(path), load_model(path)):
        assert isinstance(loaded, SparseGPLVM)
        np.testing.assert_array_equal(loaded.decode(m.latent_[:9])[0],
                                      m.decode(m.latent_[:9])[0])
        np.testing.assert_array_equal(loaded.decode(m.latent_[:9])[1],
                                      m.decode(m.latent_[:9])[1])
        for meth, Z in before.items():
            np.testing.assert_array_equal(loaded.encode(Ynew, meth), Z)
        assert loaded.log_likelihood() == m.log_likelihood()
        np.testing.assert_array_equal(loaded.inducing_, m.inducing_)
        np.testing.assert_array_equal(loaded.sequences_, seq)


def test_load_rejects_corrupt_and_foreign_files(tmp_path):
    Y, _ = _synthetic(N=50, D=5)
    m = SparseGPLVM(2, n_inducing=8, seed=0).fit(Y, max_iter=5)
    path = tmp_path / 'm.npz'
    m.save(path)
    data = path.read_bytes()
    trunc = tmp_path / 't.npz'
    trunc.write_bytes(data[:len(data) // 2])
    with pytest.raises(ModelFileError):
        SparseGPLVM.load(trunc)
    full = tmp_path / 'full.npz'
    GPLVM(2, seed=0).fit(Y, max_iter=2).save(full)
    with pytest.raises(ModelFileError):
        SparseGPLVM.load(full)
    junk = tmp_path / 'junk.npz'
    junk.write_bytes(b'not a model')
    with pytest.raises(ModelFileError):
        SparseGPLVM.load(junk)


# ---------------------------------------------------------------------- input checks
@pytest.mark.parametrize('kwargs, match', [
    ({'n_inducing': 0}, 'n_inducing'),
    ({'n_inducing': 2.5}, 'n_inducing'),
    ({'inducing': 'grid'}, 'inducing'),
    ({'inducing': np.zeros((4, 3))}, 'inducing'),
    ({'inducing': np.full((4, 2), np.nan)}, 'inducing'),
    ({'jitter': -1.0}, 'jitter'),
    ({'encoder_points': 1}, 'encoder_points'),
    ({'warmup': -1}, 'warmup'),
    ({'warmup': 2.0}, 'warmup'),
    ({'warmup_fixed': ('lengthscale', 'width')}, 'warmup_fixed'),
    ({'latent_dim': 0}, 'latent_dim'),
])
def test_constructor_checks(kwargs, match):
    kwargs = dict(kwargs)
    q = kwargs.pop('latent_dim', 2)
    with pytest.raises(ValueError, match=match):
        SparseGPLVM(q, **kwargs)


@pytest.mark.parametrize('Y, match', [
    (np.ones((10,)), 'Y'),
    (np.full((10, 4), np.nan), 'finite'),
    (np.ones((2, 4)), 'at least 3'),
    (np.random.default_rng(0).standard_normal((10, 2)), 'latent_dim'),
])
def test_fit_input_checks(Y, match):
    with pytest.raises(ValueError, match=match):
        SparseGPLVM(2, n_inducing=4).fit(Y, max_iter=1)


def test_dense_initialisation_refused_for_large_n():
    Y = np.random.default_rng(0).standard_normal((60, 4))
    with pytest.raises(ValueError, match='pca'):
        SparseGPLVM(2, init='mds', max_dense_init=50).fit(Y, max_iter=1)


def test_duplicate_postures_and_few_points():
    Y, _ = _synthetic(N=30, D=4)
    Y = np.vstack([Y, Y[:10]])
    m = SparseGPLVM(2, n_inducing=100, seed=0).fit(Y, max_iter=20)
    assert m.inducing_.shape == (40, 2)        # M capped at N
    assert np.isfinite(m.log_likelihood())


def test_default_iteration_budget_falls_with_n(monkeypatch):
    assert default_max_iter(100) == 2000
    assert default_max_iter(1000) == 2000
    assert default_max_iter(2000) == 1000
    assert default_max_iter(4000) == 500
    assert default_max_iter(50000) == 500
    import latent_control.sparse_gplvm as sg
    seen = []

    def spy(*args, options, **kwargs):
        seen.append(options['maxiter'])
        return minimize(*args, options={**options, 'maxiter': 3}, **kwargs)
    minimize = sg.minimize
    Y, _ = _synthetic(N=40, D=4)
    monkeypatch.setattr(sg, 'minimize', spy)
    SparseGPLVM(2, n_inducing=10, seed=0, warmup=0).fit(Y)
    SparseGPLVM(2, n_inducing=10, seed=0, warmup=0).fit(Y, max_iter=7)
    assert seen == [2000, 7]
    with pytest.raises(ValueError, match='max_iter'):
        SparseGPLVM(2, n_inducing=4).fit(Y, max_iter=-1)


def test_make_gplvm_dispatch():
    assert type(make_gplvm(2)) is GPLVM
    assert type(make_gplvm(2, n_points=SPARSE_ABOVE)) is GPLVM
    big = make_gplvm(2, n_points=SPARSE_ABOVE + 1, seed=1)
    assert isinstance(big, SparseGPLVM) and big.n_inducing == 100
    assert make_gplvm(2, sparse={'n_inducing': 30}).n_inducing == 30
    assert type(make_gplvm(2, n_points=10 ** 6, sparse=False)) is GPLVM


def test_fit_projects_initial_points_onto_template_prior():
    """As GPLVM.fit: computed initial points go through the latent priors' project()."""
    from latent_control.template_prior import TemplatePrior
    rng = np.random.default_rng(0)
    t = np.tile(np.linspace(0, 1, 10), 4)
    seq = np.repeat(np.arange(4), 10)
    Y = np.column_stack([np.sin(3 * t) + 0.1 * seq, np.cos(3 * t), t, 0.2 * seq])
    Y += 0.01 * rng.standard_normal(Y.shape)
    sparse = SparseGPLVM(2, init='random', seed=0, n_inducing=6,
                         template_prior=True).fit(Y, seq, max_iter=0)
    exact = GPLVM(2, init='random', seed=0, template_prior=True).fit(Y, seq, max_iter=0)
    np.testing.assert_allclose(sparse.latent_, exact.latent_, atol=1e-12)
    Z = sparse.latent_
    np.testing.assert_allclose(TemplatePrior(seq, 2).project(Z), Z, atol=1e-9)


# ---------------------------------------------------------------------- warm-up
def _recording_fit(model, Y, max_iter):
    """Fit, recording the kernel hyperparameters of every bound evaluation, (n_fev, 4)."""
    seen = []
    terms = model._sparse_terms

    def spy(Z, U, theta):
        seen.append(np.exp(theta))
        return terms(Z, U, theta)
    model._sparse_terms = spy
    model.fit(Y, max_iter=max_iter)
    return np.array(seen[:model.n_fev_])          # the last one is _finalise's


@pytest.mark.parametrize('fixed_names', [('variance', 'lengthscale'), ('noise',)])
def test_warmup_holds_hyperparameters_then_frees_them(fixed_names):
    Y, _ = _synthetic(N=60, D=5)
    kern = {'variance': 1.0, 'lengthscale': 1.0, 'bias': 0.135, 'noise': 0.01}
    model = SparseGPLVM(2, n_inducing=8, seed=0, kernel=kern, warmup=6,
                        warmup_fixed=fixed_names)
    seen = _recording_fit(model, Y, max_iter=20)
    assert model.warmup_iter_ == 6 and model.n_iter_ == 20
    assert 6 < model.warmup_fev_ < model.n_fev_
    idx = [KernelParams.NAMES.index(n) for n in fixed_names]
    other = [k for k in range(4) if k not in idx]
    start = np.array([kern[n] for n in KernelParams.NAMES])
    warm, after = seen[:model.warmup_fev_], seen[model.warmup_fev_:]
    np.testing.assert_allclose(warm[:, idx], np.tile(start[idx], (len(warm), 1)),
                               rtol=1e-14)       # exp(log(.)) round-off only
    assert np.ptp(warm[:, other], axis=0).min() > 0      # the others move from the start
    assert np.all(np.abs(np.log(after[-1, idx] / start[idx])) > 1e-3)   # freed
    np.testing.assert_allclose(after[0], warm[-1])   # phase 2 starts where phase 1 ended


def test_warmup_is_at_most_half_the_fit_and_zero_is_one_phase(monkeypatch):
    import latent_control.sparse_gplvm as sg
    Y, _ = _synthetic(N=40, D=4)
    calls = []

    def spy(*args, options, **kwargs):
        calls.append(options['maxiter'])
        return minimize(*args, options=options, **kwargs)
    minimize = sg.minimize
    monkeypatch.setattr(sg, 'minimize', spy)
    m = SparseGPLVM(2, n_inducing=6, seed=0, warmup=100).fit(Y, max_iter=10)
    assert calls == [5, 5] and m.warmup_iter_ == 5
    calls.clear()
    m = SparseGPLVM(2, n_inducing=6, seed=0, warmup=0).fit(Y, max_iter=10)
    assert calls == [10] and m.warmup_iter_ == 0
    calls.clear()                          # nothing left to free: no warm-up
    SparseGPLVM(2, n_inducing=6, seed=0, fixed=('variance', 'lengthscale')).fit(Y, max_iter=10)
    assert calls == [10]


def test_warmup_objective_gradient_matches_differences():
    """Phase 1 optimises a reduced vector (no variance, lengthscale): check its gradient."""
    Y, _ = _synthetic(N=40, D=5)
    model = SparseGPLVM(2, n_inducing=6, seed=0, inv_lengthscale_prior=(0.0, 1.0))
    model.fit(Y, max_iter=4)
    model._ws = BoundWorkspace(model._Yn, 6, 2)
    free = np.array([False, False, True, True])
    x = model._phase_vector(model._latent_params, model.inducing_, model.kernel_.to_log(),
                            free)
    assert x.size == 40 * 2 + 6 * 2 + 2
    x = x + 0.05 * np.random.default_rng(1).standard_normal(x.size)
    _, g = model._fun(x)
    num = _num_grad(lambda v: model._fun(v)[0], x, h=1e-4)
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-5 * np.abs(num).max())
    theta = model._unpack(x)[3]
    np.testing.assert_allclose(theta[:2], model.kernel_.to_log()[:2])   # held


def test_warmup_fit_stays_below_exact_and_round_trips(tmp_path):
    Y, _ = _synthetic(N=120, D=6)
    m = SparseGPLVM(2, n_inducing=15, seed=0, warmup=30).fit(Y, max_iter=90)
    assert m.warmup_iter_ == 30
    exact = GPLVM(2, init=m.latent_, kernel=m.kernel_, latent_prior=False).fit(Y, max_iter=0)
    assert m.log_likelihood(include_priors=False) <= exact.log_likelihood(
        include_priors=False) + 1e-6
    path = tmp_path / 'warm.npz'
    m.save(path)
    loaded = SparseGPLVM.load(path)
    assert loaded.warmup == 30 and loaded.warmup_fixed == ('variance', 'lengthscale')
