"""
Sparse GPLVM: the Titsias variational bound with inducing inputs, for long recordings.

The full GPLVM costs O(N^3) per likelihood evaluation and O(N^2) memory; kinaesthetic
teaching at 100 Hz for two minutes gives N = 12,000 postures. This model replaces the
exact log-likelihood ``log N(Y | 0, K + s2 I)`` (thesis eq. 3.8) by the collapsed
variational lower bound of Titsias (2009) with M inducing inputs ``U`` (M, Q), the
bound GPy's ``SparseGPLVM`` maximises (point latent points, no latent uncertainty)::

    F(Z, U, theta) = sum_d log N(y_d | 0, Q_nn + s2 I) - D / (2 s2) tr(K_nn - Q_nn)
    Q_nn = K_nu K_uu^-1 K_un                                 <= log p(Y | Z, theta)

with ``K = SE + bias`` from :mod:`latent_control.kernels` and the white-noise variance
``s2`` of that kernel as the Gaussian noise. ``F`` is a lower bound on the exact
log-likelihood for every ``U``, and equals it when ``U = Z`` (up to the jitter added to
``K_uu``). Cost per evaluation (value and analytic gradient in Z, U and the
log-hyperparameters) is O(N M^2 + N M D) time and O(N M + N D) memory; no N x N matrix
is ever formed. See ``docs/sparse.md`` for why the variational bound rather than
DTC/FITC.

Functional core
---------------
- :func:`sparse_bound` -> ``(F, dZ, dU, dlog)``: the bound and its gradients.
- :func:`sparse_posterior` -> :class:`SparsePosterior`: the optimal q(u) as the two
  (M, D) / (M, M) arrays prediction needs.
- :func:`kmeans_inducing`: seeded k-means++ placement of inducing inputs.

Estimator
---------
:class:`SparseGPLVM` has the public API of :class:`latent_control.gplvm.GPLVM`
(``fit``, ``latent_``, ``log_likelihood()``, ``decode``, ``decode_with_grad``,
``encode`` with ``gp | ml | ll | gp+ml``, ``save`` / ``load``) plus ``inducing_``.
:func:`make_gplvm` picks the exact or the sparse model by N.

"""

import numbers
import time

from latent_control.gplvm import GPLVM
from latent_control.initialisations import as_rng
from latent_control.kernels import cross_kernel, KernelParams, se, se_rows
import numpy as np
from scipy.linalg import cholesky, LinAlgError, solve_triangular
from scipy.linalg.lapack import dpotrf, dtrtri
from scipy.optimize import minimize
from scipy.spatial import cKDTree

__all__ = [
    'SparseGPLVM', 'SparsePosterior', 'sparse_bound', 'sparse_posterior', 'kmeans_inducing',
    'make_gplvm', 'SPARSE_ABOVE', 'default_max_iter',
]

LOG2PI = float(np.log(2.0 * np.pi))

#: :func:`make_gplvm` returns the sparse model for more than this many postures.
SPARSE_ABOVE = 2000

#: Default iteration budget of :meth:`SparseGPLVM.fit`: ``max_iter = FIT_BUDGET / N``
#: clipped to [MIN_DEFAULT_ITER, MAX_DEFAULT_ITER], i.e. 2,000 iterations at N <= 1,000
#: and the GPLVM's 500 from N = 4,000 on. An iteration costs O(N M^2), so the budget
#: keeps the default fit's cost near that of 500 iterations at N = 4,000 (~5 s at
#: N = 1,000 on one core, a quarter of the full GPLVM's 500 iterations). Synthetic GPLVM
#: data, N = 1,000, M = 100 (bench_sparse accuracy data): bound/N 43.6 after 500
#: iterations, 47.0 after 2,000, error to the noise-free postures 0.0061 -> 0.0047 (full
#: GPLVM: 41.1 after 500, 43.2 after 4,000); neither stops on its tolerance by then.
FIT_BUDGET = 2_000_000
MIN_DEFAULT_ITER = 500
MAX_DEFAULT_ITER = 2000

#: Jitter added to the diagonal of K_uu (absolute; normalised data units). The fits
#: pull inducing inputs close together (0.1 lengthscales apart on lwr_position), and
#: the bound's trace term ``D / (2 s2) tr(K_uu^-1 Psi2)`` then loses about
#: ``D N M phi^2 eps / (2 s2 jitter)`` nats to round-off: with 1e-6 the bound jumped by
#: nats for latent steps of 1e-7 and L-BFGS-B stopped (line search) after 310
#: iterations on lwr_position (N = 1,008). 1e-5 (bench_sparse accuracy, M = 100,
#: 2,000 iterations): lwr_position runs 870 iterations, bound/N 22.506 -> 22.687,
#: held-out error 0.00179 -> 0.00175; lwr_alpha 22.684 -> 22.601 (errors equal to 3
#: digits); synthetic 47.19 -> 47.01 (equal errors). 1e-4 costs more bound
#: (22.36, 22.08, 44.66). The bound stays a lower bound with any jitter (inducing
#: variables observed with noise of that variance). GPy's VarDTC uses 1e-8.
DEFAULT_JITTER = 1e-5

#: Warm-up of :meth:`SparseGPLVM.fit`: for the first WARMUP_ITERS iterations the kernel
#: hyperparameters named in WARMUP_FIXED stay at their initial values (the ``kernel``
#: setting: variance 1, lengthscale 1), then everything is optimised. From PCA the
#: lengthscale falls to ~0.4 within 10 iterations, before the latent points have moved,
#: and the fit then stays in that folded layout, whose map 100 inducing inputs cannot
#: represent at the data's noise: the bound compensates with 5x the data's noise
#: variance. Held at l = 1, the latent points unfold first. bench_sparse accuracy,
#: N = 1,000, M = 100, 2,000 iterations, error to the noise-free postures (full GPLVM,
#: 500 iterations, in brackets): GPLVM draw 0: 0.00469 -> 0.00451 (0.00568), draw 1:
#: 0.00944 -> 0.00487 (0.00618; bound/N 38.2 -> 46.5, noise 5.4e-4 -> 3.0e-4 against
#: the data's 1e-4 and the full model's 2.8e-4), draw 2: 0.00684 -> 0.00561 (0.00603);
#: over draws 0-4 and the noisy LWR sets at seeds 0-4, 14 of 15 sets meet every
#: accuracy target (12 without the warm-up), and the LWR figures move by <= 0.8 points;
#: draws 5-9: 4 of 5 (2 without).
#: Holding the lengthscale alone gave draw 1 0.00508 but draw 0 a held-out RMSE 2.2x
#: the full model's (a few postures encoded in a wrong basin); 100 warm-up iterations
#: instead of 200 change the errors to the clean postures by < 1 % (draws 0, 2, 3, 4).
#: Holding the noise instead (the usual warm-up of variational GP-LVMs) made draw 1
#: worse at 1e-4 ... 1e-2 x the data variance (0.0124-0.0164) and helped only partly at
#: 0.1-0.3 (0.0072-0.0079). See docs/sparse.md.
WARMUP_ITERS = 200
WARMUP_FIXED = ('variance', 'lengthscale')

