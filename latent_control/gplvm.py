"""
Gaussian process latent variable model (GPLVM, thesis ch. 2.2.2.1 and 3.1.2).

Model
-----
Each of the D normalised data columns is an independent draw from one GP over the
latent points Z (N, Q) with the SE + bias + white kernel of
:mod:`latent_control.kernels`. The negative log-likelihood (eq. 3.8) is::

    nll(Z, theta) = D N / 2 log 2 pi + D / 2 log|K| + 1 / 2 tr(K^-1 Y Y^T)

computed with one Cholesky factorisation (LAPACK potrf, a blocked triangular
inverse and lauum for K^-1, then one SYMM / SYRK / SYMM chain for the gradient, see
:func:`_nll_core`) in O(N^3 + N^2 min(N, D)) per evaluation (for D > N a factor of
``Y Y^T`` with N columns is precomputed once, see :func:`effective_outputs`). The
objective adds the negative log of the enabled priors:

- latent prior ``z_i ~ N(0, I)`` (``latent_prior=True``, default; a float sets its
  variance);
- optional Gaussian prior on ``1 / l^2`` (``inv_lengthscale_prior=(mean, var)``, the
  thesis used ``(0, 1)``, footnote 8 of ch. 3);
- extra latent priors (template prior, GPDM dynamics or any object following the
  *latent-prior protocol* below).

Z and the free hyperparameters (through an unconstrained softplus or log transform,
``hyper_transform``) are optimised jointly with L-BFGS-B (``scipy.optimize.minimize``)
using analytic gradients (:func:`lbfgsb` drives scipy's L-BFGS-B routine without the
``minimize`` wrapper layers; same iterates).

Quick use::

    from latent_control.gplvm import GPLVM
    model = GPLVM(latent_dim=2, init='pca', seed=0).fit(Y, max_iter=500)
    mean, var = model.decode(model.latent_)      # (M, D) joint units, (M,)
    Z = model.encode(Y_new, method='gp')         # (M, Q)
    model.save('model.npz', metadata={'joint_names': names})   # metadata optional
    model = GPLVM.load('model.npz'); model.metadata_            # {'joint_names': [...]}

Extension protocols (for the VARIANTS modules)
----------------------------------------------
*Latent prior*: any object with ``value_and_grad(Z) -> (float, (N, Q) array)``
returning the negative log prior and its gradient w.r.t. Z, and optionally
``project(Z) -> (N, Q)``, applied to computed initial latent points before
optimising (not to a user's init array). Objects are built by
the options ``template_prior`` (``TemplatePrior(sequences, latent_dim, **settings)``
from :mod:`latent_control.template_prior`) and ``dynamics='gpdm'``
(``GPDMPrior(sequences, latent_dim, **settings)`` from :mod:`latent_control.gpdm`,
settings from ``dynamics_options``), or passed directly in ``latent_priors``.

*Latent parametrisation* (back-constraints): an object with ``n_params`` (int),
``initial_params(Z0) -> theta``, ``latent(theta) -> Z``, ``grad(theta, dZ) ->
dtheta`` and ``encode(Y_new_normalised, theta) -> Z``. Built by
``back_constraints=True|dict`` as ``BackConstraint(Yn, latent_dim, **settings)`` from
:mod:`latent_control.back_constraints`. The optimiser then works on ``theta``
instead of Z and the ``'bc'`` encoder becomes available.

Sparse approximations are a separate class (:mod:`latent_control.sparse_gplvm`,
SPARSE owner); :func:`make_model` is the dispatch point (``sparse=None`` builds a
GPLVM, anything else the sparse class) and :func:`load_model` loads either kind.

Threads: run with one BLAS thread (``OMP_NUM_THREADS=1`` before numpy is imported, or
:func:`latent_control.blas_threads.set_blas_threads(1)`), as the nodes do. On this
2-core machine shared with other processes (load 5-10) the 500-evaluation bimanual
fit took 0.45 s single-threaded and 1.33 s with default threading (GPy: 2.6 s and
4.4 s, bench/bench_gplvm.py in one run); the O(N^3) work at these sizes is too small
to gain from a second thread.

Units: the likelihood and the predictive variance are in normalised data units
(each joint centred and scaled to unit std, ``normalise=True``); ``decode`` returns
means in the units of Y (multiply the variance by ``scale_**2`` for per-joint units).
"""

import copy
import math
import numbers
import time

from latent_control import model_file
from latent_control.batch_shape import as_batch
from latent_control.kernels import KernelParams, se
import numpy as np
import scipy
import scipy.linalg.blas as blas
import scipy.linalg.lapack as lapack
from scipy.optimize import minimize

__all__ = ['GPLVM', 'gp_neg_log_likelihood', 'gp_profile_neg_log_likelihood',
           'cholesky_inverse', 'spd_inverse',
           'effective_outputs', 'make_model', 'load_model',
           'GaussianLatentPrior', 'FORMAT_KIND']

FORMAT_KIND = 'gplvm'
_LOG_2PI = float(np.log(2.0 * np.pi))
INIT_METHODS = ('pca', 'mds', 'isomap', 'random', 'lines', 'best')
ENCODERS = ('gp', 'ml', 'll', 'gp+ml', 'bc')
HYPER_TRANSFORMS = ('softplus', 'log')


def _softplus(y):
    return np.logaddexp(0.0, y)


def _inv_softplus(v):
    v = np.asarray(v, dtype=float)
    return np.where(v > 30.0, v, np.log(np.expm1(np.minimum(v, 30.0))))


def _sigmoid(y):
    return 0.5 * (1.0 + np.tanh(0.5 * y))


def cholesky_inverse(K, jitter=0.0, max_tries=8):
    """
    Cholesky factor, inverse and log-determinant of a symmetric PD matrix.

    A matrix that is not numerically positive definite is retried with a growing
    diagonal jitter (1e-10, 1e-9, ... times its mean diagonal) instead of failing.

    Parameters
    ----------
    K : array (N, N)
        Symmetric matrix (only its lower triangle is read).
    jitter : float
        Diagonal added before the first attempt.
    max_tries : int
        Number of jitter increases before giving up.

    Returns
    -------
    L : array (N, N)
        Lower Cholesky factor of ``K + jitter_used I``.
    Kinv : array (N, N)
        Its inverse (symmetric).
    logdet : float
        ``log|K + jitter_used I|``.
    jitter_used : float

    Raises
    ------
    numpy.linalg.LinAlgError
        If no jitter up to ``1e-3 * mean(diag K)`` makes K positive definite.

    """
    n = K.shape[0]
    diag = K.diagonal().copy()
    scale = max(float(diag.sum()) / n, 1e-300)
    used = float(jitter)
    for attempt in range(max_tries + 1):
        A = K.copy()
        A.flat[::n + 1] = diag + used
        if np.isfinite(scale):
            L, info = lapack.dpotrf(A, lower=1, clean=1, overwrite_a=1)
            if info == 0:
                inv, info = lapack.dpotri(L, lower=1, overwrite_c=0)
                if info == 0:
                    # potri fills the lower triangle; the upper one is L's (zeros).
                    Kinv = inv + inv.T
                    Kinv.flat[::n + 1] *= 0.5
                    logdet = 2.0 * float(np.sum(np.log(L.diagonal())))
                    return L, Kinv, logdet, used
        used = max(used * 10.0, 1e-10 * scale)
    raise np.linalg.LinAlgError(
        f'kernel matrix not positive definite even with jitter {used:.3g}')


_BLOCK_MIN = 112   # below this size one LAPACK potrf + potri is faster


def _spd_inverse_block(K):
    """Inverse and log-determinant of SPD K by 2 x 2 block Schur recursion (no jitter)."""
    n = K.shape[0]
    if n < _BLOCK_MIN:
        L, info = lapack.dpotrf(K, lower=1, clean=1)
        if info != 0:
            raise np.linalg.LinAlgError('not positive definite')
        logdet = 2.0 * float(np.sum(np.log(L.diagonal())))
        inv, info = lapack.dpotri(L, lower=1, overwrite_c=1)   # overwrites L
        if info != 0:
            raise np.linalg.LinAlgError('singular factor')
        Kinv = inv + inv.T
        Kinv.flat[::n + 1] *= 0.5
        return Kinv, logdet
    h = n // 2
    B = K[h:, :h]
    Ai, logdet_a = _spd_inverse_block(K[:h, :h])
    BAi = B @ Ai
    S = K[h:, h:] - BAi @ B.T
    Si, logdet_s = _spd_inverse_block(S)
    X = Si @ BAi
    out = np.empty_like(K)
    out[:h, :h] = Ai
    out[:h, :h] += BAi.T @ X
    out[h:, :h] = X
    out[h:, :h] *= -1.0
    out[:h, h:] = out[h:, :h].T
    out[h:, h:] = Si
    return out, logdet_a + logdet_s


