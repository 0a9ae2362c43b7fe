"""
Out-of-sample encoders: data space -> latent space (thesis ch. 5.3.1).

All encoders work on *normalised* postures (the GPLVM normalises before it calls
them) and return latent points (M, Q). :meth:`latent_control.gplvm.GPLVM.encode`
builds them lazily and caches them; ``GPLVM.save`` stores their state.

``GPEncoder`` (method ``'gp'``, 5.3.1.2)
    GP regression from normalised Y (N, D) to Z (N, Q): one SE + bias + white kernel
    shared by the Q outputs, hyperparameters fitted by maximum marginal likelihood
    (:func:`latent_control.gplvm.gp_neg_log_likelihood`, L-BFGS-B).
    ``encode`` is ``k(y, Y) K^-1 Z``: continuous, decays to the latent mean away from
    the data.
``MLEncoder`` (method ``'ml'``, 5.3.1.4)
    Minimises eq. 5.4, ``|y* - mu(z*)|^2 / (2 sigma^2(z*))``, over z* starting at the
    latent point of the nearest training posture (``scipy.spatial.cKDTree``), with
    the predictive-variance term left out of the gradient as the thesis prescribes.
    With sigma^2 frozen the step is a weighted least-squares step, so we run batched
    Levenberg-Marquardt on the residual ``y* - mu(z*)`` for all points at once
    (independent Q x Q systems). ``n_starts`` > 1 also starts from the next-nearest
    training postures and keeps the smallest residual. Points left with a residual
    above ``retry_tol`` are retried from further neighbours and the ``gp`` estimate,
    then from a latent grid (these local optima occur where the latent manifold
    folds back near another training posture). After ``encode`` the
    attribute ``last_residual_`` (M,) holds ``|y* - mu(z*)|^2 / D`` and
    ``last_objective_`` (M,) the eq. 5.4 value.
``LLEncoder`` (method ``'ll'``, 5.3.1.1)
    LLE-style reconstruction weights of the k = 8 nearest training postures
    (sum-to-one, regularised local Gram matrix), applied to their latent points.
``make_bootstrap_encoder`` (method ``'gp+ml'``, 5.3.4)
    A ``GPEncoder`` trained on the data plus random latent samples near the data
    that ``ml`` reconstructs well (300 by default) and, optionally, noisy training
    postures with their ``ml`` latent points.
``BackConstraintEncoder`` (method ``'bc'``, 5.3.1.3)
    Delegates to the back-constraint object of a BC-GPLVM.

``make_encoder(method, model, rng=None, **options)`` and
``encoder_from_state(method, model, header, arrays)`` are the factory functions the
GPLVM uses; every encoder has ``encode(Yn) -> (M, Q)`` and ``state() -> (header,
arrays)``.
"""

from latent_control.batch_shape import as_batch
from latent_control.gplvm import cholesky_inverse, gp_neg_log_likelihood
from latent_control.kernels import kernel_matrix, KernelParams, se_rows, sq_dist
import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

__all__ = ['GPEncoder', 'MLEncoder', 'LLEncoder', 'BackConstraintEncoder',
           'make_bootstrap_encoder', 'make_encoder', 'encoder_from_state']


def _as_batch(Y, D, name='Yn'):
    # Normalised postures, one or a batch: the shared shape check with data-space names.
    return as_batch(Y, D, name=name, dim_name='D')


