"""Tests of the GPLVM: objective and gradients, priors, fitting, decoding, checks, I/O."""

from latent_control.gplvm import (
    cholesky_inverse, effective_outputs, gp_neg_log_likelihood, GPLVM, load_model)
from latent_control.kernels import kernel_matrix, KernelParams
from latent_control.model_file import ModelFileError
import numpy as np
import pytest
from test_kernels import _num_grad   # central differences (shared helper)


def _synthetic(N=30, D=6, Q=2, ell=1.0, seed=0):
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((N, Q))
    K = kernel_matrix(Z, KernelParams(1.0, ell, 1e-6, 1e-4))
    Y = np.linalg.cholesky(K) @ rng.standard_normal((N, D))
    return Y * np.linspace(0.5, 2.0, D) + np.arange(D), Z


def _x(model):
    return model._pack(model._latent_params, model.kernel_.to_log())


def _check_objective_grad(model, rtol=1e-5):
    x = _x(model) + 0.05 * np.random.default_rng(3).standard_normal(_x(model).size)
    f, g = model._fun(x)
    num = _num_grad(lambda v: model._fun(v)[0], x)
    np.testing.assert_allclose(g, num, rtol=rtol, atol=1e-5 * max(1.0, np.abs(num).max()))
    return g


def test_nll_matches_dense_formula():
    Y, Z = _synthetic()
    p = KernelParams(1.2, 0.9, 0.2, 0.05)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    K = kernel_matrix(Z, p)
    N, D = Yn.shape
    expected = 0.5 * (D * N * np.log(2 * np.pi) + D * np.linalg.slogdet(K)[1]
                      + np.trace(np.linalg.solve(K, Yn @ Yn.T)))
    nll, _, _, _ = gp_neg_log_likelihood(Z, p, Yn)
    nll2, dZ2, dlog2, _ = gp_neg_log_likelihood(Z, p, effective_outputs(Yn), D=D)
    Ywide = np.hstack([Yn] * 6)     # D > N: factor of Y Y^T with N columns
    Yeff = effective_outputs(Ywide)
    assert Yeff.shape[1] <= N
    np.testing.assert_allclose(Yeff @ Yeff.T, Ywide @ Ywide.T, rtol=1e-10, atol=1e-9)
    a = gp_neg_log_likelihood(Z, p, Ywide)
    b = gp_neg_log_likelihood(Z, p, Yeff, D=Ywide.shape[1])
    assert a[0] == pytest.approx(b[0], rel=1e-10)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(a[2], b[2], rtol=1e-8, atol=1e-8)
    assert nll == pytest.approx(expected, rel=1e-10)
    assert nll2 == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize('D', [5, 40])   # Y path (D < N) and Y Y^T path (D > N)
@pytest.mark.parametrize('latent_prior', [False, True, 0.5])
def test_objective_gradient_every_block(D, latent_prior):
    Y, Z = _synthetic(N=12, D=D)
    m = GPLVM(2, init=Z, latent_prior=latent_prior,
              kernel=KernelParams(1.1, 0.8, 0.2, 0.05)).fit(Y, max_iter=0)
    g = _check_objective_grad(m)
    assert g.size == 12 * 2 + 4


def test_gradient_inv_lengthscale_prior_and_fixed():
    Y, Z = _synthetic(N=10, D=4)
    m = GPLVM(2, init=Z, inv_lengthscale_prior=(0.0, 1.0), fixed=('bias',)).fit(Y, max_iter=0)
    g = _check_objective_grad(m)
    assert g.size == 10 * 2 + 3
    m2 = GPLVM(2, init=Z, inv_lengthscale_prior=None, fixed=('bias',)).fit(Y, max_iter=0)
    gamma = 1.0 / m.kernel_.lengthscale ** 2
    expected = 0.5 * gamma ** 2 + 0.5 * np.log(2 * np.pi)
    assert m2.log_likelihood() - m.log_likelihood() == pytest.approx(expected, rel=1e-10)


def test_log_likelihood_parts():
    Y, Z = _synthetic(N=15, D=4)
    m = GPLVM(2, init=Z).fit(Y, max_iter=0)
    prior = 0.5 * np.sum(Z ** 2) + 0.5 * Z.size * np.log(2 * np.pi)
    assert m.log_likelihood(include_priors=False) - m.log_likelihood() == pytest.approx(
        prior, rel=1e-10)
    np.testing.assert_array_equal(m.latent_, Z)
    assert m.n_iter_ == 0 and not m.converged_