ENCODERS = ('gp', 'ml', 'll', 'gp+ml', 'bc')
#: :mod:`latent_control.model_file` kind of saved models.
FORMAT_KIND = 'sparse_gplvm'


def _lower_chol(K):
    """Lower Cholesky factor via LAPACK; raises LinAlgError when K is not PD."""
    L, info = dpotrf(K, lower=1, clean=1)
    if info != 0:
        raise LinAlgError('matrix is not positive definite')
    return L


def _chol_jittered(K, jitter):
    """Lower Cholesky factor of ``K``, adding diagonal jitter tenfold until it works."""
    try:
        return _lower_chol(K), 0.0
    except LinAlgError:
        pass
    extra = max(float(jitter), 1e-12)
    for _ in range(10):
        extra *= 10.0
        Kj = K.copy()
        Kj.flat[::K.shape[0] + 1] += extra
        try:
            return _lower_chol(Kj), extra
        except LinAlgError:
            continue
    raise LinAlgError('K_uu is not positive definite even with added jitter '
                      f'{extra:.3g}; inducing inputs or hyperparameters are degenerate')


def _tri_inv(L):
    """Inverse of a lower-triangular matrix."""
    Li, info = dtrtri(L, lower=1)
    if info != 0:
        raise LinAlgError('singular triangular factor')
    return Li


def _kuu(U, params, jitter):
    """Return ``(K_uu, SE part)`` for the inducing inputs, jitter on the diagonal."""
    Kse = se(U, None, params.variance, params.lengthscale)
    K = Kse + params.bias
    K.flat[::K.shape[0] + 1] += jitter
    return K, Kse


class BoundWorkspace:
    """
    Data statistics and (N, M) buffers reused across evaluations of the bound.

    Allocating fresh (N, M) arrays on every call costs page faults comparable to the
    arithmetic at N ~ 1,000; the optimiser therefore evaluates :func:`sparse_bound`
    through one workspace.

    Parameters
    ----------
    Y : array (N, D)
        Normalised data (kept by reference, not copied).
    n_inducing : int
        M.
    latent_dim : int
        Q.

    """

    def __init__(self, Y, n_inducing, latent_dim):
        self.Y = np.ascontiguousarray(Y, dtype=float)
        N, D = self.Y.shape
        M, Q = int(n_inducing), int(latent_dim)
        self.shape = (N, D, M, Q)
        self.ysum = self.Y.sum(axis=0)
        self.yy = float(np.einsum('ij,ij->', self.Y, self.Y))
        self.Y1 = np.empty((N, D + 1))     # [Y, 1]: S^T Y1 = [S^T Y, column sums]
        self.Y1[:, :D] = self.Y
        self.Y1[:, D] = 1.0
        self.V1 = np.empty((D + 1, M))
        self.S = np.empty((N, M))
        self.G = np.empty((N, M))
        self.T = np.empty((N, M))
        self.Za = np.empty((N, Q + 2))
        self.ZA = np.empty((N, Q + 1))
        self.ZA[:, Q] = 1.0
        self.Za[:, Q + 1] = 1.0


def _se_cross(Z, U, params, out=None, Za=None):
    """
    SE part of K_fu, (N, M), with one small GEMM and one exp pass.

    ``log k_nm = log phi - |z_n|^2 / (2 l^2) - |u_m|^2 / (2 l^2) + z_n.u_m / l^2``
    is built as ``[Z / l, -|z|^2 / (2 l^2), 1] @ [U / l, 1, log phi - |u|^2 / (2 l^2)]^T``
    (round-off may exceed ``log phi`` by ~1e-16 relative: harmless, not clipped).
    """
    N, Q = Z.shape
    M = U.shape[0]
    inv_l = 1.0 / params.lengthscale
    if Za is None:
        Za = np.empty((N, Q + 2))
        Za[:, Q + 1] = 1.0
    np.multiply(Z, inv_l, out=Za[:, :Q])
    Za[:, Q] = np.einsum('ij,ij->i', Za[:, :Q], Za[:, :Q])
    Za[:, Q] *= -0.5
    Ua = np.empty((M, Q + 2))
    np.multiply(U, inv_l, out=Ua[:, :Q])
    Ua[:, Q] = 1.0
    log_phi = np.log(params.variance)
    Ua[:, Q + 1] = log_phi - 0.5 * np.einsum('ij,ij->i', Ua[:, :Q], Ua[:, :Q])
    K = np.matmul(Za, Ua.T, out=out)
    np.exp(K, out=K)
    return K