class GPEncoder:
    """
    GP regression encoder ``z(y) = k(y, X) K^-1 Z`` (method ``'gp'``).

    Parameters
    ----------
    X : array (N, D)
        Normalised training postures.
    Z : array (N, Q)
        Their latent points.
    kernel : KernelParams, optional
        Initial (or, with ``fit_hyperparameters=False``, final) hyperparameters.
        Default: variance = mean latent variance, lengthscale = median pairwise
        distance of X, bias 0.1, noise 1e-3 * variance.
    fit_hyperparameters : bool
        Maximise the marginal likelihood over the log-hyperparameters (default True).
    max_iter : int
        L-BFGS-B iterations for the hyperparameters.
    max_noise : float
        Upper bound of the noise variance relative to the mean latent variance
        (default 1e-4). The marginal likelihood over the Z targets otherwise
        explains a rough y -> z map as noise (bimanual_arms: noise 5e-4, training
        postures encoded up to 0.21 off; lwr_position TmP from a random start: noise
        0.08, up to 2.1 off on a latent spread of 1.9). The lengthscale is bounded
        below by the median nearest-neighbour distance of X (shorter ones map
        everything between the training postures to the bias, i.e. a constant) and
        above by 10 times its initial value. With these bounds the maximum
        training-posture error is 0.09 and 0.04 there.
    fit_points : int
        The hyperparameters are fitted on at most this many evenly spaced training
        postures (default 400; the regression itself uses all of them). The fit is
        O(N^3) per iteration: lwr_position (N = 720) took 10.7 s on all postures, 1.0 s
        on 400.

    """

    def __init__(self, X, Z, *, kernel=None, fit_hyperparameters=True, max_iter=200,
                 max_noise=1e-4, fit_points=400, _alpha=None):
        self.max_noise = float(max_noise)
        self.fit_points = int(fit_points)
        if self.fit_points < 3:
            raise ValueError(f'fit_points must be >= 3, got {fit_points!r}')
        self.X = np.asarray(X, dtype=float)
        self.Z = np.asarray(Z, dtype=float)
        if self.X.ndim != 2 or self.Z.ndim != 2 or len(self.X) != len(self.Z):
            raise ValueError(f'X (N, D) and Z (N, Q) need matching N, got {self.X.shape} and '
                             f'{self.Z.shape}')
        if kernel is None:
            var = max(float(np.mean(np.var(self.Z, axis=0))), 1e-6)
            d = np.sqrt(sq_dist(self.X))
            ell = float(np.median(d[np.triu_indices(len(d), 1)])) if len(d) > 1 else 1.0
            kernel = KernelParams(var, max(ell, 1e-3), 0.1, 1e-3 * var)
        self.kernel = kernel
        if _alpha is not None:
            self.alpha = np.asarray(_alpha, dtype=float)
        else:
            if fit_hyperparameters:
                self.kernel = self._fit(kernel, max_iter)
            K = kernel_matrix(self.X, self.kernel)
            _, Kinv, _, _ = cholesky_inverse(K)
            self.alpha = Kinv @ self.Z
        self._prepare()

    def _fit(self, kernel, max_iter):
        """Maximise the marginal likelihood from a few lengthscales; keep the best."""
        X, Z = self.X, self.Z
        N = len(X)
        sub = np.unique(np.linspace(0, N - 1, min(N, self.fit_points)).round().astype(int))
        Xf, Zf = X[sub], Z[sub]

        def fun(theta):
            try:
                nll, _, dlog, _ = gp_neg_log_likelihood(Xf, KernelParams.from_log(theta), Zf)
            except np.linalg.LinAlgError:
                return 1e300, np.zeros(4)
            # a nearly singular kernel far out in a line search: reject the point
            if not (np.isfinite(nll) and np.all(np.isfinite(dlog))):
                return 1e300, np.zeros(4)
            return nll, dlog

        t0 = kernel.to_log()
        zvar = max(float(np.mean(np.var(Z, axis=0))), 1e-12)
        d2 = sq_dist(X)
        d2.flat[::len(X) + 1] = np.inf
        nn = float(np.sqrt(np.median(np.min(d2, axis=1)))) if len(X) > 1 else 1.0
        lo_l = np.log(max(min(nn, np.exp(t0[1])), 1e-6))
        bounds = [(-15, 15), (lo_l, max(t0[1] + np.log(10.0), lo_l + 1.0)), (-25, 10),
                  (np.log(1e-10 * zvar), np.log(self.max_noise * zvar))]
        t0 = np.clip(t0, [b[0] for b in bounds], [b[1] for b in bounds])
        best_x, best_f = t0, fun(t0)[0]
        for shift in (0.0, np.log(0.5), np.log(2.0)):
            start = t0.copy()
            start[1] += shift
            res = minimize(fun, start, jac=True, method='L-BFGS-B', bounds=bounds,
                           options={'maxiter': int(max_iter)})
            if np.isfinite(res.fun) and res.fun < best_f:
                best_x, best_f = res.x, res.fun
        self.nll_ = float(best_f)
        return KernelParams.from_log(best_x)

    def _prepare(self):
        p = self.kernel
        self._Xsq = np.einsum('ij,ij->i', self.X, self.X)
        self._c = -0.5 / p.lengthscale ** 2
        self._alpha_v = self.alpha * p.variance
        self._bias_term = p.bias * self.alpha.sum(axis=0)
        self._Xt = np.ascontiguousarray(self.X.T)

    def encode(self, Yn):
        """
        Encode normalised postures.

        Parameters
        ----------
        Yn : array (D,) or (M, D)
            Postures in normalised data units (rows).

        Returns
        -------
        Z : array (M, Q)

        """
        Yn = _as_batch(Yn, self.X.shape[1])
        out = se_rows(Yn, self._Xt, self._Xsq, self._c) @ self._alpha_v
        out += self._bias_term
        return out

    def state(self):
        """Return (JSON header, arrays) that ``from_state`` restores exactly."""
        return ({'type': 'GPEncoder', 'kernel': self.kernel.as_dict()},
                {'X': self.X, 'Z': self.Z, 'alpha': self.alpha})

    @classmethod
    def from_state(cls, header, arrays):
        """Rebuild from ``state()`` output without refitting."""
        return cls(arrays['X'], arrays['Z'], kernel=KernelParams(**header['kernel']),
                   _alpha=arrays['alpha'])