def spd_inverse(K, jitter=0.0, blocked=False):
    """
    Inverse and log-determinant of a symmetric positive definite matrix.

    By default one LAPACK potrf + potri (:func:`cholesky_inverse`, with growing
    jitter when K is not numerically positive definite). ``blocked=True`` uses a
    2 x 2 block Schur-complement recursion on potrf/potri blocks instead (GEMM does
    most of the work: about 1.2x faster at N = 123 and 1.7-1.9x at N = 200-500 on
    this machine) but it forms the Schur complement with an explicit inverse, which
    loses accuracy for ill-conditioned K: in GPLVM fits with noise near 1e-7 the
    gradient noise stopped L-BFGS-B's line search early, so the fit does not use it.

    Parameters
    ----------
    K : array (N, N)
        Symmetric matrix (not modified).
    jitter : float
        Diagonal added first.
    blocked : bool
        Use the block recursion (see above).

    Returns
    -------
    Kinv : array (N, N)
    logdet : float
    jitter_used : float

    """
    if blocked and jitter == 0.0 and np.isfinite(K.diagonal().sum()):
        try:
            Kinv, logdet = _spd_inverse_block(K)
            if np.isfinite(logdet):
                return Kinv, logdet, 0.0
        except np.linalg.LinAlgError:
            pass
    _, Kinv, logdet, used = cholesky_inverse(K, jitter)
    return Kinv, logdet, used


_TRTRI_BLOCK = 32   # base size of the recursive triangular inverse