def sparse_bound(Y, Z, U, params, *, jitter=DEFAULT_JITTER, grad=True, workspace=None):
    """
    Titsias' collapsed variational bound on ``log p(Y | Z)`` and its gradients.

    Parameters
    ----------
    Y : array (N, D)
        Normalised data (ignored when ``workspace`` is given: its Y is used).
    Z : array (N, Q)
        Latent points.
    U : array (M, Q)
        Inducing inputs.
    params : KernelParams
        SE variance, lengthscale, bias; ``noise`` is the Gaussian noise variance s2.
    jitter : float
        Added to the diagonal of K_uu (absolute; more is added if K_uu still fails to
        factorise).
    grad : bool
        Also return the gradients.
    workspace : BoundWorkspace, optional
        Buffers for repeated evaluation with the same Y, N, M, Q.

    Returns
    -------
    F : float
        The bound (nats), ``<=`` the exact GPLVM log-likelihood with kernel
        SE + bias + white(s2).
    dZ : array (N, Q)
        dF/dZ (only with ``grad``).
    dU : array (M, Q)
        dF/dU.
    dlog : array (4,)
        dF/d log(variance, lengthscale, bias, noise).

    Notes
    -----
    With ``K_uu = L L^T``, ``Psi2 = K_uf K_fu``, ``P = K_uf Y``,
    ``A A^T = L^-1 Psi2 L^-T``, ``B = I + A A^T / s2 = LB LB^T`` and
    ``c = LB^-1 L^-1 P / s2``::

        F = -ND/2 log(2 pi s2) - D sum log diag LB - |Y|^2 / (2 s2) + |c|^2 / 2
            - D / (2 s2) (N (variance + bias) - tr(A A^T))

    F depends on K_fu only through Psi2 and P, so ``dF/dK_fu = 2 K_fu dF/dPsi2 +
    Y (dF/dP)^T``; with ``Sigma = K_uu + Psi2 / s2`` and ``v = Sigma^-1 P / s2^2``::

        dF/dPsi2 = D / (2 s2) (K_uu^-1 - Sigma^-1) - s2 / 2 v v^T
        dF/dK_uu = D / 2 (K_uu^-1 - Sigma^-1) - s2^2 / 2 v v^T
                   - D / (2 s2) K_uu^-1 Psi2 K_uu^-1
        dF/dP = v

    K_fu = SE + bias is never stored with its bias: ``Psi2`` and ``P`` are
    assembled from the SE part S and its column sums. The passes over (N, M) arrays
    are one exp, three GEMMs of inner size M or D, one product and two skinny GEMMs.
    The kernel algebra is that of :mod:`latent_control.kernels` (SE + bias), fused
    here for speed; the tests check it against ``kernels.cross_kernel`` and finite
    differences.

    """
    Z = np.asarray(Z, dtype=float)
    U = np.asarray(U, dtype=float)
    ws = workspace
    if ws is None:
        ws = BoundWorkspace(Y, U.shape[0], U.shape[1])
    Y = ws.Y
    N, D, M, Q = ws.shape
    if Z.shape != (N, Q) or U.shape != (M, Q):
        raise ValueError(f'Z must be ({N}, {Q}) and U ({M}, {Q}), got {Z.shape} and '
                         f'{U.shape}')
    phi, b, s2 = params.variance, params.bias, params.noise
    l2 = params.lengthscale ** 2
    S = _se_cross(Z, U, params, out=ws.S, Za=ws.Za)    # (N, M) SE part of K_fu
    SP = S.T @ ws.Y1                       # (M, D + 1): [S^T Y, column sums s]
    s = SP[:, D]
    Psi2 = S.T @ S                         # SYRK
    Psi2 += b * (s[:, None] + s[None, :]) + (N * b * b)
    P = SP[:, :D]
    P += b * ws.ysum[None, :]
    Kuu_se = _se_cross(U, U, params)
    Kuu = Kuu_se + b
    Kuu.flat[::M + 1] += jitter
    L, _ = _chol_jittered(Kuu, jitter)
    Linv = _tri_inv(L)
    AAT = (Linv @ Psi2) @ Linv.T
    B = AAT / s2
    B.flat[::M + 1] += 1.0
    LB = _lower_chol(B)
    LBinv = _tri_inv(LB)
    W1 = LBinv @ Linv                      # Sigma^-1 = W1^T W1 (Sigma = L B L^T)
    c = (W1 @ P) / s2                      # (M, D)
    trA = float(np.trace(AAT))
    psi0 = N * (phi + b)
    F = (-0.5 * N * D * (LOG2PI + np.log(s2)) - D * np.sum(np.log(np.diag(LB)))
         - 0.5 * ws.yy / s2 + 0.5 * float(np.sum(c * c)) - 0.5 * D / s2 * (psi0 - trA))
    if not grad:
        return float(F)
    Kuuinv = Linv.T @ Linv
    Sinv = W1.T @ W1
    v = (W1.T @ c) / s2                    # (M, D)
    vvT = v @ v.T
    KiPKi = Linv.T @ (AAT @ Linv)
    Dif = Kuuinv - Sinv
    G_P2 = (D / s2) * Dif - s2 * vvT       # 2 dF/dPsi2
    G_uu = (0.5 * D) * Dif - (0.5 * s2 * s2) * vvT - (0.5 * D / s2) * KiPKi
    # G_fu = K_fu (2 dF/dPsi2) + Y v^T with K_fu = S + b 1 1^T, then W = G_fu * S
    gcol = G_P2.sum(axis=0)                # (M,) = 1^T G_P2
    G = np.matmul(S, G_P2, out=ws.G)
    V1 = ws.V1
    V1[:D] = v.T
    V1[D] = b * gcol
    G += np.matmul(ws.Y1, V1, out=ws.T)    # + Y v^T + b 1 g^T
    sumG = float(s @ gcol + N * b * gcol.sum() + ws.ysum @ v.sum(axis=0))
    G *= S
    ZA = ws.ZA
    ZA[:, :Q] = Z
    UA = np.empty((M, Q + 1))
    UA[:, :Q] = U
    UA[:, Q] = 1.0
    WU = G @ UA                            # (N, Q+1): W U and row sums
    WtZ = G.T @ ZA                         # (M, Q+1): W^T Z and column sums
    wa = WU[:, Q]
    wb = WtZ[:, Q]
    dlog = np.empty(4)
    dlog[0] = wa.sum()
    r2w = (wa @ np.einsum('ij,ij->i', Z, Z) + wb @ np.einsum('ij,ij->i', U, U)
           - 2.0 * np.einsum('ij,ij->', WU[:, :Q], Z))
    dZ = WU[:, :Q]
    dZ -= wa[:, None] * Z
    dZ /= l2
    dU = (WtZ[:, :Q] - wb[:, None] * U) / l2
    dlog[1] = r2w / l2
    dlog[2] = b * sumG
    # chain rule through K_uu = SE(U, U) + b + jitter I (G_uu symmetric)
    Wu = G_uu * Kuu_se
    wu = Wu.sum(axis=1)
    WuU = Wu @ U
    dU += (2.0 / l2) * (WuU - wu[:, None] * U)
    dlog[0] += wu.sum()
    dlog[1] += 2.0 * (wu @ np.einsum('ij,ij->i', U, U) - np.einsum('ij,ij->', WuU, U)) / l2
    dlog[2] += b * G_uu.sum()
    G0 = -0.5 * D / s2                     # dF/d psi0
    dlog[0] += phi * N * G0
    dlog[2] += b * N * G0
    ds2 = (-0.5 * N * D / s2 + 0.5 * ws.yy / s2 ** 2 + 0.5 * D / s2 ** 2 * np.sum(Sinv * Psi2)
           - np.sum(P * v) / s2 + 0.5 * np.sum(v * (Psi2 @ v))
           + 0.5 * D * (psi0 - trA) / s2 ** 2)
    dlog[3] = s2 * ds2
    return float(F), dZ, dU, dlog