class MLEncoder:
    """
    Maximum-likelihood encoder (method ``'ml'``), batched Levenberg-Marquardt.

    Parameters
    ----------
    Z : array (N, Q)
        Training latent points.
    Yn : array (N, D)
        Normalised training postures.
    alpha : array (N, D)
        ``K^-1 Yn`` of the GPLVM.
    Kinv : array (N, N)
        ``K^-1`` of the GPLVM (for the reported eq. 5.4 objective).
    kernel : KernelParams
        GPLVM hyperparameters.
    max_iter : int
        Maximum LM iterations (default 60).
    tol : float
        Stop a point when its step is below ``tol * (1 + |z|)`` or its residual
        decrease is below ``tol`` relative (default 1e-10).
    n_starts : int
        Number of nearest training postures used as starting points (default 1, the
        thesis method).
    retry_starts : int
        Points whose final residual ``|y* - mu(z*)|^2 / D`` exceeds ``retry_tol`` are
        solved again from this many further nearest training postures and the best
        solution is kept (default 8; 0 disables). This removes the local optima that
        the single nearest-neighbour start runs into, at extra cost only for those
        points (and for postures off the latent manifold).
    retry_tol : float
        Absolute part of the residual threshold (normalised units squared, default
        1e-8).
    retry_noise : float
        Relative part: the threshold is ``retry_tol + retry_noise * noise`` with the
        model's white-noise variance (normalised units; default 0). A noisy posture
        keeps a residual of about the noise variance at its optimum, so with a
        purely absolute threshold every noisy posture is retried; the retries are
        therefore cheap (``grid_refine``). Measured (lwr_position, N = 720, fitted
        and tested with 0.01 joint-std noise; per posture in a batch of 40 / one
        posture): all 64 grid starts 5.2 / 7.9 ms; ``grid_refine = 4`` 0.53 / 2.5 ms;
        with ``retry_noise = 4`` as well 0.08 / 0.6 ms, the same latent points. But
        decoded postures can sit in local optima whose residual is below the noise
        (bimanual_arms, noise 1.3e-7: residuals 1.5e-8 - 3.8e-8): with
        ``retry_noise = 4`` 0.6 % of 500 decoded samples near the data kept a
        latent nMSE up to 0.017, with 0 none above 1e-22. Hence the default 0;
        set it for noisy inputs when speed matters more than exact preimages.
    grid_starts : int
        Points still above the threshold after the retry are solved once more from a
        regular grid over the latent box of the data with about ``grid_starts``
        points (default 64, i.e. 8 x 8 in 2-D; 0 disables), started from the
        ``grid_refine`` grid points whose predicted postures lie nearest. Decoded latent samples
        then find their exact preimage even where the latent manifold folds back
        near another training posture.
    grid_refine : int
        Number of grid points refined per point (default 4): those whose predicted
        postures lie nearest to the posture (one cached decode of the grid).
        ``grid_starts`` refines all of them (the behaviour before; models saved
        then load that way); 4 gave the same accuracy on the bimanual_arms test.
    start_encoder : object, optional
        An encoder (e.g. the model's ``GPEncoder``) whose estimate joins the retry
        starts; the GPLVM passes its ``gp`` encoder.

    """

    def __init__(self, Z, Yn, alpha, Kinv, kernel, *, max_iter=60, tol=1e-10, n_starts=1,
                 retry_starts=8, retry_tol=1e-8, retry_noise=0.0, grid_starts=64,
                 grid_refine=4, start_encoder=None):
        self.grid_refine = max(1, int(grid_refine))
        self.Z = np.asarray(Z, dtype=float)
        self.Yn = np.asarray(Yn, dtype=float)
        self.alpha = np.asarray(alpha, dtype=float)
        self.Kinv = np.asarray(Kinv, dtype=float)
        self.kernel = kernel
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.n_starts = int(n_starts)
        if self.n_starts < 1:
            raise ValueError(f'n_starts must be >= 1, got {n_starts}')
        self.retry_starts = int(retry_starts)
        self.retry_tol = float(retry_tol)
        self.retry_noise = float(retry_noise)
        #: residual per output above which a point is solved again (normalised units^2)
        self.retry_threshold_ = self.retry_tol + self.retry_noise * float(kernel.noise)
        self.start_encoder = start_encoder
        self.grid_starts = int(grid_starts)
        Qd = self.Z.shape[1]
        if self.grid_starts > 0:
            n = max(2, int(round(self.grid_starts ** (1.0 / Qd))))
            axes = [np.linspace(lo, hi, n) for lo, hi in zip(self.Z.min(0), self.Z.max(0))]
            self._grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, Qd)
        else:
            self._grid = np.zeros((0, Qd))
        N, Q = self.Z.shape
        D = self.Yn.shape[1]
        self._tree = cKDTree(self.Yn)
        self._Zsq = np.einsum('ij,ij->i', self.Z, self.Z)
        self._il2 = 1.0 / kernel.lengthscale ** 2
        # kse @ [alpha | alpha_d * Z_q] gives mu and the Jacobian's second term at once.
        AZ = (self.alpha[:, :, None] * self.Z[:, None, :]).reshape(N, D * Q)
        self._W = np.ascontiguousarray(np.hstack([self.alpha, AZ]) * kernel.variance)
        self._mu_bias = kernel.bias * self.alpha.sum(axis=0)
        self._Zt = np.ascontiguousarray(self.Z.T)
        self.last_residual_ = None
        self.last_objective_ = None

    def _kse_unit(self, Zc):
        """Unit-variance SE kernel (M, N) between Zc (M, Q) and the training points."""
        return se_rows(Zc, self._Zt, self._Zsq, -0.5 * self._il2)

    def _mean_jac(self, Zc):
        """Normalised predictive mean (M, D) and its Jacobian (M, D, Q) at Zc (M, Q)."""
        M, Q = Zc.shape
        D = self.Yn.shape[1]
        P = self._kse_unit(Zc) @ self._W
        ka = P[:, :D]
        mu = ka + self._mu_bias
        J = P[:, D:].reshape(M, D, Q)
        J -= ka[:, :, None] * Zc[:, None, :]
        J *= self._il2
        return mu, J

    def _mean(self, Zc):
        """Normalised predictive mean (M, D) at Zc (M, Q)."""
        return self._kse_unit(Zc) @ self._W[:, :self.Yn.shape[1]] + self._mu_bias

    def _solve(self, Yn, Zc):
        """Run batched LM from Zc (M, Q); return the final points and residuals."""
        Zc = Zc.copy()
        M, Q = Zc.shape
        lam = np.full(M, 1e-3)
        mu, J = self._mean_jac(Zc)
        r = Yn - mu
        cost = np.einsum('ij,ij->i', r, r)
        active = np.arange(M)
        eye = np.eye(Q)
        for _ in range(self.max_iter):
            if active.size == 0:
                break
            Ja = J[active] if active.size < M else J
            ra = r[active]
            g = np.einsum('mdq,md->mq', Ja, ra)
            H = np.einsum('mdq,mdp->mqp', Ja, Ja)
            dH = np.einsum('mqq->mq', H)
            A = H + (lam[active][:, None] * (dH + 1e-12))[:, :, None] * eye
            step = np.linalg.solve(A, g[:, :, None])[:, :, 0]
            Znew = Zc[active] + step
            mu_new, J_new = self._mean_jac(Znew)
            r_new = Yn[active] - mu_new
            c_new = np.einsum('ij,ij->i', r_new, r_new)
            ok = c_new <= cost[active]
            acc = active[ok]
            old_cost = cost[acc]
            Zc[acc] = Znew[ok]
            J[acc] = J_new[ok]
            r[acc] = r_new[ok]
            cost[acc] = c_new[ok]
            lam[acc] = np.maximum(lam[acc] * 0.3, 1e-12)
            rej = active[~ok]
            lam[rej] = lam[rej] * 10.0
            small = np.sum(step * step, axis=1) <= (self.tol ** 2) * (
                1.0 + np.sum(Zc[active] ** 2, axis=1))
            done = small | (lam[active] > 1e12)
            done[ok] |= (old_cost - c_new[ok]) <= self.tol * np.maximum(old_cost, 1e-300)
            active = active[~done]
        return Zc, cost

    def _grid_starts(self, Yn):
        """Return the ``grid_refine`` grid points (M, k, Q) decoding nearest to Yn (M, D)."""
        cached = getattr(self, '_grid_cache', None)
        if cached is None or cached[0] is not self._grid:
            mu = self._mean(self._grid)
            cached = (self._grid, np.ascontiguousarray(mu.T), np.einsum('ij,ij->i', mu, mu))
            self._grid_cache = cached
        grid, mut, musq = cached
        k = min(self.grid_refine, len(grid))
        d2 = musq - 2.0 * (Yn @ mut)                    # |y - mu_g|^2 up to |y|^2
        best = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < len(grid) else \
            np.broadcast_to(np.arange(len(grid)), d2.shape)
        return grid[best]

    def _best_of(self, Yn, starts):
        """Solve from every start (M, k, Q); return the best point and residual per row."""
        M, k, Q = starts.shape
        Zs, cost = self._solve(np.repeat(Yn, k, axis=0) if k > 1 else Yn,
                               starts.reshape(M * k, Q))
        cost = cost.reshape(M, k)
        best = np.argmin(cost, axis=1)
        rows = np.arange(M)
        return Zs.reshape(M, k, Q)[rows, best], cost[rows, best]

    def encode(self, Yn, z0=None):
        """
        Encode normalised postures by predictive-likelihood maximisation.

        Parameters
        ----------
        Yn : array (D,) or (M, D)
            Postures in normalised data units (rows).
        z0 : array (M, Q), optional
            Starting points (default: latent points of the nearest training postures).

        Returns
        -------
        Z : array (M, Q)

        """
        Yn = _as_batch(Yn, self.Yn.shape[1])
        M = len(Yn)
        Q = self.Z.shape[1]
        D = self.Yn.shape[1]
        n_train = len(self.Z)
        k = min(self.n_starts, n_train)
        if z0 is not None:
            starts = np.asarray(z0, dtype=float).reshape(M, 1, Q)
            k = 1
            idx = None
        else:
            kq = min(k + self.retry_starts, n_train)
            _, idx = self._tree.query(Yn, k=kq)
            idx = np.asarray(idx).reshape(M, kq)
            starts = self.Z[idx[:, :k]]
        Zout, res = self._best_of(Yn, starts)
        if self.retry_starts > 0 and idx is not None and idx.shape[1] > k:
            redo = np.flatnonzero(res / D > self.retry_threshold_)
            if redo.size:
                more = self.Z[idx[redo, k:]]
                if self.start_encoder is not None:
                    zg = np.asarray(self.start_encoder.encode(Yn[redo]), dtype=float)
                    more = np.concatenate([zg[:, None, :], more], axis=1)
                Zr, rr = self._best_of(Yn[redo], more)
                better = rr < res[redo]
                Zout[redo[better]] = Zr[better]
                res[redo[better]] = rr[better]
        if len(self._grid) and z0 is None:
            redo = np.flatnonzero(res / D > self.retry_threshold_)
            if redo.size:
                Zr, rr = self._best_of(Yn[redo], self._grid_starts(Yn[redo]))
                better = rr < res[redo]
                Zout[redo[better]] = Zr[better]
                res[redo[better]] = rr[better]
        self.last_residual_ = res / D
        ks = np.exp(-0.5 * self._il2 * sq_dist(Zout, self.Z)) * self.kernel.variance \
            + self.kernel.bias
        var = self.kernel.variance + self.kernel.bias - np.einsum('ij,ij->i', ks @ self.Kinv,
                                                                  ks)
        self.last_objective_ = res / (2.0 * np.maximum(var, 1e-300))
        return Zout

    def state(self):
        """Return (header, arrays); the encoder is rebuilt from the model on load."""
        return ({'type': 'MLEncoder', 'max_iter': self.max_iter, 'tol': self.tol,
                 'n_starts': self.n_starts, 'retry_starts': self.retry_starts,
                 'retry_tol': self.retry_tol, 'retry_noise': self.retry_noise,
                 'grid_starts': self.grid_starts, 'grid_refine': self.grid_refine,
                 'gp_start': self.start_encoder is not None}, {})