class _QuadPrior:
    """0.5 * c * |Z - 1|^2, a latent-prior protocol object."""

    def __init__(self, c):
        self.c = c

    def value_and_grad(self, Z):
        return 0.5 * self.c * np.sum((Z - 1.0) ** 2), self.c * (Z - 1.0)


def test_custom_latent_prior_protocol():
    Y, Z = _synthetic(N=10, D=4)
    base = GPLVM(2, init=Z).fit(Y, max_iter=0)
    m = GPLVM(2, init=Z, latent_priors=[_QuadPrior(2.0)]).fit(Y, max_iter=0)
    assert base.log_likelihood() - m.log_likelihood() == pytest.approx(
        np.sum((Z - 1.0) ** 2), rel=1e-10)
    _check_objective_grad(m)


class _LinearParam:
    """Back-constraint-like parametrisation Z = Yn W (n_params = D Q)."""

    def __init__(self, Yn, latent_dim):
        self.Yn = Yn
        self.Q = latent_dim
        self.n_params = Yn.shape[1] * latent_dim

    def initial_params(self, Z0):
        return np.linalg.lstsq(self.Yn, Z0, rcond=None)[0].ravel()

    def latent(self, theta):
        return self.Yn @ theta.reshape(-1, self.Q)

    def grad(self, theta, dZ):
        return (self.Yn.T @ dZ).ravel()

    def encode(self, Yn, theta):
        return Yn @ theta.reshape(-1, self.Q)


def test_parametrisation_protocol(monkeypatch):
    Y, Z = _synthetic(N=12, D=5)
    m = GPLVM(2, init=Z)
    monkeypatch.setattr(m, '_build_parametrisation', lambda Yn: _LinearParam(Yn, 2))
    m.fit(Y, max_iter=0)
    _check_objective_grad(m)
    m._encoders = {}
    m.fit(Y, max_iter=30)
    np.testing.assert_allclose(m.latent_, m._param.latent(m._latent_params))
    m.back_constraints = True
    np.testing.assert_allclose(m.encode(Y, 'bc'), m.latent_, atol=1e-10)


def test_fit_improves_and_reports():
    Y, Z = _synthetic(N=40, D=8)
    m0 = GPLVM(2, init=Z + 0.3).fit(Y, max_iter=0)
    m = GPLVM(2, init=Z + 0.3).fit(Y, max_iter=200)
    assert m.log_likelihood() > m0.log_likelihood() + 1.0
    assert 0 < m.n_iter_ <= 200 and m.n_fev_ >= m.n_iter_
    assert isinstance(m.message_, str) and isinstance(m.converged_, bool)
    short = GPLVM(2, init=Z + 0.3).fit(Y, max_iter=3)
    assert short.n_iter_ == 3 and not short.converged_


def test_fixed_hyperparameters_stay():
    Y, Z = _synthetic(N=20, D=5)
    p = KernelParams(1.5, 0.7, 0.3, 0.02)
    m = GPLVM(2, init=Z, kernel=p, fixed=True).fit(Y, max_iter=20)
    assert m.kernel_.as_dict() == pytest.approx(p.as_dict(), rel=1e-12)
    m = GPLVM(2, init=Z, kernel=p, fixed=('noise',)).fit(Y, max_iter=20)
    assert m.kernel_.noise == pytest.approx(0.02, rel=1e-12)
    assert m.kernel_.lengthscale != pytest.approx(0.7, rel=1e-6)


def test_decode_shapes_units_and_consistency():
    Y, Z = _synthetic(N=30, D=6)
    m = GPLVM(2, init=Z, kernel=KernelParams(noise=1e-4)).fit(Y, max_iter=50)
    mean, var = m.decode(m.latent_)
    assert mean.shape == (30, 6) and var.shape == (30,)
    # normalisation undone: training postures are reproduced in Y units
    assert np.abs(mean - Y).max() < 0.05 * Y.std(0).min()
    m1, v1 = m.decode(m.latent_[3])
    assert m1.shape == (1, 6) and v1.shape == (1,)
    np.testing.assert_allclose(m1[0], mean[3], rtol=1e-12, atol=1e-12)
    far_mean, far_var = m.decode(np.full(2, 50.0))
    b = m.kernel_.bias   # far away k_* = b 1, so var = phi + b - b^2 1^T K^-1 1
    assert far_var[0] == pytest.approx(m.kernel_.variance + b - b * b * m._Kinv.sum(),
                                       rel=1e-9)
    np.testing.assert_allclose(far_mean[0], m.mean_ + b * m._alpha_y.sum(0), rtol=1e-9)
    assert far_var[0] > 10 * var.max()
    mu, v, _, _ = m.decode_with_grad(m.latent_[3])
    np.testing.assert_allclose(mu, mean[3], rtol=1e-12, atol=1e-12)
    assert v == pytest.approx(var[3], rel=1e-6, abs=1e-12)