class SparsePosterior:
    """
    The optimal q(u) of the bound, reduced to what prediction needs.

    Attributes
    ----------
    U : array (M, Q)
        Inducing inputs.
    params : KernelParams
    alpha : array (M, D)
        Mean weights: ``mean(z*) = k(z*, U) alpha`` (normalised units),
        ``alpha = (K_uu + K_uf K_fu / s2)^-1 K_uf Y / s2``.
    C : array (M, M)
        Variance matrix ``K_uu^-1 - (K_uu + K_uf K_fu / s2)^-1``:
        ``var(z*) = variance + bias - k*^T C k*`` (noise-free latent function).

    """

    def __init__(self, U, params, alpha, C):
        self.U = np.ascontiguousarray(U, dtype=float)
        self.params = params
        self.alpha = np.ascontiguousarray(alpha, dtype=float)
        self.C = np.ascontiguousarray(C, dtype=float)
        self.prior_var = params.variance + params.bias

    def predict(self, Zs):
        """Mean (M*, D) and noise-free variance (M*,) at the rows of ``Zs``."""
        Ks = cross_kernel(Zs, self.U, self.params)
        mean = Ks @ self.alpha
        var = self.prior_var - np.einsum('ij,ij->i', Ks @ self.C, Ks)
        np.maximum(var, 0.0, out=var)
        return mean, var

    def predict_with_grad(self, z):
        """Mean (D,), variance, dmean/dz (D, Q), dvar/dz (Q,) at one point z (Q,)."""
        p = self.params
        kse = se(z[None, :], self.U, p.variance, p.lengthscale)[0]
        k = kse + p.bias
        dk = (kse / p.lengthscale ** 2)[:, None] * (self.U - z[None, :])   # (M, Q)
        Ck = self.C @ k
        mean = k @ self.alpha
        var = max(self.prior_var - float(k @ Ck), 0.0)
        return mean, var, self.alpha.T @ dk, -2.0 * (Ck @ dk)


def sparse_posterior(Y, Z, U, params, *, jitter=DEFAULT_JITTER):
    """
    Build the :class:`SparsePosterior` of the bound at (Z, U, params).

    Parameters
    ----------
    Y : array (N, D)
        Normalised data.
    Z : array (N, Q)
        Latent points.
    U : array (M, Q)
        Inducing inputs.
    params : KernelParams
        Kernel hyperparameters (``noise`` = Gaussian noise variance).
    jitter : float
        Diagonal added to K_uu, as in :func:`sparse_bound`.

    Returns
    -------
    SparsePosterior
        Cost O(N M^2 + N M D).

    """
    M = U.shape[0]
    s2 = params.noise
    Kfu = cross_kernel(Z, U, params)
    Kuu, _ = _kuu(U, params, jitter)
    L, _ = _chol_jittered(Kuu, jitter)
    eye = np.eye(M)
    Linv = solve_triangular(L, eye, lower=True, check_finite=False)
    At = Linv @ Kfu.T
    B = At @ At.T / s2
    B.flat[::M + 1] += 1.0
    LB = cholesky(B, lower=True, check_finite=False)
    LBinv = solve_triangular(LB, eye, lower=True, check_finite=False)
    # alpha = L^-T B^-1 A Y / s2;  C = L^-T (I - B^-1) L^-1
    W = LBinv @ Linv                       # (M, M)
    alpha = W.T @ (LBinv @ (At @ Y)) / s2
    C = Linv.T @ Linv - W.T @ W
    C = 0.5 * (C + C.T)
    return SparsePosterior(U, params, alpha, C)


def kmeans_inducing(Z, n_inducing, *, rng=None, n_iter=10):
    """
    Inducing inputs by k-means++ seeding and a few Lloyd iterations.

    Parameters
    ----------
    Z : array (N, Q)
        Latent points.
    n_inducing : int
        M (at most N; ``M = N`` returns a copy of Z).
    rng : numpy.random.Generator or int or None
        Random source of the k-means++ seeding (None: seed 0).
    n_iter : int
        Lloyd iterations (each O(N M Q)).

    Returns
    -------
    U : array (M, Q)

    """
    Z = np.asarray(Z, dtype=float)
    N = Z.shape[0]
    M = int(n_inducing)
    if M >= N:
        return Z.copy()
    rng = as_rng(rng)
    centres = np.empty((M, Z.shape[1]))
    centres[0] = Z[rng.integers(N)]
    d2 = np.sum((Z - centres[0]) ** 2, axis=1)
    for m in range(1, M):
        total = d2.sum()
        if total <= 0.0:
            idx = rng.integers(N)
        else:
            idx = int(np.searchsorted(np.cumsum(d2), rng.random() * total))
            idx = min(idx, N - 1)
        centres[m] = Z[idx]
        np.minimum(d2, np.sum((Z - centres[m]) ** 2, axis=1), out=d2)
    for _ in range(n_iter):
        _, label = cKDTree(centres).query(Z)
        counts = np.bincount(label, minlength=M)
        sums = np.zeros_like(centres)
        np.add.at(sums, label, Z)
        full = counts > 0
        centres[full] = sums[full] / counts[full, None]
    return centres