class LLEncoder:
    """
    Locally linear encoder (method ``'ll'``): LLE weights of the k nearest postures.

    Parameters
    ----------
    X : array (N, D)
        Normalised training postures.
    Z : array (N, Q)
    k : int
        Number of neighbours (default 8, thesis footnote 3 of ch. 5).
    reg : float
        Regulariser of the local Gram matrix, relative to its trace (default 1e-3).

    """

    def __init__(self, X, Z, *, k=8, reg=1e-3):
        self.X = np.asarray(X, dtype=float)
        self.Z = np.asarray(Z, dtype=float)
        self.k = int(min(k, len(self.X)))
        if self.k < 1:
            raise ValueError(f'k must be >= 1, got {k}')
        self.reg = float(reg)
        self._tree = cKDTree(self.X)

    def encode(self, Yn):
        """Encode normalised postures (D,) or (M, D) -> (M, Q)."""
        Yn = _as_batch(Yn, self.X.shape[1])
        _, idx = self._tree.query(Yn, k=self.k)
        idx = np.asarray(idx).reshape(len(Yn), self.k)
        diff = self.X[idx] - Yn[:, None, :]
        C = np.einsum('mkd,mjd->mkj', diff, diff)
        tr = np.einsum('mkk->m', C)
        C += (self.reg * tr + 1e-12)[:, None, None] * np.eye(self.k)
        w = np.linalg.solve(C, np.ones((len(Yn), self.k, 1)))[:, :, 0]
        w /= w.sum(axis=1, keepdims=True)
        return np.einsum('mk,mkq->mq', w, self.Z[idx])

    def state(self):
        """Return (header, arrays); rebuilt from the model on load."""
        return {'type': 'LLEncoder', 'k': self.k, 'reg': self.reg}, {}