def _tri_inv_lower(L):
    """
    Inverse of a lower-triangular matrix by 2 x 2 block recursion (F order).

    ``L^-1 = [[A, 0], [-C L21 A, C]]`` with ``A = L11^-1``, ``C = L22^-1``: the
    off-diagonal block is two triangular products (TRMM, BLAS 3) and the recursion
    ends in LAPACK trtri below ``_TRTRI_BLOCK``. This is the textbook blocked
    algorithm (as stable as trtri; it is not the explicit Schur-complement inverse of
    :func:`spd_inverse` ``blocked=True``) and 1.5-1.8x faster than OpenBLAS's trtri at
    N = 100-200 on this machine. Only the lower triangle of L is read; the upper
    triangle of the result is undefined.
    """
    n = L.shape[0]
    if n <= _TRTRI_BLOCK:
        inv, info = lapack.dtrtri(L, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError('singular triangular factor')
        return inv
    h = n // 2
    out = np.empty((n, n), order='F')
    A = _tri_inv_lower(L[:h, :h])
    C = _tri_inv_lower(L[h:, h:])
    X = blas.dtrmm(-1.0, C, L[h:, :h], side=0, lower=1)
    out[h:, :h] = blas.dtrmm(1.0, A, X, side=1, lower=1, overwrite_b=1)
    out[:h, :h] = A
    out[h:, h:] = C
    return out


def _augmented(A):
    """Return ``[A, 1]`` (N, C + 1) in Fortran order (for one-call row sums)."""
    out = np.empty((A.shape[0], A.shape[1] + 1), order='F')
    out[:, :-1] = A
    out[:, -1] = 1.0
    return out


def _nll_core(Z, variance, lengthscale, bias, noise, Yaug, D, profile, jitter=0.0,
              want_inverse=False):
    """
    Eq. 3.8 and its gradient with one Cholesky factorisation: the fit's hot path.

    Works on the lower triangle of Fortran-ordered buffers in place: potrf, the
    inverse (potri), ``alpha = K^-1 [Y, 1]`` by SYMM, ``G = dnll/dK = (D K^-1 -
    alpha alpha^T / s) / 2`` by one SYRK into the inverse's buffer, ``W = G o K_se``
    in place and ``W [Z, 1]`` by one SYMM; the bias and noise gradients come from
    ``1^T K^-1 1``, ``tr K^-1`` and alpha's column sums, without (N, N) passes.

    Parameters
    ----------
    Z : array (N, Q)
        Latent points.
    variance, lengthscale, bias, noise : float
        Kernel hyperparameters (``variance`` ignored when ``profile``: then bias and
        noise are the ratios to the profiled variance).
    Yaug : array (N, R + 1), Fortran order
        ``[Yeff, 1]`` (see :func:`_augmented` and :func:`effective_outputs`).
    D : int
        Number of outputs.
    profile : bool
        Maximise over the SE variance in closed form
        (:func:`gp_profile_neg_log_likelihood`).
    jitter : float
        Extra diagonal before the first attempt (grown on failure as in
        :func:`cholesky_inverse`).
    want_inverse : bool
        Also return the full symmetric K^-1 and alpha in ``info``.

    Returns
    -------
    nll : float
    dZ : array (N, Q)
    dlog : array (4,)
        Gradient w.r.t. log(variance, lengthscale, bias, noise) (entry 0 is 0 when
        ``profile``).
    info : dict
        ``jitter``, ``scale`` (profiled variance or 1), and with ``want_inverse``
        ``Kinv`` (N, N) and ``alpha`` (N, R).

    """
    N = Z.shape[0]
    R = Yaug.shape[1] - 1
    Kse = se(Z, None, 1.0 if profile else variance, lengthscale)
    KseF = Kse.T                                   # F-ordered view (symmetric values)
    diag_scale = (1.0 if profile else variance) + bias + noise
    used = float(jitter)
    for attempt in range(9):
        K = Kse + bias
        K.flat[::N + 1] += noise + used
        if np.isfinite(diag_scale):
            c, info = lapack.dpotrf(K.T, lower=1, clean=0, overwrite_a=1)
            if info == 0:
                logdet = 2.0 * float(np.sum(np.log(c.diagonal())))
                try:
                    # K^-1 = L^-T L^-1 (lower triangle): potri's two steps, with the
                    # faster blocked triangular inverse
                    c, info = lapack.dlauum(_tri_inv_lower(c), lower=1, overwrite_c=1)
                except np.linalg.LinAlgError:
                    info = 1
                if info == 0:
                    break
        used = max(used * 10.0, 1e-10 * diag_scale)
    else:
        raise np.linalg.LinAlgError(
            f'kernel matrix not positive definite even with jitter {used:.3g}')
    B = blas.dsymm(1.0, c, Yaug, side=0, lower=1)   # [K^-1 Y, K^-1 1]
    alpha = B[:, :R]
    fit_term = float(np.dot(alpha.ravel('F'), Yaug[:, :R].ravel('F')))
    if profile:
        scale = max(fit_term / (N * D), 1e-300)
        nll = 0.5 * (N * D * (_LOG_2PI + np.log(scale) + 1.0) + D * logdet)
    else:
        scale = 1.0
        nll = 0.5 * (D * N * _LOG_2PI + D * logdet + fit_term)
    coef = -0.5 / scale
    out = {'jitter': used, 'scale': scale}
    if want_inverse:
        Kinv = np.tril(c)
        Kinv += np.tril(c, -1).T
        out['Kinv'] = np.ascontiguousarray(Kinv)
        out['alpha'] = np.ascontiguousarray(alpha)
    colsum = alpha.sum(axis=0)
    sum_g = 0.5 * D * float(B[:, R].sum()) + coef * float(np.dot(colsum, colsum))
    trace_g = 0.5 * D * float(c.diagonal().sum()) + coef * float(
        np.dot(alpha.ravel('F'), alpha.ravel('F')))
    G = blas.dsyrk(coef, alpha, beta=0.5 * D, c=c, trans=0, lower=1, overwrite_c=1)
    # a nearly singular K (line-search trial points far out) can overflow here; the
    # caller sees a non-finite gradient and rejects the point (GPLVM._fun)
    with np.errstate(over='ignore', invalid='ignore'):
        np.multiply(G, KseF, out=G)                # W = G o K_se (lower triangle used)
    WZ = blas.dsymm(1.0, G, _augmented(Z), side=0, lower=1)
    w = WZ[:, -1]
    WZ = WZ[:, :-1]
    inv_l2 = 1.0 / (lengthscale * lengthscale)
    dlog = np.empty(4)
    dlog[0] = 0.0 if profile else float(w.sum())
    dlog[1] = 2.0 * inv_l2 * (float(np.dot(w, np.einsum('ij,ij->i', Z, Z)))
                              - float(np.dot(WZ.ravel('F'), Z.ravel('F'))))
    dlog[2] = bias * sum_g
    dlog[3] = noise * trace_g
    dZ = w[:, None] * Z
    dZ -= WZ
    dZ *= -2.0 * inv_l2
    return nll, dZ, dlog, out


# scipy versions whose private L-BFGS-B routine has the call signature used by
# _lbfgsb_direct (checked against scipy/optimize/_lbfgsb_py.py); others use minimize.
_SETULB_VERSIONS = ('1.17',)


def _lbfgsb_direct(fun, x0, maxiter, maxfun, ftol, gtol, maxcor, maxls=20):
    """Run the loop of ``scipy.optimize.minimize(method='L-BFGS-B')`` without its wrappers."""
    from scipy.optimize import _lbfgsb
    from scipy.optimize._lbfgsb_py import status_messages, task_messages
    n = x0.size
    m = int(maxcor)
    x = np.array(x0, dtype=np.float64)
    f = np.array(0.0)
    g = np.zeros(n)
    low = np.zeros(n)
    up = np.zeros(n)
    nbd = np.zeros(n, np.int32)
    wa = np.zeros(2 * m * n + 5 * n + 11 * m * m + 8 * m)
    iwa = np.zeros(3 * n, np.int32)
    task = np.zeros(2, np.int32)
    ln_task = np.zeros(2, np.int32)
    lsave = np.zeros(4, np.int32)
    isave = np.zeros(44, np.int32)
    dsave = np.zeros(29)
    factr = ftol / np.finfo(float).eps
    nfev = 0
    nit = 0
    while True:
        _lbfgsb.setulb(m, x, low, up, nbd, f, g, factr, gtol, wa, iwa, task, lsave, isave,
                       dsave, maxls, ln_task)
        if task[0] == 3:
            f, g = fun(x.copy())
            g = np.asarray(g, dtype=np.float64)
            nfev += 1
        elif task[0] == 1:
            nit += 1
            if nit >= maxiter:
                task[0] = 5
                task[1] = 504
            elif nfev > maxfun:
                task[0] = 5
                task[1] = 502
        else:
            break
    msg = f'{status_messages.get(int(task[0]), task[0])}: ' \
          f'{task_messages.get(int(task[1]), task[1])}'
    return x, nit, nfev, msg, bool(task[0] == 4)


def lbfgsb(fun, x0, *, maxiter, maxfun, ftol, gtol, maxcor=10):
    """
    Minimise ``fun(x) -> (f, grad)`` with L-BFGS-B (no bounds).

    The same algorithm, options and stopping rules as ``scipy.optimize.minimize(fun,
    x0, jac=True, method='L-BFGS-B', options=...)`` (identical iterates); for the
    scipy versions in ``_SETULB_VERSIONS`` it drives scipy's L-BFGS-B routine
    directly, which saves the wrapper's per-evaluation bookkeeping (about 20-40 us,
    10-20 % of an evaluation at N = 100-123).

    Parameters
    ----------
    fun : callable
        ``fun(x (n,)) -> (float, array (n,))``.
    x0 : array (n,)
        Starting point.
    maxiter, maxfun : int
        Iteration and evaluation limits (checked at the end of each iteration, as
        scipy does, so ``maxfun`` may be exceeded by the last line search).
    ftol, gtol : float
        Relative objective decrease and projected-gradient tolerances.
    maxcor : int
        Number of stored correction pairs.

    Returns
    -------
    x : array (n,)
    nit, nfev : int
    message : str
    success : bool
        True when a convergence criterion (not a limit) stopped it.

    """
    if '.'.join(scipy.__version__.split('.')[:2]) in _SETULB_VERSIONS:
        return _lbfgsb_direct(fun, np.asarray(x0, dtype=float), int(maxiter), int(maxfun),
                              float(ftol), float(gtol), maxcor)
    res = minimize(fun, x0, jac=True, method='L-BFGS-B',
                   options={'maxiter': int(maxiter), 'maxfun': int(maxfun), 'ftol': ftol,
                            'gtol': gtol, 'maxcor': maxcor})
    msg = res.message.decode() if isinstance(res.message, bytes) else str(res.message)
    return res.x, int(res.nit), int(res.nfev), msg, bool(res.success)


def effective_outputs(Y):
    """
    Return ``Yeff`` with ``Yeff Yeff^T = Y Y^T`` and at most N columns.

    For D <= N this is Y itself; for D > N the factor of ``Y Y^T`` from its
    eigendecomposition, so the likelihood costs O(N^3 + N^2 min(N, D)).

    Parameters
    ----------
    Y : array (N, D)
        Data (rows are observations).

    Returns
    -------
    Yeff : array (N, min(N, D))

    """
    N, D = Y.shape
    if D <= N:
        return Y
    s, U = np.linalg.eigh(Y @ Y.T)
    keep = s > s.max() * 1e-14
    return U[:, keep] * np.sqrt(s[keep])


def gp_neg_log_likelihood(Z, params, Y, *, D=None, jitter=0.0):
    """
    Negative log marginal likelihood of a GP with D independent outputs (eq. 3.8).

    Parameters
    ----------
    Z : array (N, Q)
        Inputs (latent points for the GPLVM, data for the ``gp`` encoder).
    params : KernelParams
        Kernel hyperparameters.
    Y : array (N, D) or (N, R)
        Outputs, or any factor with ``Y Y^T`` equal to the outputs' (see
        :func:`effective_outputs`); then pass the true number of outputs as D.
    D : int, optional
        Number of outputs (default ``Y.shape[1]``).
    jitter : float
        Extra diagonal (see :func:`cholesky_inverse`).

    Returns
    -------
    nll : float
    dZ : array (N, Q)
        Gradient w.r.t. the inputs.
    dlog : array (4,)
        Gradient w.r.t. log(variance, lengthscale, bias, noise).
    info : dict
        ``Kinv``, ``alpha`` (= K^-1 Y), ``jitter``.

    """
    D = Y.shape[1] if D is None else int(D)
    nll, dZ, dlog, info = _nll_core(np.asarray(Z, dtype=float), params.variance,
                                    params.lengthscale, params.bias, params.noise,
                                    _augmented(Y), D, False, jitter, want_inverse=True)
    del info['scale']
    return nll, dZ, dlog, info


def gp_profile_neg_log_likelihood(Z, params, Y, *, D=None, jitter=0.0):
    """
    Eq. 3.8 with the signal variance maximised out in closed form.

    With ``K = phi Kt``, ``Kt = SE_1(Z; l) + beta 1 1^T + rho I`` (unit-variance SE,
    ``beta = bias / phi``, ``rho = noise / phi``) the optimal scale is
    ``phi* = tr(Kt^-1 Y Y^T) / (N D)`` and the profiled negative log-likelihood is
    ``N D / 2 (log 2 pi + log phi* + 1) + D / 2 log|Kt|``; by the envelope theorem
    its gradient is that of eq. 3.8 at ``phi*`` with ``G = (D Kt^-1 - Kt^-1 Y Y^T
    Kt^-1 / phi*) / 2``.

    Arguments and results are those of :func:`gp_neg_log_likelihood` except that
    ``params.variance`` is ignored (taken as 1) and ``params.bias`` and
    ``params.noise`` are the ratios beta and rho; ``dlog`` is the gradient w.r.t.
    log(-, lengthscale, beta, rho) with entry 0 equal to 0; ``info`` holds ``Kinv``
    (of Kt), ``alpha`` (Kt^-1 Y), ``jitter`` and ``scale`` (phi*).
    """
    D = Y.shape[1] if D is None else int(D)
    return _nll_core(np.asarray(Z, dtype=float), 1.0, params.lengthscale, params.bias,
                     params.noise, _augmented(Y), D, True, jitter, want_inverse=True)


class GaussianLatentPrior:
    """
    Isotropic Gaussian latent prior ``z_i ~ N(0, variance I)`` (latent-prior protocol).

    Parameters
    ----------
    variance : float
        Prior variance (default 1, the standard normal prior of thesis L740).

    """

    def __init__(self, variance=1.0):
        variance = float(variance)
        if not np.isfinite(variance) or variance <= 0:
            raise ValueError(f'latent prior variance must be positive, got {variance}')
        self.variance = variance

    def value_and_grad(self, Z):
        """Return the negative log prior (float, nats) and its gradient (N, Q)."""
        Z = np.asarray(Z, dtype=float)
        value = 0.5 * float(np.sum(Z * Z)) / self.variance
        value += 0.5 * Z.size * (_LOG_2PI + np.log(self.variance))
        return value, Z / self.variance


def _inv_lengthscale_prior(log_l, mean, var):
    """Negative log Gaussian prior on gamma = l^-2 and its derivative w.r.t. log l."""
    gamma = np.exp(-2.0 * log_l)
    value = 0.5 * (gamma - mean) ** 2 / var + 0.5 * (_LOG_2PI + np.log(var))
    return value, (gamma - mean) / var * (-2.0 * gamma)


def _check_Y(Y, name='Y'):
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise ValueError(f'{name} must be a 2-D array (N, D), got shape {Y.shape}')
    # a finite sum proves every entry finite (one pass, no temporary); only an
    # inf / NaN sum (or an overflow of huge values) needs the elementwise check
    if not math.isfinite(Y.sum()) and not np.all(np.isfinite(Y)):
        raise ValueError(f'{name} must contain only finite values (no NaN or inf)')
    return Y


def _json_safe(obj):
    """Convert numpy arrays/scalars in nested settings to JSON-serialisable values."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


class _ModelType(type):
    """
    Metaclass of :class:`GPLVM`: ``GPLVM(..., sparse=True)`` builds the sparse model.

    Construction goes through ``type.__call__`` (``__new__`` then ``__init__``), so a
    ``__new__`` returning the subclass would have its ``__init__`` called again with
    the caller's arguments; choosing the class here builds each object exactly once.
    """

    def __call__(cls, *args, sparse=False, **settings):
        if sparse is None or sparse is False:
            return super().__call__(*args, **settings)
        from latent_control.sparse_gplvm import SparseGPLVM
        if not (sparse is True or isinstance(sparse, dict)):
            raise ValueError('sparse must be False, True or a dict of SparseGPLVM settings '
                             f'(e.g. {{"n_inducing": 50}}), got {sparse!r}')
        if not issubclass(SparseGPLVM, cls):
            raise ValueError(f'sparse= is an option of GPLVM, not of {cls.__name__}')
        opts = {} if sparse is True else dict(sparse)
        clash = set(opts) & set(settings)
        if clash:
            raise ValueError(f'settings given both in sparse= and as keywords: {sorted(clash)}')
        return type.__call__(SparseGPLVM, *args, **settings, **opts)


class GPLVM(metaclass=_ModelType):
    """
    GPLVM with SE + bias + white kernel, latent priors and out-of-sample encoders.

    Parameters
    ----------
    latent_dim : int
        Q, the latent dimensionality (1 <= Q < D).
    sparse : bool or dict
        False (default): this exact model. True or a dict of settings (``n_inducing``,
        ``inducing``, ...): the constructor returns a
        :class:`latent_control.sparse_gplvm.SparseGPLVM` (Titsias's bound with inducing
        inputs, for N above about 2,000; ``docs/sparse.md``) with the same API.
        ``sparse_gplvm.make_gplvm(n_points=N)`` chooses by data size.
    init : str or array (N, Q)
        ``'pca'`` (default) | ``'mds'`` | ``'isomap'`` | ``'random'`` | ``'lines'`` (see
        :mod:`latent_control.initialisations`), ``'best'`` (fit from each of
        ``best_inits`` and keep the highest total log-likelihood) or an array (warm start).
    seed : int, optional
        Seed of the random generator (initialisations, duplicate jitter, encoders).
    rng : numpy.random.Generator, optional
        Overrides ``seed``.
    kernel : KernelParams or dict, optional
        Initial hyperparameters (default variance 1, lengthscale 1, bias 0.135,
        noise 0.01).
    fixed : iterable of str or bool
        Names of hyperparameters kept fixed (any of ``variance``, ``lengthscale``,
        ``bias``, ``noise``); ``True`` fixes all. Default: all optimised.
    latent_prior : bool or float
        Standard normal prior on the latent points (default True); a float is used as
        the prior variance; False disables it.
    inv_lengthscale_prior : tuple (mean, var) or dict, optional
        Gaussian prior on ``1 / l^2`` (thesis: (0, 1)). Default None.
    normalise : bool
        Centre each column and scale it to unit std before fitting (default True);
        outputs are returned in the original units.
    unwrap : bool
        Unwrap angle jumps larger than pi along each sequence before fitting (default
        False). Decoded angles then lie on the unwrapped branch (equal modulo 2 pi);
        new postures to encode are moved to the branch nearest the training mean.
    template_prior : None, True or dict
        TmP-GPLVM prior (``latent_control.template_prior.TemplatePrior``); the dict is
        passed as keyword settings. Needs ``sequences`` in ``fit``.
    back_constraints : None, True or dict
        Back-constrained GPLVM (``latent_control.back_constraints.BackConstraint``).
    dynamics : None or 'gpdm'
        GPDM dynamics prior (``latent_control.gpdm.GPDMPrior``, ``dynamics_options``).
    dynamics_options : dict, optional
    latent_priors : sequence, optional
        Extra objects of the latent-prior protocol.
    init_options : dict, optional
        Keyword options for :func:`latent_control.initialisations.initialise`.
    best_inits : tuple of str
        Initialisations tried by ``init='best'`` (default mds, isomap, pca).
    tol : float
        ``ftol`` of L-BFGS-B (relative objective decrease; default 1e-9). ``gtol`` is
        1e-6.
    encoder_options : dict, optional
        Per-encoder keyword options, e.g. ``{'ml': {'max_iter': 50}}``.
    min_noise : float
        Floor of the white-noise variance during optimisation (normalised units,
        default 1e-6; the initial noise is kept above ``min(min_noise, noise / 2)``).
        Noise-free data otherwise drive it towards 0 and K's condition number up,
        which costs decoding precision.
    hyper_transform : str
        Unconstrained variables the optimiser sees for the free hyperparameters h:
        ``'softplus'`` (default, ``h = floor + log(1 + e^y)``, GPy's Logexp) or
        ``'log'`` (``h = floor + e^y``). No bounds are needed either way; with the
        same 500-evaluation budget softplus reached higher likelihoods than log on
        the synthetic data of thesis 3.3.1 (e.g. 8,398 vs 7,517).
    profile_variance : bool or None
        Maximise the likelihood over the SE variance phi in closed form and optimise
        lengthscale, ``bias / phi`` and ``noise / phi`` (used when variance, bias and
        noise are all free). Default None: on, except with a ``template_prior``.
        The profiled path differs: phi* drops at once (lwr_position TmP-GPLVM, 10
        sequences, ``sigma2 = 1e-5``, lines init: phi 1 -> 0.13 in 5 iterations) and
        L-BFGS-B then shrinks the lengthscale (0.56-0.64 against 1.3-1.5 unprofiled),
        a basin it leaves only slowly: after 150 iterations log-likelihood 6,642
        against 8,013 unprofiled, and translated templates decode 46 % against 100 %
        of the left-out sequences within 3.2 mm (after 1,000 iterations both reach
        about 8,100-8,200). With TmP's stiff latent layout the plain parametrisation
        is therefore the default. The optimum is the same, but the
        optimiser converges much faster: on the synthetic data of thesis 3.3.1 it
        reached about 19,000 in 500 evaluations from PCA against 8,400 without
        (:func:`gp_profile_neg_log_likelihood`). The noise floor then applies to
        ``noise / phi`` (relative to the initial variance).
    hyper_scale : float
        The optimiser sees the transformed hyperparameters divided by this factor
        (default 1.5), so that L-BFGS-B's steps move them ``hyper_scale`` times
        further relative to the latent coordinates. It changes the path, not the
        optimum. Final log-likelihoods after 500 evaluations from PCA, GPy's
        settings (bench/bench_gplvm.py), factors 1 / 1.5 / 3: bimanual_arms
        2,530 / 2,722 / 2,747 (GPy 2,540), synthetic N = 100, D = 65 seed 0 19,068 /
        20,359 / 22,062 (GPy 8,425), seed 1 19,491 / 18,012 / 10,273; N = 60, D = 20
        2,626 / 2,465 / 2,884; with the default settings bimanual_arms 2,209 / 2,377 /
        2,389 and lwr_plane 2,592 / 2,740 / 2,770. Larger factors often help but
        can end in a poorer optimum, so the default is moderate.

    Attributes (after ``fit``)
    --------------------------
    latent_ : array (N, Q)
    kernel_ : KernelParams
    mean_, scale_ : arrays (D,)
        Normalisation (``Yn = (Y - mean_) / scale_``).
    n_iter_, n_fev_ : int
        Optimiser iterations and function evaluations.
    converged_ : bool
        True if L-BFGS-B stopped on a convergence criterion (not on ``max_iter``).
    message_ : str
    jitter_ : float
        Largest diagonal jitter needed during the fit (0 if none).
    n_duplicates_ : int
        Number of duplicate data rows found (their initial latent points are jittered).
    init_scores_ : dict
        For ``init='best'``: total log-likelihood reached from each initialisation.
    metadata_ : dict
        User metadata (empty by default; set by ``save(path, metadata=...)`` and
        restored by ``load``), e.g. ``{'joint_names': [...]}``.

    """

    def __init__(self, latent_dim=2, *, init='pca', seed=None, rng=None, kernel=None,
                 fixed=(), latent_prior=True, inv_lengthscale_prior=None, normalise=True,
                 unwrap=False, template_prior=None, back_constraints=None, dynamics=None,
                 dynamics_options=None, latent_priors=(), init_options=None,
                 best_inits=('mds', 'isomap', 'pca'), tol=1e-9, encoder_options=None,
                 min_noise=1e-6, hyper_transform='softplus', profile_variance=None,
                 hyper_scale=1.5):
        if isinstance(latent_dim, bool) or not isinstance(latent_dim, numbers.Integral) \
                or latent_dim < 1:
            raise ValueError(f'latent_dim must be a positive int, got {latent_dim!r}')
        self.latent_dim = int(latent_dim)
        if isinstance(init, str):
            if init not in INIT_METHODS:
                raise ValueError(f'init must be one of {INIT_METHODS} or an (N, Q) array, '
                                 f'got {init!r}')
        else:
            init = np.array(init, dtype=float)
        self.init = init
        self.seed = seed
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError('rng must be a numpy.random.Generator or None')
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        if kernel is None:
            kernel = KernelParams()
        elif isinstance(kernel, dict):
            kernel = KernelParams(**kernel)
        elif not isinstance(kernel, KernelParams):
            raise ValueError('kernel must be a KernelParams, a dict of its fields or None')
        self.kernel = kernel.copy()
        if fixed is True:
            fixed = KernelParams.NAMES
        elif fixed is False or fixed is None:
            fixed = ()
        self.fixed = KernelParams.check_names(fixed, 'fixed')
        if isinstance(latent_prior, bool) or latent_prior is None:
            self.latent_prior = bool(latent_prior)
        else:
            self.latent_prior = float(latent_prior)
            GaussianLatentPrior(self.latent_prior)
        if inv_lengthscale_prior is not None:
            if isinstance(inv_lengthscale_prior, dict):
                inv_lengthscale_prior = (inv_lengthscale_prior['mean'],
                                         inv_lengthscale_prior['var'])
            m, v = (float(x) for x in inv_lengthscale_prior)
            if not (np.isfinite(m) and np.isfinite(v) and v > 0):
                raise ValueError('inv_lengthscale_prior must be (mean, var) with var > 0')
            inv_lengthscale_prior = (m, v)
        self.inv_lengthscale_prior = inv_lengthscale_prior
        self.normalise = bool(normalise)
        self.unwrap = bool(unwrap)
        if template_prior is not None and not isinstance(template_prior, (bool, dict)):
            raise ValueError('template_prior must be None, True or a dict of settings')
        self.template_prior = template_prior or None
        if back_constraints is not None and not isinstance(back_constraints, (bool, dict)):
            raise ValueError('back_constraints must be None, True or a dict of settings')
        self.back_constraints = back_constraints or None
        if dynamics not in (None, 'gpdm'):
            raise ValueError(f"dynamics must be None or 'gpdm', got {dynamics!r}")
        self.dynamics = dynamics
        self.dynamics_options = dict(dynamics_options or {})
        self.latent_priors = tuple(latent_priors)
        for p in self.latent_priors:
            if not hasattr(p, 'value_and_grad'):
                raise ValueError('latent_priors entries need a value_and_grad(Z) method')
        self.init_options = dict(init_options or {})
        for m in best_inits:
            if m not in INIT_METHODS or m == 'best':
                raise ValueError(f'best_inits entries must be in {INIT_METHODS[:-1]}, got {m!r}')
        self.best_inits = tuple(best_inits)
        self.tol = float(tol)
        if hyper_transform not in HYPER_TRANSFORMS:
            raise ValueError(f'hyper_transform must be one of {HYPER_TRANSFORMS}, got '
                             f'{hyper_transform!r}')
        self.hyper_transform = hyper_transform
        self.profile_variance = None if profile_variance is None else bool(profile_variance)
        self.hyper_scale = float(hyper_scale)
        if not (np.isfinite(self.hyper_scale) and self.hyper_scale > 0):
            raise ValueError(f'hyper_scale must be a positive float, got {hyper_scale!r}')
        self.min_noise = float(min_noise)
        if not self.min_noise > 0:
            raise ValueError(f'min_noise must be positive, got {min_noise}')
        self.encoder_options = {k: dict(v) for k, v in (encoder_options or {}).items()}
        self.metadata_ = {}
        self._fitted = False

    # ------------------------------------------------------------------ settings
    def settings(self):
        """Return the constructor settings as a JSON-serialisable dict."""
        init = self.init if isinstance(self.init, str) else 'array'
        return _json_safe({
            'latent_dim': self.latent_dim, 'init': init, 'seed': self.seed,
            'kernel': self.kernel.as_dict(), 'fixed': list(self.fixed),
            'latent_prior': self.latent_prior,
            'inv_lengthscale_prior': self.inv_lengthscale_prior,
            'normalise': self.normalise, 'unwrap': self.unwrap,
            'template_prior': self.template_prior, 'back_constraints': self.back_constraints,
            'dynamics': self.dynamics, 'dynamics_options': self.dynamics_options,
            'init_options': self.init_options, 'best_inits': list(self.best_inits),
            'tol': self.tol, 'encoder_options': self.encoder_options,
            'min_noise': self.min_noise, 'hyper_transform': self.hyper_transform,
            'profile_variance': self.profile_variance, 'hyper_scale': self.hyper_scale,
        })

    # ------------------------------------------------------------------ data prep
    def _unwrap(self, Y, sequences):
        if not self.unwrap:
            return Y
        Y = Y.copy()
        if sequences is None:
            return np.unwrap(Y, axis=0)
        for s in np.unique(sequences):
            idx = np.flatnonzero(sequences == s)
            Y[idx] = np.unwrap(Y[idx], axis=0)
        return Y

    def _prepare(self, Y, sequences):
        Y = _check_Y(Y)
        N, D = Y.shape
        if N < 3:
            raise ValueError(f'Y needs at least 3 postures (N, D), got shape {Y.shape}')
        if self.latent_dim >= D:
            raise ValueError(f'latent_dim must be smaller than D = {D} (Y columns), got '
                             f'{self.latent_dim}')
        if sequences is not None:
            sequences = np.asarray(sequences)
            if sequences.shape != (N,):
                raise ValueError(f'sequences must have shape (N,) = ({N},), got '
                                 f'{sequences.shape}')
            if not np.issubdtype(sequences.dtype, np.integer):
                if not np.all(np.isfinite(sequences)) or \
                        np.any(sequences != np.round(sequences)):
                    raise ValueError('sequences must hold integer sequence ids')
                sequences = sequences.astype(int)
        if (self.template_prior or self.dynamics) and sequences is None:
            raise ValueError('template_prior and dynamics need sequences (N,) in fit')
        Y = self._unwrap(Y, sequences)
        if self.normalise:
            mean = Y.mean(axis=0)
            scale = Y.std(axis=0)
            scale[scale < 1e-12] = 1.0
        else:
            mean = np.zeros(D)
            scale = np.ones(D)
        return Y, (Y - mean) / scale, mean, scale, sequences

    def _normalise_new(self, Y):
        """Normalise new postures (M, D) the way the training data were."""
        Y = _check_Y(np.atleast_2d(Y), 'Y')
        if Y.shape[1] != self.mean_.shape[0]:
            raise ValueError(f'Y must have D = {self.mean_.shape[0]} columns (M, D), got '
                             f'shape {Y.shape}')
        if self.unwrap:
            Y = self.mean_ + np.mod(Y - self.mean_ + np.pi, 2 * np.pi) - np.pi
        return (Y - self.mean_) / self.scale_

    def _initial_latent(self, method, Yn, sequences):
        N = Yn.shape[0]
        Q = self.latent_dim
        if isinstance(method, np.ndarray):
            Z0 = method
            if Z0.shape != (N, Q):
                raise ValueError(f'init array must have shape (N, Q) = ({N}, {Q}), got '
                                 f'{Z0.shape}')
            if not np.all(np.isfinite(Z0)):
                raise ValueError('init array must contain only finite values')
            return Z0.copy()
        from latent_control.initialisations import initialise
        Z0 = np.asarray(initialise(method, Yn, Q, sequences=sequences, rng=self._rng,
                                   **self.init_options), dtype=float)
        if Z0.shape != (N, Q) or not np.all(np.isfinite(Z0)):
            raise RuntimeError(f'initialisation {method!r} returned an invalid array '
                               f'{Z0.shape}')
        return Z0

    def _jitter_duplicates(self, Yn, Z0):
        """Separate latent points of duplicate postures by a tiny random offset."""
        _, inverse, counts = np.unique(np.round(Yn, 12), axis=0, return_inverse=True,
                                       return_counts=True)
        inverse = np.asarray(inverse).ravel()
        dup = counts[inverse] > 1
        n_dup = int(np.sum(counts[counts > 1]) - np.sum(counts > 1))
        if np.any(dup):
            spread = max(float(np.std(Z0)), 1e-3)
            Z0 = Z0.copy()
            Z0[dup] += 1e-4 * spread * self._rng.standard_normal((int(dup.sum()),
                                                                  Z0.shape[1]))
        return Z0, n_dup

    def _build_priors(self, Yn, sequences):
        priors = []
        if self.latent_prior:
            var = 1.0 if self.latent_prior is True else float(self.latent_prior)
            priors.append(GaussianLatentPrior(var))
        if self.template_prior:
            from latent_control.template_prior import TemplatePrior
            opts = {} if self.template_prior is True else dict(self.template_prior)
            priors.append(TemplatePrior(sequences, self.latent_dim, **opts))
        if self.dynamics == 'gpdm':
            from latent_control.gpdm import GPDMPrior
            priors.append(GPDMPrior(sequences, self.latent_dim, **self.dynamics_options))
        priors.extend(self.latent_priors)
        return priors

    @staticmethod
    def _project_initial(Z0, priors):
        """
        Apply each latent prior's ``project(Z)`` (if it has one) to initial points.

        A prior such as :class:`latent_control.template_prior.TemplatePrior` maps a
        layout to its nearest mode (each sequence replaced by the translated
        template); fits then start where the prior's large gradients do not tear the
        layout apart (random TmP-GPLVM starts: 5 of 8 good fits without, 8 of 8
        with, see the template_prior docstring). Computed initialisations (``init``
        a string) are projected; a user array (warm start) is kept as given.

        Parameters
        ----------
        Z0 : array (N, Q)
            Initial latent points.
        priors : sequence
            Latent-prior objects.

        Returns
        -------
        Z0 : array (N, Q)

        """
        for p in priors:
            project = getattr(p, 'project', None)
            if callable(project):
                Z = np.array(project(Z0), dtype=float)
                if Z.shape != Z0.shape or not np.all(np.isfinite(Z)):
                    raise RuntimeError(f'{type(p).__name__}.project returned an invalid '
                                       f'array {Z.shape}')
                Z0 = Z
        return Z0

    def _initial_point(self, init, Yn, sequences):
        """
        Return the initial latent points and latent parameters of a fit.

        Builds the latent priors (``_priors``), projects computed initialisations
        onto them (:meth:`_project_initial`), jitters duplicates
        (``n_duplicates_``) and builds the back-constraint parametrisation
        (``_param``, ``_n_latent_params``).

        Returns
        -------
        Z0 : array (N, Q)
        lat0 : array (n_latent_params,)

        """
        Z0 = self._initial_latent(init, Yn, sequences)
        self._priors = self._build_priors(Yn, sequences)
        if isinstance(init, str):
            Z0 = self._project_initial(Z0, self._priors)
        Z0, self.n_duplicates_ = self._jitter_duplicates(Yn, Z0)
        self._param = self._build_parametrisation(Yn)
        if self._param is None:
            lat0 = Z0.ravel()
        else:
            lat0 = np.asarray(self._param.initial_params(Z0), dtype=float).ravel()
            if lat0.shape != (int(self._param.n_params),):
                raise RuntimeError('back-constraint initial_params has the wrong size')
        self._n_latent_params = lat0.size
        return Z0, lat0

    def _build_parametrisation(self, Yn):
        if not self.back_constraints:
            return None
        from latent_control.back_constraints import BackConstraint
        opts = {} if self.back_constraints is True else dict(self.back_constraints)
        return BackConstraint(Yn, self.latent_dim, **opts)

    # ------------------------------------------------------------------ objective
    def _free_mask(self):
        return np.array([name not in self.fixed for name in KernelParams.NAMES])

    def _hyper_to_opt(self, theta):
        """Free log-hyperparameters (4,) -> optimiser variables (n_free,)."""
        h = np.exp(theta) - self._floor
        y = np.log(h) if self.hyper_transform == 'log' else _inv_softplus(h)
        return y[self._free]

    def _opt_to_hyper(self, y):
        """Optimiser variables -> (log-hyperparameters (4,), d theta / d y (n_free,))."""
        theta = self._theta0.copy()
        if self.hyper_transform == 'log':
            e = np.exp(np.clip(y, -700.0, 700.0))
            dh = e
        else:
            e = _softplus(y)
            dh = _sigmoid(y)
        h = self._floor[self._free] + e
        theta[self._free] = np.log(h)
        return theta, dh / h

    def _pack(self, lat, theta):
        """Return the optimiser vector for latent parameters and log-hyperparameters."""
        return np.concatenate([np.ravel(lat), self._hyper_to_opt(theta) / self.hyper_scale])

    def _unpack(self, x):
        n_lat = self._n_latent_params
        lat = x[:n_lat]
        theta, chain = self._opt_to_hyper(x[n_lat:] * self.hyper_scale)
        self._chain = chain * self.hyper_scale
        if self._param is None:
            Z = lat.reshape(-1, self.latent_dim)
        else:
            Z = np.asarray(self._param.latent(lat), dtype=float)
        return lat, Z, theta

    def _hyper_from_opt(self, y):
        """
        Optimiser variables -> (hyperparameters [4 floats], d log h / d y (n_free,)).

        The scalar (``math``) form of :meth:`_opt_to_hyper` for the fit's hot path:
        the same transform, without building log-hyperparameters.
        """
        h = [math.exp(t) for t in self._theta0.tolist()]
        floor = self._floor.tolist()
        free = np.flatnonzero(self._free).tolist()
        chain = np.empty(len(free))
        log = self.hyper_transform == 'log'
        for k, (i, v) in enumerate(zip(free, y.tolist())):
            if log:
                e = math.exp(min(max(v, -700.0), 700.0))
                d = e
            else:
                e = v + math.log1p(math.exp(-v)) if v > 0.0 else math.log1p(math.exp(v))
                d = 0.5 * (1.0 + math.tanh(0.5 * v))
            hv = floor[i] + e
            h[i] = hv
            chain[k] = d / hv if hv > 0.0 else 0.0
        return h, chain

    def _yaug(self):
        """``[Yeff, 1]`` (N, R + 1) in Fortran order, cached per ``_Yeff``."""
        cached = getattr(self, '_yaug_cache', None)
        if cached is None or cached[0] is not self._Yeff:
            cached = (self._Yeff, _augmented(self._Yeff))
            self._yaug_cache = cached
        return cached[1]

    def _objective_terms(self, Z, theta, jitter=0.0, want_inverse=False, hyper=None):
        """
        Return (nll data term, prior term, dZ, dlog, info) at (Z, theta).

        ``hyper`` (variance, lengthscale, bias, noise) replaces ``exp(theta)`` when
        given; ``want_inverse`` adds ``Kinv`` and ``alpha`` to ``info``.
        """
        if hyper is None:
            hyper = np.exp(np.clip(theta, -700.0, 700.0)).tolist()
        variance, lengthscale, bias, noise = hyper
        nll, dZ, dlog, info = _nll_core(Z, variance, lengthscale, bias, noise, self._yaug(),
                                        self._Yn.shape[1], getattr(self, '_profile', False),
                                        jitter, want_inverse)
        prior = self._prior_terms(Z, math.log(lengthscale), dZ, dlog)
        return nll, prior, dZ, dlog, info

    def _prior_terms(self, Z, log_l, dZ, dlog):
        """Return the prior terms' value at (Z, log l), adding their gradients to dZ, dlog."""
        prior = 0.0
        for p in self._priors:
            v, g = p.value_and_grad(Z)
            prior += float(v)
            dZ += g
        if self.inv_lengthscale_prior is not None:
            v, g = _inv_lengthscale_prior(log_l, *self.inv_lengthscale_prior)
            prior += float(v)
            dlog[1] += g
        return prior

    def _fun(self, x):
        """Objective (negative log posterior) and gradient at optimiser vector x."""
        n_lat = self._n_latent_params
        lat = x[:n_lat]
        if self._param is None:
            Z = lat.reshape(-1, self.latent_dim)
        else:
            Z = np.asarray(self._param.latent(lat), dtype=float)
        hs = self.hyper_scale
        hyper, chain = self._hyper_from_opt(x[n_lat:] * hs)
        chain *= hs
        self._chain = chain
        try:
            if min(hyper) <= 0.0:
                raise np.linalg.LinAlgError('hyperparameter underflow')
            # a nearly singular K (line-search trial points far out) can overflow K^-1
            # o K_se and what follows; such points are rejected below
            with np.errstate(over='ignore', invalid='ignore'):
                nll, prior, dZ, dlog, info = self._objective_terms(Z, None, hyper=hyper)
        except np.linalg.LinAlgError:
            self._n_failures += 1
            return 1e300, np.zeros_like(x)
        if info['jitter'] > self._jitter_max:
            self._jitter_max = info['jitter']
        f = nll + prior
        g = np.empty(x.size)
        if self._param is None:
            g[:n_lat] = dZ.ravel()
        else:
            g[:n_lat] = np.asarray(self._param.grad(lat, dZ), dtype=float).ravel()
        g[n_lat:] = dlog[self._free] * chain
        if not (math.isfinite(f) and math.isfinite(float(np.dot(g, g)))):
            # L-BFGS-B backtracks from a huge value; a non-finite gradient would
            # poison its curvature pairs
            self._n_failures += 1
            return 1e300, np.zeros_like(x)
        return f, g

    # ------------------------------------------------------------------ fitting
    def fit(self, Y, sequences=None, max_iter=500, *, max_fun=None):
        """
        Fit latent points and hyperparameters to the data.

        Parameters
        ----------
        Y : array (N, D)
            Postures (joint angles, rad); N >= 3, D > latent_dim, finite.
        sequences : array (N,) of int, optional
            Sequence id of each row (needed by ``lines``, template prior and GPDM).
        max_iter : int
            Maximum L-BFGS-B iterations (0: no optimisation, the model is evaluated
            at its initial point).
        max_fun : int, optional
            Maximum objective evaluations (default ``max(15000, 2 max_iter)``).

        Returns
        -------
        self

        """
        data = self._fit_data(Y, sequences, max_iter)
        if isinstance(self.init, str) and self.init == 'best':
            return self._fit_best(Y, data[3], max_iter, max_fun)
        t0 = time.perf_counter()
        Yn, sequences = self._store_fit_data(*data)
        self._Yeff = effective_outputs(Yn)
        Z0, lat0 = self._initial_point(self.init, Yn, sequences)
        self._theta0 = self.kernel.to_log()
        self._free = self._free_mask()
        self._floor = np.zeros(4)
        self._floor[3] = min(self.min_noise, 0.5 * self.kernel.noise)
        profile = self.profile_variance
        if profile is None:
            profile = not self.template_prior
        self._profile = bool(profile and max_iter > 0 and not (
            {'variance', 'bias', 'noise'} & set(self.fixed)))
        if self._profile:
            # optimise (l, beta = bias / phi, rho = noise / phi); phi is maximised out
            k = self.kernel
            self._theta0 = np.log([1.0, k.lengthscale, k.bias / k.variance,
                                   k.noise / k.variance])
            self._free[0] = False
            self._floor[3] = min(self.min_noise, 0.5 * k.noise) / k.variance
        self._reset_fit_state()
        x0 = self._pack(lat0, self._theta0)
        x = x0
        if max_iter > 0:
            max_fun = int(max_fun) if max_fun is not None else max(15000, 2 * max_iter)
            x, self.n_iter_, self.n_fev_, self.message_, self.converged_ = lbfgsb(
                self._fun, x0, maxiter=max_iter, maxfun=max_fun, ftol=self.tol, gtol=1e-6,
                maxcor=10)
        lat, Z, theta = self._unpack(x)
        self._latent_params = np.array(lat, dtype=float, order='C')
        self.latent_ = np.array(Z, dtype=float, order='C')
        if self._profile:
            phi = gp_profile_neg_log_likelihood(
                Z, KernelParams.from_log(theta), self._Yeff, D=self._Yn.shape[1])[3]['scale']
            theta = theta + np.array([np.log(phi), 0.0, np.log(phi), np.log(phi)])
            self._profile = False
        self.kernel_ = KernelParams.from_log(theta)
        self._finalise()
        self.fit_time_ = time.perf_counter() - t0
        return self

    def _fit_data(self, Y, sequences, max_iter):
        """Check ``max_iter`` and the data; return (Yn, mean, scale, sequences)."""
        if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) \
                or max_iter < 0:
            raise ValueError(f'max_iter must be a non-negative int, got {max_iter!r}')
        _, Yn, mean, scale, sequences = self._prepare(Y, sequences)
        self._check_fit_data(Yn)
        return Yn, mean, scale, sequences

    def _check_fit_data(self, Yn):
        """Refuse data the model cannot fit (hook; the exact model takes any)."""

    def _store_fit_data(self, Yn, mean, scale, sequences):
        """Record the normalisation, data and initialisation of a fit; return (Yn, seq)."""
        self.mean_, self.scale_ = mean, scale
        self.sequences_ = sequences
        self._Yn = Yn
        self.init_used_ = self.init if isinstance(self.init, str) else 'array'
        return Yn, sequences

    def _fit_best(self, Y, sequences, max_iter, max_fun):
        best = None
        scores = {}
        errors = {}
        for method in self.best_inits:
            trial = copy.copy(self)
            trial.init = method
            trial._rng = np.random.default_rng(self._rng.integers(2 ** 63))
            try:
                trial.fit(Y, sequences, max_iter, max_fun=max_fun)
            except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
                errors[method] = str(exc)
                continue
            scores[method] = trial.log_likelihood()
            if best is None or scores[method] > scores[best.init]:
                best = trial
        if best is None:
            raise RuntimeError(f'init="best": every initialisation failed: {errors}')
        state = dict(best.__dict__)
        state['init'] = 'best'
        self.__dict__.update(state)
        self.init_scores_ = scores
        self.init_errors_ = errors
        return self

    def _finalise(self):
        """Precompute the prediction state from latent_ and kernel_."""
        nll, prior, _, _, info = self._objective_terms(self.latent_, self.kernel_.to_log(),
                                                       want_inverse=True)
        self._nll = nll
        self._prior_value = prior
        self.jitter_ = max(self._jitter_max, info['jitter'])
        Kinv = info['Kinv']
        self._set_prediction_state(Kinv, Kinv @ self._Yn)
        self._encoders = {}
        self._fitted = True

    def _set_prediction_state(self, Kinv, alpha):
        p = self.kernel_
        # C order everywhere so that a loaded model runs the same BLAS paths (bitwise
        # identical decoding after save/load)
        self.latent_ = np.ascontiguousarray(self.latent_)
        Kinv = np.ascontiguousarray(Kinv)
        alpha = np.ascontiguousarray(alpha)
        self._Kinv = Kinv
        self._alpha = alpha                        # K^-1 Yn (N, D)
        self._alpha_y = alpha * self.scale_        # in Y units
        self._mean_y = self.mean_ + p.bias * self._alpha_y.sum(axis=0)
        self._mean_n = p.bias * alpha.sum(axis=0)
        self._half_inv_l2 = -0.5 / p.lengthscale ** 2
        self._kss = p.variance + p.bias
        self._Zsq = np.einsum('ij,ij->i', self.latent_, self.latent_)
        Lk, info = lapack.dpotrf(Kinv, lower=1, clean=1)
        self._Lk = Lk if info == 0 else None     # Fortran-ordered lower factor of K^-1

    def _check_fitted(self):
        if not self._fitted:
            raise RuntimeError('the GPLVM is not fitted; call fit(Y) or GPLVM.load(path)')

    # ------------------------------------------------------------------ likelihood
    def log_likelihood(self, include_priors=True):
        """
        Log-likelihood at the fitted point, in normalised data units.

        Parameters
        ----------
        include_priors : bool
            True (default): the total log posterior density optimised by ``fit``:
            data term (eq. 3.8) + log latent N(0, I) prior (if enabled) + log
            Gaussian prior on 1/l^2 (if enabled) + the log template / GPDM / extra
            latent priors (with their constants). False: the data term of eq. 3.8
            alone (comparable to GPy's ``log_likelihood()`` without priors).

        Returns
        -------
        float

        """
        self._check_fitted()
        if include_priors:
            return -(self._nll + self._prior_value)
        return -self._nll

    def _reset_fit_state(self):
        """Zero the optimiser report and failure counters before a (re)fit."""
        self._jitter_max = 0.0
        self._n_failures = 0
        self.n_iter_ = 0
        self.n_fev_ = 0
        self.converged_ = False
        self.message_ = 'max_iter=0: not optimised'

    # ------------------------------------------------------------------ decoding
    def _latent_2d(self, Z, name='Z'):
        return as_batch(Z, self.latent_dim, name=name)

    def _kstar(self, Z):
        """SE part (M, N) of the cross kernel to the training points (Fortran order)."""
        d2 = self.latent_ @ Z.T
        d2 *= -2.0
        d2 += self._Zsq[:, None]
        d2 += np.einsum('ij,ij->i', Z, Z)[None, :]
        np.maximum(d2, 0.0, out=d2)
        d2 *= self._half_inv_l2
        np.exp(d2, out=d2)
        d2 *= self.kernel_.variance
        return d2.T

    def decode(self, Z):
        """
        Predictive mean and variance at latent points (eq. 2.2).

        Parameters
        ----------
        Z : array (Q,) or (M, Q)
            Latent point(s).

        Returns
        -------
        mean : array (M, D)
            Predicted postures in the units of Y (M = 1 for a single point).
        var : array (M,)
            Predictive variance ``k(z, z) - k_*^T K^-1 k_*`` (normalised units, shared
            by every output dimension; excludes the white noise). The sparse model
            (same method) gives ``k(z, z) - k(z, U) C k(U, z)``.

        """
        self._check_fitted()
        Z = self._latent_2d(Z)
        kse = self._kse_basis(Z)
        mean = kse @ self._alpha_y
        mean += self._mean_y
        return mean, self._var(kse)

    def _var(self, kse):
        """Predictive variance (M,) from SE rows kse (M, N) (overwrites kse)."""
        kse += self.kernel_.bias
        return self._variance(kse)

    def _variance(self, ks):
        """``k** - k*^T K^-1 k*`` for rows ks (M, N) of SE + bias (may overwrite ks)."""
        if self._Lk is not None:
            # K^-1 = Lk Lk^T: triangular products (half the memory traffic of
            # ks @ K^-1, which dominates for few points: N = 720, one point 170 -> 90 us,
            # four points 480 -> 200 us)
            if ks.shape[0] <= 8:
                # one matrix-vector product per row: OpenBLAS's small-M dtrmm is slower
                var = np.empty(ks.shape[0])
                for i, row in enumerate(ks):
                    v = blas.dtrmv(self._Lk, row, trans=1, lower=1)
                    var[i] = self._kss - float(v @ v)
                np.maximum(var, 0.0, out=var)
                return var
            V = blas.dtrmm(1.0, self._Lk, np.asfortranarray(ks), side=1, lower=1,
                           overwrite_b=1)
            var = self._kss - np.einsum('ij,ij->i', V, V)
        else:
            var = self._kss - np.einsum('ij,ij->i', ks @ self._Kinv, ks)
        np.maximum(var, 0.0, out=var)
        return var

    def decode_with_grad(self, z):
        """
        Predictive mean and variance at one latent point with their gradients.

        Parameters
        ----------
        z : array (Q,)
            Latent point.

        Returns
        -------
        mean : array (D,)
            Posture in Y units.
        var : float
            Predictive variance (normalised units).
        dmean : array (D, Q)
            d mean / d z (Y units per latent unit).
        dvar : array (Q,)
            d var / d z.

        """
        self._check_fitted()
        z = np.asarray(z, dtype=float)
        if z.shape != (self.latent_dim,):
            raise ValueError(f'z must have shape (Q,) = ({self.latent_dim},), got {z.shape}')
        B = self._basis_points()
        kse = np.ravel(self._kse_basis(z[None, :]))
        ks = kse + self.kernel_.bias
        dk = (kse * (2.0 * self._half_inv_l2))[:, None] * (z[None, :] - B)
        mean = kse @ self._alpha_y + self._mean_y
        v = self._apply_var_matrix(ks)
        var = float(self._kss - ks @ v)
        dmean = self._alpha_y.T @ dk
        dvar = -2.0 * (v @ dk)
        return mean, max(var, 0.0), dmean, dvar

    # hooks of decode_with_grad (the sparse model predicts from its inducing inputs)
    def _basis_points(self):
        """Points the predictor's kernel rows refer to (the training latent points)."""
        return self.latent_

    def _kse_basis(self, Z):
        """SE part (M, N) of the kernel between Z (M, Q) and the basis points."""
        return self._kstar(Z)

    def _apply_var_matrix(self, ks):
        """``K^-1 ks`` for one kernel row ks (N,) (two triangular products)."""
        if self._Lk is None:
            return self._Kinv @ ks
        w = blas.dtrmv(self._Lk, ks, trans=1, lower=1)
        return blas.dtrmv(self._Lk, w, lower=1, overwrite_x=1)

    def predict_normalised(self, Z):
        """Return the predictive mean (M, D) in normalised units and var (M,)."""
        self._check_fitted()
        Z = self._latent_2d(Z)
        kse = self._kse_basis(Z)
        return kse @ self._alpha + self._mean_n, self._var(kse)

    # ------------------------------------------------------------------ encoding
    def encoder(self, method='gp'):
        """Return the (cached) encoder object for ``method`` (see ``encode``)."""
        self._check_fitted()
        if method not in ENCODERS:
            raise ValueError(f'method must be one of {ENCODERS}, got {method!r}')
        enc = self._encoders.get(method)
        if enc is None:
            from latent_control import encoders
            opts = self.encoder_options.get(method, {})
            if method == 'bc':
                if self._param is None:
                    raise ValueError("method='bc' needs a model fitted with back_constraints")
                enc = encoders.BackConstraintEncoder(self._param, self._latent_params)
            else:
                enc = encoders.make_encoder(method, self, rng=self._rng, **opts)
            self._encoders[method] = enc
        return enc

    def encode(self, Y, method='gp'):
        """
        Latent points of new postures (out-of-sample mapping, thesis 5.3.1).

        Parameters
        ----------
        Y : array (D,) or (M, D)
            Postures in the units of the training data.
        method : str
            ``'gp'`` (GP regression data -> latent, continuous, default), ``'ml'``
            (predictive likelihood maximisation from the nearest training posture,
            most accurate), ``'ll'`` (locally linear, k = 8), ``'gp+ml'`` (``gp``
            bootstrapped with ``ml`` reconstructions, 5.3.4), ``'bc'`` (the
            back-constraint mapping; only with ``back_constraints``).

        Returns
        -------
        Z : array (M, Q)

        """
        self._check_fitted()
        Yn = self._normalise_new(Y)
        return self.encoder(method).encode(Yn)

    # ------------------------------------------------------------------ persistence
    _FILE_KIND = FORMAT_KIND
    _FILE_LABEL = 'GPLVM'

    def _state_common(self):
        """Header and arrays shared by the exact and the sparse model files."""
        header = {
            'class': type(self).__name__,
            'settings': self.settings(),
            'kernel': self.kernel_.as_dict(),
            'fit': {'n_iter': self.n_iter_, 'n_fev': self.n_fev_,
                    'converged': self.converged_, 'message': self.message_,
                    'jitter': self.jitter_, 'n_duplicates': self.n_duplicates_,
                    'init_used': self.init_used_, 'nll': self._nll,
                    'prior': self._prior_value,
                    'init_scores': getattr(self, 'init_scores_', None)},
            'has_sequences': self.sequences_ is not None,
            'encoders': {},
            'metadata': getattr(self, 'metadata_', {}),
        }
        arrays = {'latent': self.latent_, 'Yn': self._Yn, 'mean': self.mean_,
                  'scale': self.scale_, 'latent_params': self._latent_params}
        if self.sequences_ is not None:
            arrays['sequences'] = np.asarray(self.sequences_, dtype=np.int64)
        for name, enc in self._encoders.items():
            if name == 'bc':
                continue
            h, a = enc.state()
            header['encoders'][name] = h
            for key, value in a.items():
                arrays[f'encoder.{name}.{key}'] = value
        return header, arrays

    def _state(self):
        header, arrays = self._state_common()
        arrays.update({'Kinv': self._Kinv, 'alpha': self._alpha})
        return header, arrays

    def save(self, path, metadata=None):
        """
        Write the fitted model (and every encoder built so far) to ``path``.

        The format is :mod:`latent_control.model_file` kind ``'gplvm'`` (version 1):
        header keys ``class``, ``settings``, ``kernel``, ``fit``, ``has_sequences``,
        ``encoders``, ``metadata``; arrays ``latent`` (N, Q), ``Yn`` (N, D),
        ``mean``/``scale`` (D,), ``Kinv`` (N, N), ``alpha`` (N, D),
        ``latent_params``, optional ``sequences`` (N,) and
        ``encoder.<method>.<name>`` for built encoders.

        Parameters
        ----------
        path : str or os.PathLike
            Target file (written atomically, exactly there).
        metadata : dict, optional
            User metadata stored with the model, a JSON-serialisable dict with string
            keys (e.g. ``{'joint_names': [...]}``); it becomes ``metadata_`` (also
            after :meth:`load`). Default: keep the current ``metadata_`` (empty
            unless set by an earlier save or load).

        """
        self._check_fitted()
        if metadata is not None:
            self.metadata_ = model_file.check_metadata(metadata)
        header, arrays = self._state()
        model_file.save_arrays(path, self._FILE_KIND, header, arrays)

    @classmethod
    def load(cls, path):
        """Load a model written by :meth:`save` (raises ``ModelFileError`` if invalid)."""
        header, arrays = model_file.load_arrays(path, cls._FILE_KIND)
        try:
            return cls._from_state(header, arrays)
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, model_file.ModelFileError):
                raise
            raise model_file.ModelFileError(f'{path}: inconsistent {cls._FILE_LABEL} model '
                                            f'file: {exc!r}') from exc

    @staticmethod
    def _settings_from_header(header):
        """Return (init, constructor settings without ``init``) of a file header."""
        s = dict(header['settings'])
        init = s.pop('init')
        if s.get('inv_lengthscale_prior') is not None:
            s['inv_lengthscale_prior'] = tuple(s['inv_lengthscale_prior'])
        s['best_inits'] = tuple(s['best_inits'])
        if init == 'array':
            s['init'] = np.zeros((1, 1))
        else:
            s['init'] = init
        return init, s

    def _restore_common(self, init, header, arrays):
        """Set the data, fit record and metadata of a model rebuilt from a file."""
        if init == 'array':
            self.init = None
        Z = np.asarray(arrays['latent'], dtype=float)
        Yn = np.asarray(arrays['Yn'], dtype=float)
        N, Q = Z.shape
        D = Yn.shape[1]
        if Q != self.latent_dim or Yn.shape[0] != N:
            raise ValueError('latent/Yn shapes do not match the settings')
        self.latent_ = Z
        self._Yn = Yn
        self.mean_ = np.asarray(arrays['mean'], dtype=float)
        self.scale_ = np.asarray(arrays['scale'], dtype=float)
        if self.mean_.shape != (D,) or self.scale_.shape != (D,):
            raise ValueError('mean/scale shapes do not match the data')
        self.sequences_ = arrays.get('sequences')
        self.kernel_ = KernelParams(**header['kernel'])
        fit = header['fit']
        self.n_iter_ = int(fit['n_iter'])
        self.n_fev_ = int(fit['n_fev'])
        self.converged_ = bool(fit['converged'])
        self.message_ = str(fit['message'])
        self.jitter_ = float(fit.get('jitter', 0.0))
        self.n_duplicates_ = int(fit['n_duplicates'])
        self.init_used_ = fit['init_used']
        if fit.get('init_scores') is not None:
            self.init_scores_ = fit['init_scores']
        self._nll = float(fit['nll'])
        self._prior_value = float(fit['prior'])
        self._latent_params = np.asarray(arrays['latent_params'], dtype=float)
        self._param = self._build_parametrisation(Yn)
        self._priors = None
        self.metadata_ = model_file.check_metadata(header.get('metadata') or {})
        self._encoders = {}
        self._fitted = True

    def _restore_encoders(self, header, arrays, build=None):
        """Rebuild the saved encoders (``build(name, h, a)`` may return one or None)."""
        from latent_control import encoders
        for name, h in header.get('encoders', {}).items():
            prefix = f'encoder.{name}.'
            a = {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}
            enc = build(name, h, a) if build is not None else None
            if enc is None:
                enc = encoders.encoder_from_state(name, self, h, a)
            self._encoders[name] = enc

    @classmethod
    def _from_state(cls, header, arrays):
        init, s = cls._settings_from_header(header)
        model = cls(**s)
        model._restore_common(init, header, arrays)
        model._Yeff = effective_outputs(model._Yn)
        N, D = model._Yn.shape
        Kinv = np.asarray(arrays['Kinv'], dtype=float)
        alpha = np.asarray(arrays['alpha'], dtype=float)
        if Kinv.shape != (N, N) or alpha.shape != (N, D):
            raise ValueError('Kinv/alpha shapes do not match the data')
        model._set_prediction_state(Kinv, alpha)
        model._restore_encoders(header, arrays)
        return model


def make_model(latent_dim=2, *, sparse=None, **settings):
    """
    Build a GPLVM or, when ``sparse`` is given, the sparse variant.

    Parameters
    ----------
    latent_dim : int
        Q, the latent dimensionality.
    sparse : None or dict
        None: :class:`GPLVM`; otherwise the settings of
        ``latent_control.sparse_gplvm.SparseGPLVM`` (SPARSE owner), e.g.
        ``{'n_inducing': 50}`` (``True`` for its defaults).
    **settings
        Keyword settings of the chosen class.

    """
    if sparse is None or sparse is False:
        return GPLVM(latent_dim, **settings)
    from latent_control.sparse_gplvm import SparseGPLVM
    opts = {} if sparse is True else dict(sparse)
    return SparseGPLVM(latent_dim, **settings, **opts)


def load_model(path):
    """Load a GPLVM or sparse GPLVM model file, dispatching on its ``kind``."""
    kind = model_file.read_kind(path)
    if kind == FORMAT_KIND:
        return GPLVM.load(path)
    if kind == 'sparse_gplvm':
        from latent_control.sparse_gplvm import SparseGPLVM
        return SparseGPLVM.load(path)
    raise model_file.ModelFileError(f'{path}: not a GPLVM model file (kind {kind!r})')