def _sparse_ml_encoder_class():
    """Build :class:`SparseMLEncoder` lazily (encoders imports gplvm, gplvm imports us)."""
    from latent_control.encoders import _as_batch, MLEncoder

    class SparseMLEncoder(MLEncoder):
        """
        ``ml`` encoder of a sparse model: the GPLVM's batched LM on the sparse predictor.

        :class:`latent_control.encoders.MLEncoder` evaluates ``mu(z) = k(z, B) W`` on a
        basis B; here B is the M inducing inputs (weights ``alpha`` (M, D), variance
        matrix ``C``), while the starting points are, as in the thesis, the latent
        points of the nearest *training* postures (then the next-nearest ones, the
        ``gp`` estimate and a grid over the latent box of the data for points whose
        residual stays above ``retry_tol + retry_noise * noise``; the same policy as
        MLEncoder).

        Parameters
        ----------
        Z : array (N, Q)
            Training latent points (starting points).
        Yn : array (N, D)
            Normalised training postures (nearest-neighbour search).
        posterior : SparsePosterior
            The fitted sparse predictor.
        **options
            Keyword options of MLEncoder (``max_iter``, ``tol``, ``n_starts``,
            ``retry_starts``, ``retry_tol``, ``retry_noise``, ``grid_starts``,
            ``start_encoder``).

        """

        def __init__(self, Z, Yn, posterior, **options):
            super().__init__(posterior.U, Yn, posterior.alpha, posterior.C,
                             posterior.params, **options)
            self.posterior = posterior
            self.Z_train = np.asarray(Z, dtype=float)
            if self.grid_starts > 0:
                Qd = self.Z_train.shape[1]
                n = max(2, int(round(self.grid_starts ** (1.0 / Qd))))
                axes = [np.linspace(lo, hi, n)
                        for lo, hi in zip(self.Z_train.min(0), self.Z_train.max(0))]
                self._grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, Qd)

        def _retry(self, Yn, Z, res, redo, starts):
            Zr, rr = self._best_of(Yn[redo], starts)
            better = rr < res[redo]
            Z[redo[better]] = Zr[better]
            res[redo[better]] = rr[better]

        def encode(self, Yn, z0=None):
            """
            Encode normalised postures by predictive-likelihood maximisation.

            Parameters
            ----------
            Yn : array (D,) or (M, D)
                Normalised postures.
            z0 : array (M, Q), optional
                Starting points (default: latent points of the nearest training
                postures, with the retries described in the class docstring).

            Returns
            -------
            Z : array (M, Q)

            """
            Yn = _as_batch(Yn, self.Yn.shape[1])
            M, D = Yn.shape
            Q = self.Z_train.shape[1]
            n_train = len(self.Z_train)
            if z0 is not None:
                Z, res = self._best_of(Yn, np.asarray(z0, dtype=float).reshape(M, 1, Q))
            else:
                k = min(self.n_starts, n_train)
                kq = min(k + self.retry_starts, n_train)
                _, idx = self._tree.query(Yn, k=kq)
                idx = np.asarray(idx).reshape(M, kq)
                Z, res = self._best_of(Yn, self.Z_train[idx[:, :k]])
                redo = np.flatnonzero(res / D > self.retry_threshold_)
                if redo.size and (kq > k or self.start_encoder is not None):
                    more = self.Z_train[idx[redo, k:]]
                    if self.start_encoder is not None:
                        zg = np.asarray(self.start_encoder.encode(Yn[redo]), dtype=float)
                        more = np.concatenate([zg[:, None, :], more], axis=1)
                    self._retry(Yn, Z, res, redo, more)
                redo = np.flatnonzero(res / D > self.retry_threshold_)
                if redo.size and len(self._grid):
                    self._retry(Yn, Z, res, redo, self._grid_starts(Yn[redo]))
            self.last_residual_ = res / D
            _, var = self.posterior.predict(Z)
            self.last_objective_ = res / (2.0 * np.maximum(var, 1e-300))
            return Z

        def state(self):
            """Return (header, arrays); the encoder is rebuilt from the model on load."""
            header, arrays = super().state()
            header['type'] = 'SparseMLEncoder'
            return header, arrays

    return SparseMLEncoder


def make_sparse_ml_encoder(Z, Yn, posterior, **options):
    """
    Build the ``ml`` encoder of a sparse model (see ``SparseMLEncoder`` inside).

    Parameters
    ----------
    Z : array (N, Q)
        Training latent points (starting points).
    Yn : array (N, D)
        Normalised training postures.
    posterior : SparsePosterior
        The fitted sparse predictor.
    **options
        Keyword options of :class:`latent_control.encoders.MLEncoder`.

    Returns
    -------
    MLEncoder subclass instance

    """
    global SparseMLEncoder
    if SparseMLEncoder is None:
        SparseMLEncoder = _sparse_ml_encoder_class()
    return SparseMLEncoder(Z, Yn, posterior, **options)


SparseMLEncoder = None


class _SubsetView:
    """The few attributes ``make_bootstrap_encoder`` reads, on a subset of the data."""

    def __init__(self, model, idx):
        self.latent_ = model.latent_[idx]
        self._Yn = model._Yn[idx]
        self.predict_normalised = model.predict_normalised
        self.encoder = model.encoder