class BackConstraintEncoder:
    """
    Back-constraint encoder (method ``'bc'``): ``param.encode(Yn, theta)``.

    Parameters
    ----------
    param : object
        The latent-parametrisation object of a BC-GPLVM.
    theta : array
        Its fitted parameters.

    """

    def __init__(self, param, theta):
        self.param = param
        self.theta = theta

    def encode(self, Yn):
        """Encode normalised postures (D,) or (M, D) -> (M, Q)."""
        Yn = np.atleast_2d(np.asarray(Yn, dtype=float))
        return np.asarray(self.param.encode(Yn, self.theta), dtype=float)

    def state(self):
        """Return empty state: the mapping is part of the model."""
        return {'type': 'BackConstraintEncoder'}, {}


def _ml_from_model(model, use_gp_start=True, **opts):
    start = model.encoder('gp') if use_gp_start else None
    return MLEncoder(model.latent_, model._Yn, model._alpha, model._Kinv, model.kernel_,
                     start_encoder=start, **opts)


def make_bootstrap_encoder(model, ml, *, rng=None, n_random=300, n_noisy=0,
                           noise=0.05, spread=0.1, accept=1e-3, refit=False, max_iter=200):
    """
    GP encoder bootstrapped with ``ml`` reconstructions (method ``'gp+ml'``, 5.3.4).

    Parameters
    ----------
    model : GPLVM
        Fitted model.
    ml : MLEncoder
        The model's ``ml`` encoder (labels the added postures).
    rng : numpy.random.Generator, optional
        Random generator for the added points (default seed 0).
    n_random : int
        Random latent points near the data (training latent points plus Gaussian
        noise of ``spread`` times the latent std), decoded and encoded with ``ml``;
        those whose ``ml`` latent error ``|z_ml - z|^2 / mean(var Z)`` is below
        ``accept`` join the training set with their latent point. (Points far from
        the data all decode to about the mean posture and would make the inverse map
        ill-posed, 5.3.3.)
    n_noisy : int
        Training postures plus Gaussian noise of std ``noise`` (normalised units),
        added with their ``ml`` latent points (the thesis added 100 random + 100
        noisy points; on the bimanual data the noisy ones raised the fraction of
        decoded samples with latent nMSE > 1e-3 from 0.21 to 0.38, so the default
        is 300 random, 0 noisy; use ``n_noisy`` for robustness off the manifold).
    refit : bool
        Refit the GP hyperparameters on the extended set (default False: keep those of
        the model's ``gp`` encoder, which the noisy additions can otherwise drive to
        a degenerate all-noise optimum).
    max_iter : int
        Hyperparameter iterations when ``refit``.
    noise : float
        Std of the noise added to the ``n_noisy`` postures (normalised units).
    spread : float
        Std of the latent noise of the ``n_random`` points (times the latent std).
    accept : float
        Largest ``ml`` latent error for a random point to join the training set.

    Returns
    -------
    GPEncoder

    """
    rng = rng if rng is not None else np.random.default_rng(0)
    Z = model.latent_
    Yn = model._Yn
    X_parts = [Yn]
    Z_parts = [Z]
    if n_random > 0:
        Zr = Z[rng.integers(len(Z), size=n_random)] \
            + spread * Z.std(axis=0) * rng.standard_normal((n_random, Z.shape[1]))
        Yr, _ = model.predict_normalised(Zr)
        Zml = ml.encode(Yr)
        err = np.sum((Zml - Zr) ** 2, axis=1) / max(float(np.mean(np.var(Z, axis=0))), 1e-300)
        good = err < accept
        X_parts.append(Yr[good])
        Z_parts.append(Zr[good])
    if n_noisy > 0:
        idx = rng.integers(len(Yn), size=n_noisy)
        Yno = Yn[idx] + noise * rng.standard_normal((n_noisy, Yn.shape[1]))
        X_parts.append(Yno)
        Z_parts.append(ml.encode(Yno))
    base = model.encoder('gp').kernel
    return GPEncoder(np.vstack(X_parts), np.vstack(Z_parts), kernel=base,
                     fit_hyperparameters=refit, max_iter=max_iter)