def test_decode_with_grad_fd():
    Y, Z = _synthetic(N=25, D=5)
    m = GPLVM(2, init=Z).fit(Y, max_iter=20)
    z = np.array([0.3, -0.2])
    mean, var, dmean, dvar = m.decode_with_grad(z)
    num_mean = np.stack([_num_grad(lambda x: m.decode(x)[0][0, d], z) for d in range(5)])
    num_var = _num_grad(lambda x: m.decode(x)[1][0], z, h=1e-4)
    np.testing.assert_allclose(dmean, num_mean, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(dvar, num_var, rtol=1e-6, atol=1e-10)


@pytest.mark.parametrize('Y, match', [
    (np.ones(5), '2-D'),
    (np.array([[0.0, 1.0, np.nan]] * 5), 'finite'),
    (np.array([[0.0, 1.0, np.inf]] * 5), 'finite'),
    (np.random.default_rng(0).normal(size=(2, 4)), 'at least 3'),
    (np.random.default_rng(0).normal(size=(10, 2)), 'smaller than D'),
])
def test_input_checks(Y, match):
    with pytest.raises(ValueError, match=match):
        GPLVM(2, init='random').fit(Y)


def test_argument_checks():
    Y, Z = _synthetic(N=10, D=4)
    with pytest.raises(ValueError, match='init'):
        GPLVM(2, init='nope')
    with pytest.raises(ValueError, match='latent_dim'):
        GPLVM(0)
    with pytest.raises(ValueError, match='fixed'):
        GPLVM(2, fixed=('length',))
    with pytest.raises(ValueError, match='init array'):
        GPLVM(2, init=Z[:5]).fit(Y)
    with pytest.raises(ValueError, match='sequences'):
        GPLVM(2, init=Z).fit(Y, sequences=np.zeros(3, int))
    with pytest.raises(ValueError, match='max_iter'):
        GPLVM(2, init=Z).fit(Y, max_iter=-1)
    m = GPLVM(2, init=Z).fit(Y, max_iter=0)
    with pytest.raises(ValueError, match='Q = 2'):
        m.decode(np.zeros((3, 3)))
    with pytest.raises(ValueError, match='D = 4'):
        m.encode(np.zeros((3, 5)))
    with pytest.raises(ValueError, match='method'):
        m.encode(Y, method='magic')
    with pytest.raises(ValueError, match='back_constraints'):
        m.encode(Y, method='bc')
    with pytest.raises(RuntimeError, match='not fitted'):
        GPLVM(2).decode(np.zeros(2))


def test_duplicates_and_jitter_recovery():
    Y, Z = _synthetic(N=20, D=5)
    Y = np.vstack([Y, Y[:5]])
    Z = np.vstack([Z, Z[:5]])
    m = GPLVM(2, init=Z, kernel=KernelParams(noise=1e-9), fixed=('noise',)).fit(
        Y, max_iter=30)
    assert m.n_duplicates_ == 5
    assert np.all(np.isfinite(m.latent_)) and np.isfinite(m.log_likelihood())
    # a singular kernel is recovered from with jitter
    K = np.ones((6, 6))
    L, Kinv, logdet, jit = cholesky_inverse(K)
    assert jit > 0 and np.all(np.isfinite(Kinv))
    np.testing.assert_allclose(L @ L.T, K + jit * np.eye(6), atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        cholesky_inverse(-np.eye(3), max_tries=2)


def test_unwrap_option():
    t = np.linspace(0, 1, 40)
    angle = np.mod(2.5 + 2.0 * t + np.pi, 2 * np.pi) - np.pi   # jumps from pi to -pi
    Y = np.column_stack([angle, np.sin(3 * t), np.cos(2 * t), t])
    m = GPLVM(1, init=(t[:, None] - 0.5) * 3, unwrap=True).fit(Y, max_iter=50)
    mean, _ = m.decode(m.latent_)
    wrapped = np.mod(mean[:, 0] - angle + np.pi, 2 * np.pi) - np.pi
    assert np.abs(wrapped).max() < 0.05
    assert np.all(np.diff(mean[:, 0]) > -1.0)   # no jump in the decoded angle


def test_init_methods_and_best():
    Y, _ = _synthetic(N=30, D=6)
    m = GPLVM(2, init='pca', seed=1).fit(Y, max_iter=0)
    assert m.latent_.shape == (30, 2)
    np.testing.assert_allclose(m.latent_.std(0), 1.0, rtol=1e-6)
    b = GPLVM(2, init='best', best_inits=('pca', 'random'), seed=1).fit(Y, max_iter=30)
    assert set(b.init_scores_) == {'pca', 'random'}
    assert b.log_likelihood() == pytest.approx(max(b.init_scores_.values()))
    assert b.init_used_ in ('pca', 'random')


def test_save_load_round_trip(tmp_path):
    Y, Z = _synthetic(N=30, D=6)
    m = GPLVM(2, init=Z, seed=0, inv_lengthscale_prior=(0.0, 1.0)).fit(Y, max_iter=40)
    Ynew = Y[:7] + 0.01
    enc = {meth: m.encode(Ynew, meth) for meth in ('gp', 'ml', 'll', 'gp+ml')}
    path = tmp_path / 'model.npz'
    m.save(path)
    m2 = GPLVM.load(path)
    m3 = load_model(path)
    Zq = np.random.default_rng(0).normal(size=(9, 2))
    for other in (m2, m3):
        np.testing.assert_array_equal(other.decode(Zq)[0], m.decode(Zq)[0])
        np.testing.assert_array_equal(other.decode(Zq)[1], m.decode(Zq)[1])
        for meth, Zm in enc.items():
            np.testing.assert_array_equal(other.encode(Ynew, meth), Zm)
        assert other.log_likelihood() == m.log_likelihood()
        assert other.kernel_ == m.kernel_
        assert other.n_iter_ == m.n_iter_
    # loading a foreign / truncated file fails clearly
    data = path.read_bytes()
    (tmp_path / 'trunc.npz').write_bytes(data[:len(data) // 2])
    with pytest.raises(ModelFileError):
        GPLVM.load(tmp_path / 'trunc.npz')
    (tmp_path / 'foreign.npz').write_bytes(b'hello world')
    with pytest.raises(ModelFileError):
        load_model(tmp_path / 'foreign.npz')


@pytest.mark.parametrize('options', [{'template_prior': True}, {'back_constraints': True},
                                     {'dynamics': 'gpdm'}])
def test_variant_options_build_protocol_objects(options, tmp_path):
    t = np.tile(np.linspace(0, 1, 10), 3)
    seq = np.repeat(np.arange(3), 10)
    Y = np.column_stack([np.sin(3 * t) + 0.1 * seq, np.cos(2 * t), t * seq, t ** 2])
    m = GPLVM(2, init='random', seed=0, **options).fit(Y, sequences=seq, max_iter=0)
    assert len(m._priors) == (1 if 'back_constraints' in options else 2)
    _check_objective_grad(m, rtol=1e-4)
    m.fit(Y, sequences=seq, max_iter=15)
    assert m.log_likelihood() > GPLVM(2, init='random', seed=0, **options).fit(
        Y, sequences=seq, max_iter=0).log_likelihood()
    m.save(tmp_path / 'v.npz')
    m2 = GPLVM.load(tmp_path / 'v.npz')
    Zq = m.latent_ + 0.01   # (decode(m.latent_) itself may take numpy's A @ A.T path)
    np.testing.assert_array_equal(m2.decode(Zq)[0], m.decode(Zq)[0])
    if 'back_constraints' in options:
        np.testing.assert_allclose(m.encode(Y, 'bc'), m.latent_, atol=1e-10)
        np.testing.assert_array_equal(m2.encode(Y, 'bc'), m.encode(Y, 'bc'))


@pytest.mark.parametrize('N', [20, 150, 301])
def test_spd_inverse_blocked(N):
    from latent_control.gplvm import spd_inverse
    rng = np.random.default_rng(N)
    Z = rng.standard_normal((N, 2))
    K = kernel_matrix(Z, KernelParams(1.0, 0.7, 0.1, 1e-3))
    K0 = K.copy()
    for blocked in (False, True):
        Kinv, logdet, jit = spd_inverse(K, blocked=blocked)
        np.testing.assert_array_equal(K, K0)   # input untouched
        assert jit == 0.0
        np.testing.assert_allclose(Kinv @ K, np.eye(N), atol=1e-8)
        assert logdet == pytest.approx(np.linalg.slogdet(K)[1], rel=1e-10, abs=1e-8)
        # a singular matrix falls back to the jittered Cholesky
        Kinv, logdet, jit = spd_inverse(np.ones((N, N)), blocked=blocked)
        assert jit > 0 and np.all(np.isfinite(Kinv))


def test_batched_variance_matches_dense_formula():
    Y, Z = _synthetic(N=40, D=5)
    m = GPLVM(2, init=Z).fit(Y, max_iter=10)
    Zq = np.random.default_rng(5).normal(size=(50, 2))
    _, var = m.decode(Zq)
    p = m.kernel_
    from latent_control.kernels import cross_kernel
    ks = cross_kernel(Zq, m.latent_, p)
    dense = p.variance + p.bias - np.einsum('ij,ij->i', ks @ np.linalg.inv(
        kernel_matrix(m.latent_, p)), ks)
    np.testing.assert_allclose(var, np.maximum(dense, 0), rtol=1e-6, atol=1e-9)
    assert m._Lk is not None


def test_profile_likelihood_value_and_gradient():
    from latent_control.gplvm import gp_profile_neg_log_likelihood
    Y, Z = _synthetic(N=15, D=5)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    unit = KernelParams(1.0, 0.8, 0.15, 0.02)
    nll, dZ, dlog, info = gp_profile_neg_log_likelihood(Z, unit, Yn)
    phi = info['scale']
    at_phi = KernelParams(phi, 0.8, 0.15 * phi, 0.02 * phi)
    assert nll == pytest.approx(gp_neg_log_likelihood(Z, at_phi, Yn)[0], rel=1e-12)
    for f in (0.7, 1.3):   # phi* maximises over the scale
        other = KernelParams(f * phi, 0.8, 0.15 * f * phi, 0.02 * f * phi)
        assert gp_neg_log_likelihood(Z, other, Yn)[0] > nll
    num_z = _num_grad(lambda v: gp_profile_neg_log_likelihood(
        v.reshape(Z.shape), unit, Yn)[0], Z.ravel())
    np.testing.assert_allclose(dZ.ravel(), num_z, rtol=1e-5, atol=1e-6)
    t = unit.to_log()
    num_t = _num_grad(lambda v: gp_profile_neg_log_likelihood(
        Z, KernelParams.from_log(v), Yn)[0], t)
    num_t[0] = 0.0
    np.testing.assert_allclose(dlog, num_t, rtol=1e-5, atol=1e-6)


def test_profile_fit_consistent_and_not_worse():
    Y, Z = _synthetic(N=40, D=10, seed=3)
    a = GPLVM(2, init=Z + 0.3, profile_variance=True).fit(Y, max_iter=150)
    b = GPLVM(2, init=Z + 0.3, profile_variance=False).fit(Y, max_iter=150)
    # the reported likelihood is the ordinary one at the fitted hyperparameters
    Yn = (Y - Y.mean(0)) / Y.std(0)
    nll = gp_neg_log_likelihood(a.latent_, a.kernel_, Yn)[0]
    assert a.log_likelihood(include_priors=False) == pytest.approx(-nll, rel=1e-10)
    start = GPLVM(2, init=Z + 0.3).fit(Y, max_iter=0).log_likelihood()
    assert a.log_likelihood() > start + 10 and b.log_likelihood() > start + 10
    fixed = GPLVM(2, init=Z, fixed=('noise',)).fit(Y, max_iter=5)
    assert fixed.kernel_.noise == pytest.approx(0.01, rel=1e-12)


def test_lbfgsb_driver_matches_scipy_minimize():
    # the direct L-BFGS-B loop makes exactly the iterates of scipy.optimize.minimize
    from latent_control import gplvm
    from scipy.optimize import minimize
    Y, Z = _synthetic(N=20, D=5, seed=4)
    m = GPLVM(2, init=Z + 0.2).fit(Y, max_iter=0)
    x0 = _x(m)
    x, nit, nfev, msg, ok = gplvm.lbfgsb(m._fun, x0, maxiter=40, maxfun=30, ftol=1e-9,
                                         gtol=1e-6)
    ref = minimize(m._fun, x0, jac=True, method='L-BFGS-B',
                   options={'maxiter': 40, 'maxfun': 30, 'ftol': 1e-9, 'gtol': 1e-6})
    np.testing.assert_array_equal(x, ref.x)
    assert (nit, nfev, ok) == (ref.nit, ref.nfev, ref.success)
    assert 'EVALUATIONS' in msg


def test_fit_objective_matches_kinv_formula():
    # the in-place SYRK/SYMM gradient equals the textbook G = (D K^-1 - a a^T) / 2 chain
    from latent_control.kernels import kernel_grads
    Y, Z = _synthetic(N=25, D=7, seed=5)
    p = KernelParams(1.3, 0.7, 0.2, 0.03)
    Yn = (Y - Y.mean(0)) / Y.std(0)
    nll, dZ, dlog, info = gp_neg_log_likelihood(Z, p, Yn)
    Kinv = np.linalg.inv(kernel_matrix(Z, p))
    a = Kinv @ Yn
    dZ2, dlog2 = kernel_grads(Z, p, 0.5 * (Yn.shape[1] * Kinv - a @ a.T))
    np.testing.assert_allclose(info['Kinv'], Kinv, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(dZ, dZ2, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(dlog, dlog2, rtol=1e-8, atol=1e-10)


class _ProjectingPrior:
    """Latent prior with a mode map: every point moved to its sequence's mean."""

    def __init__(self, sequences):
        self.sequences = np.asarray(sequences)
        self.calls = 0

    def value_and_grad(self, Z):
        return 0.0, np.zeros_like(Z)

    def project(self, Z):
        self.calls += 1
        out = np.array(Z, dtype=float)
        for s in np.unique(self.sequences):
            out[self.sequences == s] = Z[self.sequences == s].mean(axis=0) + 0.01 * np.arange(
                np.sum(self.sequences == s))[:, None]
        return out


def test_prior_project_applied_to_computed_init_not_to_user_array():
    Y, _ = _synthetic(N=12, D=4, seed=6)
    seq = np.repeat([0, 1, 2], 4)
    prior = _ProjectingPrior(seq)
    raw = GPLVM(2, init='random', seed=1, latent_prior=False).fit(Y, max_iter=0)
    m = GPLVM(2, init='random', seed=1, latent_prior=False, latent_priors=[prior]).fit(
        Y, seq, max_iter=0)
    assert prior.calls == 1
    np.testing.assert_allclose(m.latent_, prior.project(raw.latent_), atol=1e-12)
    warm = GPLVM(2, init=raw.latent_, latent_prior=False, latent_priors=[prior]).fit(
        Y, seq, max_iter=0)
    assert prior.calls == 2          # the warm start is kept as given
    np.testing.assert_array_equal(warm.latent_, raw.latent_)


def test_template_prior_projection_gives_translated_copies_at_start():
    from latent_control.template_prior import TemplatePrior
    t = np.linspace(0.0, 1.0, 8)
    Y = np.concatenate([np.column_stack([np.sin(3 * t + s), np.cos(2 * t - s), t * s,
                                         t ** 2 + s]) for s in (0.0, 0.5, 1.0)])
    seq = np.repeat([0, 1, 2], 8)
    m = GPLVM(2, init='random', seed=2, template_prior={'sigma2': 1e-3}).fit(Y, seq,
                                                                             max_iter=0)
    prior = TemplatePrior(seq, 2, sigma2=1e-3)
    assert np.max(prior.deviation(m.latent_)) < 1e-9     # exact translated copies
    fitted = GPLVM(2, init='random', seed=2, template_prior={'sigma2': 1e-3}).fit(
        Y, seq, max_iter=30)
    assert fitted.log_likelihood() > m.log_likelihood()


def test_hyper_scale_is_a_reparametrisation():
    # the objective is the same function of (Z, hyperparameters) for any hyper_scale
    Y, Z = _synthetic(N=15, D=5, seed=7)
    a = GPLVM(2, init=Z, hyper_scale=1.0).fit(Y, max_iter=0)
    b = GPLVM(2, init=Z, hyper_scale=4.0).fit(Y, max_iter=0)
    xa, xb = _x(a), _x(b)
    n = Z.size
    np.testing.assert_allclose(xb[n:] * 4.0, xa[n:], rtol=1e-12)
    fa, ga = a._fun(xa)
    fb, gb = b._fun(xb)
    assert fb == pytest.approx(fa, rel=1e-12)
    np.testing.assert_allclose(gb[n:], 4.0 * ga[n:], rtol=1e-10)
    _check_objective_grad(b)
    with pytest.raises(ValueError, match='hyper_scale'):
        GPLVM(2, hyper_scale=0.0)


def test_decode_variance_paths_match_closed_form():
    """One point, small batches (per-row trmv) and large batches (trmm) agree with eq. 2.2."""
    rng = np.random.default_rng(4)
    Z = rng.standard_normal((50, 2))
    Y = np.linalg.cholesky(kernel_matrix(Z, KernelParams(1.0, 1.0, 1e-6, 1e-4))) \
        @ rng.standard_normal((50, 5))
    model = GPLVM(2, init=Z, seed=0).fit(Y, max_iter=20)
    p = model.kernel_
    Zs = rng.standard_normal((30, 2))
    Zt = model.latent_
    ks = kernel_matrix(np.vstack([Zs, Zt]), p)[:30, 30:]
    K = kernel_matrix(Zt, p)
    expected = p.variance + p.bias - np.einsum('ij,ji->i', ks, np.linalg.solve(K, ks.T))
    for M in (1, 3, 8, 9, 30):
        np.testing.assert_allclose(model.decode(Zs[:M])[1], expected[:M], rtol=1e-8,
                                   atol=1e-10)
    np.testing.assert_allclose(model.decode(Zs[0])[1], model.decode_with_grad(Zs[0])[1],
                               rtol=1e-9, atol=1e-12)


def test_ml_retry_threshold_relative_to_noise():
    rng = np.random.default_rng(5)
    t = np.linspace(-1.5, 1.5, 40)
    Z = np.column_stack([t, np.sin(2 * t)])
    F = np.linalg.cholesky(kernel_matrix(Z, KernelParams(1.0, 1.0, 1e-6, 1e-6))) \
        @ rng.standard_normal((40, 6))
    Y = F + 0.02 * rng.standard_normal(F.shape)
    noisy = F[::4] + 0.02 * rng.standard_normal((10, 6))
    out = {}
    for rn in (0.0, 4.0):
        model = GPLVM(2, init=Z, seed=0, encoder_options={'ml': {'retry_noise': rn}}).fit(
            Y, max_iter=50)
        enc = model.encoder('ml')
        assert enc.retry_threshold_ == pytest.approx(1e-8 + rn * model.kernel_.noise)
        out[rn] = model.encode(noisy, 'ml')
        # noisy postures rest at about the noise variance, below the relative threshold
        if rn:
            assert np.median(enc.last_residual_) < enc.retry_threshold_
    np.testing.assert_allclose(out[4.0], out[0.0], atol=1e-3)


def test_sparse_option_builds_the_sparse_model(tmp_path):
    from latent_control.sparse_gplvm import SparseGPLVM
    Y, _ = _synthetic(N=60, D=5)
    model = GPLVM(2, sparse={'n_inducing': 12}, seed=0)
    assert type(model) is SparseGPLVM and model.n_inducing == 12
    assert type(GPLVM(2, sparse=False)) is GPLVM
    assert type(GPLVM(2, sparse=True)).__name__ == 'SparseGPLVM'
    model.fit(Y, max_iter=30)
    mean, var = model.decode(model.latent_[:4])
    assert mean.shape == (4, 5) and var.shape == (4,) and np.all(var > 0)
    assert model.encode(Y[:3], method='gp').shape == (3, 2)
    path = tmp_path / 'sparse.npz'
    model.save(path)
    loaded = load_model(path)
    assert type(loaded) is SparseGPLVM
    np.testing.assert_array_equal(loaded.decode(model.latent_[:4])[0], mean)
    with pytest.raises(ValueError, match='sparse must be'):
        GPLVM(2, sparse='yes')
    with pytest.raises(ValueError, match='both in sparse='):
        GPLVM(2, sparse={'n_inducing': 5}, n_inducing=6)