class SparseGPLVM(GPLVM):
    """
    GPLVM with M inducing inputs, fitted by maximising Titsias' variational bound.

    Same public API as :class:`latent_control.gplvm.GPLVM` (every keyword of its
    constructor is accepted and means the same: ``init``, ``seed``, ``rng``,
    ``kernel``, ``fixed``, ``latent_prior``, ``inv_lengthscale_prior``, ``normalise``,
    ``unwrap``, ``template_prior``, ``back_constraints``, ``dynamics``, ...), with the
    exact likelihood of eq. 3.8 replaced by the bound of :func:`sparse_bound`. The
    kernel's ``noise`` is the Gaussian noise variance of the bound.

    Parameters
    ----------
    latent_dim : int
        Q.
    n_inducing : int
        M, the number of inducing inputs (default 100; ``min(M, N)`` is used).
    inducing : str or array (M, Q)
        Initial inducing inputs: ``'kmeans'`` (default; k-means++ on the initial
        latent points), ``'subset'`` (a random subset of them) or an array.
    optimise_inducing : bool
        Optimise the inducing inputs with Z and the hyperparameters (default True).
    jitter : float
        Diagonal added to K_uu (default ``DEFAULT_JITTER`` = 1e-5, see there; GPy's
        VarDTC uses 1e-8).
    encoder_points : int
        The ``gp`` and ``gp+ml`` encoders are GP regressions with an N x N kernel; on
        more than ``encoder_points`` postures (default 1000) they are trained on a
        random subset of that size (the ``ml`` and ``ll`` encoders use all points).
    max_dense_init : int
        ``init='mds' | 'isomap' | 'best'`` build N x N matrices; above this N
        (default 5000) they raise ``ValueError`` (use ``'pca'``).
    optimizer_options : dict, optional
        Overrides of the L-BFGS-B options ``maxcor`` (default 10), ``ftol`` (default
        ``tol``), ``gtol`` (default 1e-6), ``maxls``. GPy's defaults are
        ``{'ftol': 1e7 * eps, 'gtol': 1e-5}``.
    warmup : int
        Iterations of the warm-up phase of ``fit`` (default ``WARMUP_ITERS`` = 200,
        at most half of ``max_iter``; 0: one phase, GPy's path), during which the
        hyperparameters in ``warmup_fixed`` stay at their initial values; L-BFGS-B
        then restarts (new curvature memory) with every free hyperparameter.
    warmup_fixed : tuple of str
        Names from ``KernelParams.NAMES`` held during the warm-up (default
        ``WARMUP_FIXED`` = ``('variance', 'lengthscale')``: the latent points unfold
        before the lengthscale shrinks; see ``WARMUP_ITERS`` for the measurements).
        Names in ``fixed`` stay fixed throughout; if nothing is left to free, there is
        no warm-up.
    **settings
        The keyword settings of :class:`latent_control.gplvm.GPLVM`.

    Attributes (after ``fit``, besides those of GPLVM)
    ---------------------------------------------------
    inducing_ : array (M, Q)
        Fitted inducing inputs.
    posterior_ : SparsePosterior
        The optimal q(u) used for prediction.
    warmup_iter_, warmup_fev_ : int
        Iterations and bound evaluations of the warm-up phase (0 without one);
        included in ``n_iter_`` / ``n_fev_``.

    Notes
    -----
    ``log_likelihood(include_priors=False)`` is the bound (a lower bound on the
    exact eq. 3.8 value at the same latent points and hyperparameters);
    ``include_priors=True`` adds the log priors exactly as GPLVM does. ``decode``
    returns the mean of the optimal variational posterior and the variance of the
    noise-free latent function in normalised units. Per ``fit`` iteration the cost
    is O(N M^2 + N M D) time and O(N M + N D) memory.

    """

    def __init__(self, latent_dim=2, *, n_inducing=100, inducing='kmeans',
                 optimise_inducing=True, jitter=DEFAULT_JITTER, encoder_points=1000,
                 max_dense_init=5000, optimizer_options=None, warmup=WARMUP_ITERS,
                 warmup_fixed=WARMUP_FIXED, **settings):
        super().__init__(latent_dim, **settings)
        if isinstance(n_inducing, bool) or not isinstance(n_inducing, numbers.Integral) \
                or n_inducing < 1:
            raise ValueError(f'n_inducing must be a positive int, got {n_inducing!r}')
        self.n_inducing = int(n_inducing)
        if isinstance(inducing, str):
            if inducing not in ('kmeans', 'subset'):
                raise ValueError("inducing must be 'kmeans', 'subset' or an (M, Q) array, "
                                 f'got {inducing!r}')
        else:
            inducing = np.array(inducing, dtype=float)
            if inducing.ndim != 2 or inducing.shape[1] != self.latent_dim \
                    or not np.all(np.isfinite(inducing)):
                raise ValueError(f'inducing array must be finite with shape (M, Q) = (M, '
                                 f'{self.latent_dim}), got {inducing.shape}')
        self.inducing = inducing
        self.optimise_inducing = bool(optimise_inducing)
        jitter = float(jitter)
        if not np.isfinite(jitter) or jitter < 0:
            raise ValueError(f'jitter must be a finite float >= 0, got {jitter}')
        self.jitter = jitter
        self.encoder_points = int(encoder_points)
        if self.encoder_points < 3:
            raise ValueError(f'encoder_points must be >= 3, got {encoder_points}')
        self.max_dense_init = int(max_dense_init)
        allowed = ('maxcor', 'ftol', 'gtol', 'maxls')
        opts = dict(optimizer_options or {})
        for key in opts:
            if key not in allowed:
                raise ValueError(f'optimizer_options keys must be in {allowed}, got {key!r}')
        self.optimizer_options = opts
        if isinstance(warmup, bool) or not isinstance(warmup, numbers.Integral) or warmup < 0:
            raise ValueError(f'warmup must be an int >= 0, got {warmup!r}')
        self.warmup = int(warmup)
        self.warmup_fixed = KernelParams.check_names(warmup_fixed, 'warmup_fixed')

    def settings(self):
        """Return the constructor settings as a JSON-serialisable dict."""
        s = super().settings()
        s.update({'n_inducing': self.n_inducing,
                  'inducing': self.inducing if isinstance(self.inducing, str) else 'array',
                  'optimise_inducing': self.optimise_inducing, 'jitter': self.jitter,
                  'encoder_points': self.encoder_points,
                  'max_dense_init': self.max_dense_init,
                  'optimizer_options': self.optimizer_options,
                  'warmup': self.warmup, 'warmup_fixed': list(self.warmup_fixed)})
        return s

    # ------------------------------------------------------------------ objective
    def _unpack(self, x):
        n_lat = self._n_latent_params
        lat = x[:n_lat]
        n_u = self._n_u_params
        if n_u:
            U = x[n_lat:n_lat + n_u].reshape(-1, self.latent_dim)
        else:
            U = self._U0
        theta, self._chain = self._opt_to_hyper(x[n_lat + n_u:])
        if self._param is None:
            Z = lat.reshape(-1, self.latent_dim)
        else:
            Z = np.asarray(self._param.latent(lat), dtype=float)
        return lat, Z, U, theta

    def _sparse_terms(self, Z, U, theta):
        """Return (-bound, prior term, dZ, dU, dtheta) of the objective to minimise."""
        params = KernelParams.from_log(theta)
        F, dZ, dU, dlog = sparse_bound(None, Z, U, params, jitter=self.jitter,
                                       workspace=self._ws)
        nll = -F
        dZ = -dZ
        dU = -dU
        dlog = -dlog
        prior = self._prior_terms(Z, theta[1], dZ, dlog)
        return nll, prior, dZ, dU, dlog

    def _fun(self, x):
        lat, Z, U, theta = self._unpack(x)
        try:
            # line searches probe wild points: overflow there just makes f non-finite
            with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
                nll, prior, dZ, dU, dlog = self._sparse_terms(Z, U, theta)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            self._n_failures += 1
            return 1e300, np.zeros_like(x)
        f = nll + prior
        if not np.isfinite(f):
            self._n_failures += 1
            return 1e300, np.zeros_like(x)
        g = self._grad_buf
        n_lat = self._n_latent_params
        if self._param is None:
            g[:n_lat] = dZ.ravel()
        else:
            g[:n_lat] = np.asarray(self._param.grad(lat, dZ), dtype=float).ravel()
        n_u = self._n_u_params
        if n_u:
            g[n_lat:n_lat + n_u] = dU.ravel()
        g[n_lat + n_u:] = dlog[self._free] * self._chain
        return f, g.copy()

    # ------------------------------------------------------------------ fitting
    def fit(self, Y, sequences=None, max_iter=None, *, max_fun=None):
        """
        Fit latent points, inducing inputs and hyperparameters (bound maximisation).

        Arguments and return value as :meth:`latent_control.gplvm.GPLVM.fit` (``Y``
        (N, D), ``sequences`` (N,) or None, ``max_iter``, ``max_fun``; returns self),
        except that ``max_iter=None`` (default) is :func:`default_max_iter` (N):
        2,000 iterations up to N = 1,000, then fewer, 500 from N = 4,000 (an
        iteration costs O(N M^2), a quarter or less of the full GPLVM's). The first
        ``min(warmup, max_iter // 2)`` of them hold the ``warmup_fixed``
        hyperparameters at their initial values (``warmup_iter_``); the rest optimise
        everything, from where the warm-up stopped (also when it stopped early on its
        tolerance).
        """
        data = self._fit_data(Y, sequences, 0 if max_iter is None else max_iter)
        if max_iter is None:
            max_iter = default_max_iter(data[0].shape[0])
        if isinstance(self.init, str) and self.init == 'best':
            return self._fit_best(Y, data[3], max_iter, max_fun)
        t0 = time.perf_counter()
        Yn, sequences = self._store_fit_data(*data)
        self._YYT = None
        Z0, lat0 = self._initial_point(self.init, Yn, sequences)
        U0 = self._initial_inducing(Z0)
        self._U0 = U0
        self._ws = BoundWorkspace(Yn, U0.shape[0], self.latent_dim)
        self._n_u_params = U0.size if self.optimise_inducing else 0
        self._theta0 = self.kernel.to_log()
        self._free = self._free_mask()
        self._floor = np.zeros(4)
        self._floor[3] = min(self.min_noise, 0.5 * self.kernel.noise)
        self._reset_fit_state()
        self.warmup_iter_ = 0
        self.warmup_fev_ = 0
        free = self._free.copy()
        theta = self._theta0.copy()
        lat, U = lat0, U0
        warm = free & ~np.isin(KernelParams.NAMES, self.warmup_fixed)
        n_warm = min(self.warmup, max_iter // 2) if np.any(warm != free) else 0
        if n_warm:
            # phase 1 (WARMUP_ITERS): the latent points move before the kernel shrinks
            res = self._run_phase(self._phase_vector(lat, U, theta, warm), n_warm, max_fun)
            lat, _, U, theta = self._unpack(res.x)
            self.warmup_iter_ = int(res.nit)
            self.warmup_fev_ = int(res.nfev)
        x = self._phase_vector(lat, U, theta, free)
        if max_iter - self.n_iter_ > 0:
            x = self._run_phase(x, max_iter - self.n_iter_, max_fun).x
        lat, Z, U, theta = self._unpack(x)
        self._latent_params = np.array(lat, dtype=float)
        self.latent_ = np.array(Z, dtype=float)
        self.inducing_ = np.array(U, dtype=float)
        self.kernel_ = KernelParams.from_log(theta)
        self._finalise()
        self.fit_time_ = time.perf_counter() - t0
        return self

    def _phase_vector(self, lat, U, theta, free):
        """Set the free-hyperparameter mask and fixed values; return the optimiser vector."""
        self._free = np.array(free, dtype=bool)
        self._theta0 = np.array(theta, dtype=float)
        parts = [np.ravel(lat)]
        if self.optimise_inducing:
            parts.append(np.ravel(U))
        x = np.concatenate(parts + [self._hyper_to_opt(self._theta0)])
        self._grad_buf = np.empty_like(x)
        return x

    def _run_phase(self, x0, max_iter, max_fun):
        """Run L-BFGS-B for at most ``max_iter`` iterations; add to n_iter_ / n_fev_."""
        used = self.n_fev_
        if max_fun is None:
            max_fun = max(15000, 2 * max_iter)
        else:
            max_fun = max(int(max_fun) - used, 1)
        opts = {'maxiter': int(max_iter), 'ftol': self.tol, 'gtol': 1e-6,
                'maxfun': int(max_fun), 'maxcor': 10}
        opts.update(self.optimizer_options)
        res = minimize(self._fun, x0, jac=True, method='L-BFGS-B', options=opts)
        self.n_iter_ += int(res.nit)
        self.n_fev_ += int(res.nfev)
        msg = res.message.decode() if isinstance(res.message, bytes) else str(res.message)
        self.message_ = msg
        self.converged_ = bool(res.success)
        return res

    def _check_fit_data(self, Yn):
        """Refuse the N x N initialisations (mds, isomap, best) above max_dense_init."""
        N = Yn.shape[0]
        dense = (self.init in ('mds', 'isomap', 'best')) if isinstance(self.init, str) \
            else False
        if dense and N > self.max_dense_init:
            raise ValueError(f'init={self.init!r} needs N x N matrices; N = {N} exceeds '
                             f"max_dense_init = {self.max_dense_init}: use init='pca'")

    def _initial_inducing(self, Z0):
        Q = self.latent_dim
        if isinstance(self.inducing, np.ndarray):
            U0 = self.inducing.copy()
            if U0.shape[1] != Q:
                raise ValueError(f'inducing array must have Q = {Q} columns, got {U0.shape}')
            return U0
        M = min(self.n_inducing, Z0.shape[0])
        if self.inducing == 'subset':
            idx = np.sort(self._rng.choice(Z0.shape[0], size=M, replace=False))
            return Z0[idx].copy()
        return kmeans_inducing(Z0, M, rng=self._rng)

    def _finalise(self):
        """Evaluate the bound and build the prediction state at the fitted point."""
        if getattr(self, '_ws', None) is None:
            self._ws = BoundWorkspace(self._Yn, self.inducing_.shape[0], self.latent_dim)
        if getattr(self, '_priors', None) is None:
            self._priors = self._build_priors(self._Yn, self.sequences_)
        nll, prior, _, _, _ = self._sparse_terms(self.latent_, self.inducing_,
                                                 self.kernel_.to_log())
        self._nll = nll
        self._prior_value = prior
        self.jitter_ = self.jitter
        self._ws = None                        # release the (N, M) buffers
        self.posterior_ = sparse_posterior(self._Yn, self.latent_, self.inducing_,
                                           self.kernel_, jitter=self.jitter)
        self._set_sparse_state()
        self._encoders = {}
        self._fitted = True

    def _set_sparse_state(self):
        post = self.posterior_
        p = self.kernel_
        self._alpha = post.alpha                   # (M, D) normalised units
        self._alpha_y = post.alpha * self.scale_   # Y units
        self._C = post.C
        self._U = post.U
        self._Ut = np.ascontiguousarray(post.U.T)
        self._Usq = np.einsum('ij,ij->i', post.U, post.U)
        self._half_inv_l2 = -0.5 / p.lengthscale ** 2
        self._kss = p.variance + p.bias
        self._mean_y = self.mean_ + p.bias * self._alpha_y.sum(axis=0)
        self._mean_n = p.bias * self._alpha.sum(axis=0)

    # ------------------------------------------------------------------ decoding
    def _kse_u(self, Z):
        """SE part of k(Z, U), (M*, M)."""
        d2 = se_rows(Z, self._Ut, self._Usq, self._half_inv_l2)
        d2 *= self.kernel_.variance
        return d2

    def _var(self, kse):
        ks = kse + self.kernel_.bias
        var = self._kss - np.einsum('ij,ij->i', ks @ self._C, ks)
        np.maximum(var, 0.0, out=var)
        return var

    # hooks of GPLVM.decode / decode_with_grad / predict_normalised: the predictor's
    # basis is the inducing inputs
    def _basis_points(self):
        """Return the inducing inputs U (M, Q)."""
        return self._U

    def _kse_basis(self, Z):
        """SE part of k(Z, U), (M*, M)."""
        return self._kse_u(Z)

    def _apply_var_matrix(self, ks):
        """``C ks`` for one kernel row ks (M,) (predictive variance ``k** - ks C ks``)."""
        return self._C @ ks

    # ------------------------------------------------------------------ encoding
    def _encoder_subset(self):
        N = self.latent_.shape[0]
        if N <= self.encoder_points:
            return np.arange(N)
        rng = np.random.default_rng(0 if self.seed is None else self.seed)
        return np.sort(rng.choice(N, size=self.encoder_points, replace=False))

    def _ml_encoder(self, use_gp_start=True, **opts):
        start = self.encoder('gp') if use_gp_start else None
        return make_sparse_ml_encoder(self.latent_, self._Yn, self.posterior_,
                                      start_encoder=start, **opts)

    def encoder(self, method='gp'):
        """Return the (cached) encoder object for ``method`` (see ``encode``)."""
        self._check_fitted()
        if method not in ENCODERS:
            raise ValueError(f'method must be one of {ENCODERS}, got {method!r}')
        enc = self._encoders.get(method)
        if enc is not None:
            return enc
        from latent_control import encoders
        opts = dict(self.encoder_options.get(method, {}))
        if method == 'bc':
            if self._param is None:
                raise ValueError("method='bc' needs a model fitted with back_constraints")
            enc = encoders.BackConstraintEncoder(self._param, self._latent_params)
        elif method == 'gp':
            idx = self._encoder_subset()
            enc = encoders.GPEncoder(self._Yn[idx], self.latent_[idx], **opts)
        elif method == 'ml':
            enc = self._ml_encoder(**opts)
        elif method == 'll':
            enc = encoders.LLEncoder(self._Yn, self.latent_, **opts)
        else:
            ml = self._ml_encoder(**opts.pop('ml_options', {}))
            view = _SubsetView(self, self._encoder_subset())
            enc = encoders.make_bootstrap_encoder(view, ml, rng=self._rng, **opts)
        self._encoders[method] = enc
        return enc

    # ------------------------------------------------------------------ persistence
    _FILE_KIND = FORMAT_KIND
    _FILE_LABEL = 'sparse GPLVM'

    def _state(self):
        header, arrays = self._state_common()
        arrays.update({'inducing': self.inducing_, 'alpha': self._alpha, 'C': self._C})
        return header, arrays

    def save(self, path, metadata=None):
        """
        Write the fitted model (and every encoder built so far) to ``path``.

        :mod:`latent_control.model_file` kind ``'sparse_gplvm'`` (version 1): header
        keys ``class``, ``settings``, ``kernel``, ``fit``, ``has_sequences``,
        ``encoders``, ``metadata``; arrays ``latent`` (N, Q), ``inducing`` (M, Q),
        ``Yn`` (N, D), ``mean``/``scale`` (D,), ``alpha`` (M, D), ``C`` (M, M),
        ``latent_params``, optional ``sequences`` (N,) and ``encoder.<method>.<name>``.
        No N x N array. ``metadata`` (a JSON-serialisable dict, e.g.
        ``{'joint_names': [...]}``) is stored and becomes ``metadata_``, as in
        :meth:`latent_control.gplvm.GPLVM.save`.
        """
        super().save(path, metadata)

    @classmethod
    def _from_state(cls, header, arrays):
        init, s = cls._settings_from_header(header)
        inducing = s.pop('inducing')
        U = np.asarray(arrays['inducing'], dtype=float)
        model = cls(inducing=inducing if inducing != 'array' else U, **s)
        model._restore_common(init, header, arrays)
        Q = model.latent_dim
        D = model._Yn.shape[1]
        if U.ndim != 2 or U.shape[1] != Q:
            raise ValueError('latent/inducing/Yn shapes do not match the settings')
        M = U.shape[0]
        alpha = np.asarray(arrays['alpha'], dtype=float)
        C = np.asarray(arrays['C'], dtype=float)
        if alpha.shape != (M, D) or C.shape != (M, M):
            raise ValueError('alpha/C shapes do not match the inducing inputs')
        model.inducing_ = U
        model._YYT = None
        model.jitter_ = model.jitter
        model.posterior_ = SparsePosterior(U, model.kernel_, alpha, C)
        model._set_sparse_state()

        def build(name, h, a):
            if h.get('type') != 'SparseMLEncoder':
                return None
            return model._ml_encoder(
                use_gp_start=h.get('gp_start', True), max_iter=h['max_iter'],
                tol=h['tol'], n_starts=h['n_starts'], retry_starts=h['retry_starts'],
                retry_tol=h['retry_tol'], retry_noise=h.get('retry_noise', 0.0),
                grid_starts=h['grid_starts'], grid_refine=h.get('grid_refine', h['grid_starts']))

        model._restore_encoders(header, arrays, build)
        return model


def default_max_iter(n_points):
    """
    Return the default L-BFGS-B iteration limit of a sparse fit to ``n_points`` postures.

    A sparse iteration costs O(N M^2), so a fixed budget of ``FIT_BUDGET`` point
    iterations keeps the default fit time about constant in N.

    Parameters
    ----------
    n_points : int
        Number of postures N to be fitted.

    Returns
    -------
    int
        ``FIT_BUDGET // N`` clipped to [``MIN_DEFAULT_ITER``, ``MAX_DEFAULT_ITER``]
        = [500, 2000].

    """
    n = max(int(n_points), 1)
    return int(min(MAX_DEFAULT_ITER, max(MIN_DEFAULT_ITER, FIT_BUDGET // n)))


def make_gplvm(latent_dim=2, *, n_points=None, sparse=None, **settings):
    """
    Build the exact GPLVM or the sparse model, by choice or by data size.

    Parameters
    ----------
    latent_dim : int
        Q.
    n_points : int, optional
        N of the data to be fitted; with ``sparse=None`` the sparse model is chosen
        for ``N > SPARSE_ABOVE`` (2,000: the exact model's O(N^3) iteration takes
        about 1 s there and its N x N matrices 32 MB each).
    sparse : None, bool or dict
        None: automatic by ``n_points`` (exact when unknown); False: exact;
        True or a dict of :class:`SparseGPLVM` settings (e.g. ``{'n_inducing': 50}``):
        sparse.
    **settings
        Keyword settings shared by both classes.

    Returns
    -------
    GPLVM or SparseGPLVM
        Unfitted.

    """
    if sparse is None:
        sparse = n_points is not None and int(n_points) > SPARSE_ABOVE
    if sparse is False:
        return GPLVM(latent_dim, **settings)
    opts = {} if sparse is True else dict(sparse)
    return SparseGPLVM(latent_dim, **settings, **opts)