def make_encoder(method, model, rng=None, **options):
    """
    Build the encoder ``method`` for a fitted GPLVM.

    Parameters
    ----------
    method : str
        ``'gp'``, ``'ml'``, ``'ll'`` or ``'gp+ml'``.
    model : GPLVM
        Fitted model (GPLVM or a subclass).
    rng : numpy.random.Generator, optional
        Used by ``'gp+ml'``.
    **options
        Keyword options of the encoder class (``make_bootstrap_encoder`` for
        ``'gp+ml'``; its ``ml`` options go in ``ml_options``).

    """
    if method == 'gp':
        return GPEncoder(model._Yn, model.latent_, **options)
    if method == 'ml':
        return _ml_from_model(model, **options)
    if method == 'll':
        return LLEncoder(model._Yn, model.latent_, **options)
    if method == 'gp+ml':
        options = dict(options)
        ml = _ml_from_model(model, **options.pop('ml_options', {}))
        return make_bootstrap_encoder(model, ml, rng=rng, **options)
    raise ValueError(f"method must be 'gp', 'ml', 'll' or 'gp+ml', got {method!r}")


def encoder_from_state(method, model, header, arrays):
    """Rebuild an encoder saved with a GPLVM (inverse of ``state``)."""
    kind = header.get('type')
    if kind == 'GPEncoder':
        return GPEncoder.from_state(header, arrays)
    if kind == 'MLEncoder':
        return _ml_from_model(model, use_gp_start=header.get('gp_start', True),
                              max_iter=header['max_iter'], tol=header['tol'],
                              n_starts=header['n_starts'],
                              retry_starts=header['retry_starts'],
                              retry_tol=header['retry_tol'],
                              retry_noise=header.get('retry_noise', 0.0),
                              grid_starts=header['grid_starts'],
                              grid_refine=header.get('grid_refine', header['grid_starts']))
    if kind == 'LLEncoder':
        return LLEncoder(model._Yn, model.latent_, k=header['k'], reg=header['reg'])
    raise ValueError(f'unknown encoder type {kind!r} for method {method!r}')
