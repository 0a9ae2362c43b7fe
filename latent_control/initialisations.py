"""
Initial latent points for the GPLVM (thesis ch. 2.3.2, 3.1-3.4, appendix A).

One entry point, :func:`initialise`, dispatches on the method name:

``'pca'``
    Probabilistic-PCA latent points, ``Z = Y U L^(-1/2)`` (appendix A, eq. A.2):
    the projections on the leading eigenvectors ``U`` of the sample covariance
    ``S_D = Y^T Y / N`` scaled by their eigenvalues ``L`` so that every latent
    dimension has mean 0 and standard deviation 1 (population std, 1/N).
``'random'``
    Independent random points (``distribution='normal'``: N(0, scale^2 I), or
    ``'uniform'``: U[-scale, scale]^Q).
``'lines'``
    Parallel diagonal lines, one per sequence (thesis L318): the points of the
    n-th sequence lie in order on the n-th line; neighbouring lines are
    ``length / 10`` apart.

The other methods (``'mds'``, ``'isomap'``) are documented in their functions.
``Y`` is expected already normalised (centred, unit std per column) as the GPLVM
does before it initialises; every method returns an ``(N, Q)`` array.
"""

import numbers

import numpy as np

METHODS = ('pca', 'mds', 'isomap', 'random', 'lines')


def as_rng(rng):
    """
    Return a numpy Generator for an injected ``rng`` argument.

    Parameters
    ----------
    rng : numpy.random.Generator, int or None
        A Generator (returned as is), an int seed, or None (seed 0).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    ValueError
        If ``rng`` is of another type.

    """
    if rng is None:
        return np.random.default_rng(0)
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, numbers.Integral):
        return np.random.default_rng(int(rng))
    raise ValueError(f'rng must be a numpy.random.Generator, an int seed or None, '
                     f'got {type(rng).__name__}')


def _check_data(Y, latent_dim):
    """Validate ``Y`` (N, D) and ``latent_dim``; return float array and Q."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise ValueError(f'Y must be a 2-D array (N, D), got shape {Y.shape}')
    if Y.shape[0] < 2 or Y.shape[1] < 1:
        raise ValueError(f'Y must have at least 2 rows and 1 column (N, D), got shape '
                         f'{Y.shape}')
    if not np.all(np.isfinite(Y)):
        raise ValueError('Y must contain only finite values (no NaN or inf)')
    if isinstance(latent_dim, bool) or not isinstance(latent_dim, numbers.Integral):
        raise ValueError(f'latent_dim must be a positive int, got {latent_dim!r}')
    latent_dim = int(latent_dim)
    if latent_dim < 1:
        raise ValueError(f'latent_dim must be >= 1, got {latent_dim}')
    if latent_dim >= Y.shape[0]:
        raise ValueError(f'latent_dim must be smaller than the number of points N = '
                         f'{Y.shape[0]}, got {latent_dim}')
    return Y, latent_dim


def _check_sequences(sequences, n_points):
    """Validate ``sequences`` (N,) integer labels; ``None`` passes through."""
    if sequences is None:
        return None
    seq = np.asarray(sequences)
    if seq.shape != (n_points,):
        raise ValueError(f'sequences must have shape ({n_points},) (one label per row of '
                         f'Y), got {seq.shape}')
    if seq.dtype.kind not in 'iu':
        if seq.dtype.kind == 'f' and np.all(np.isfinite(seq)) and np.all(seq == np.round(seq)):
            seq = seq.astype(int)
        else:
            raise ValueError('sequences must contain integer labels')
    return seq


def _check_scale(scale):
    """Validate the ``scale`` option ('unit' or None) of :func:`mds` and :func:`isomap`."""
    if scale not in ('unit', None):
        raise ValueError(f"scale must be 'unit' or None, got {scale!r}")


def _unit_rms(Z):
    """
    Rescale latent configurations to a root-mean-square coordinate of 1.

    Parameters
    ----------
    Z : ndarray, shape (..., N, Q)
        One configuration or a stack of them.

    Returns
    -------
    ndarray, shape (..., N, Q)
        Every (N, Q) configuration divided by its RMS over all its coordinates
        (left as it is when that RMS is zero).

    """
    rms = np.sqrt(np.mean(Z ** 2, axis=(-2, -1), keepdims=True))
    return Z / np.where(rms > 0, rms, 1.0)


def pca(Y, latent_dim, *, centre=True, eps=1e-12):
    """
    Probabilistic-PCA latent points with unit std per dimension (appendix A).

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Data (normalised; centred again here unless ``centre=False``).
    latent_dim : int
        Q, at most D.
    centre : bool
        Subtract the column means first (appendix A assumes centred data).
    eps : float
        Eigenvalues below ``eps * largest`` are treated as zero: those latent
        dimensions (rank-deficient data) are returned as zeros.

    Returns
    -------
    Z : ndarray, shape (N, Q)
        ``Y U L^(-1/2)`` with ``U``, ``L`` the Q leading eigenvectors and
        eigenvalues of ``S_D = Y^T Y / N``; each column has mean 0 and population
        standard deviation 1. Signs are fixed so that the largest-magnitude entry
        of each eigenvector is positive (deterministic output).

    """
    Y, latent_dim = _check_data(Y, latent_dim)
    n_points, dim = Y.shape
    if latent_dim > dim:
        raise ValueError(f'latent_dim must be <= D = {dim} for pca, got {latent_dim}')
    if centre:
        Y = Y - Y.mean(axis=0)
    cov = Y.T @ Y / n_points
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1][:latent_dim]
    evals = evals[order]
    evecs = evecs[:, order]
    idx = np.argmax(np.abs(evecs), axis=0)
    signs = np.sign(evecs[idx, np.arange(latent_dim)])
    signs[signs == 0] = 1.0
    evecs = evecs * signs
    top = max(float(evals[0]), 0.0) if evals.size else 0.0
    keep = evals > eps * max(top, np.finfo(float).tiny)
    scale = np.zeros(latent_dim)
    scale[keep] = 1.0 / np.sqrt(evals[keep])
    return (Y @ evecs) * scale


def random(Y, latent_dim, *, rng=None, distribution='normal', scale=1.0):
    """
    Random latent points.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Data (only its number of rows is used).
    latent_dim : int
        Q.
    rng : numpy.random.Generator or int or None
        Random source (``None`` means seed 0).
    distribution : {'normal', 'uniform'}
        N(0, scale^2 I) or U[-scale, scale]^Q (the thesis used uniform points, L318).
    scale : float
        Standard deviation (normal) or half-width (uniform), > 0.

    Returns
    -------
    Z : ndarray, shape (N, Q)

    """
    Y, latent_dim = _check_data(Y, latent_dim)
    rng = as_rng(rng)
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f'scale must be a positive finite float, got {scale!r}')
    shape = (Y.shape[0], latent_dim)
    if distribution == 'normal':
        return scale * rng.standard_normal(shape)
    if distribution == 'uniform':
        return rng.uniform(-scale, scale, size=shape)
    raise ValueError(f"distribution must be 'normal' or 'uniform', got {distribution!r}")


def lines(Y, latent_dim, *, sequences=None, length_to_spacing=10.0, std=1.0):
    """
    Parallel diagonal lines, one per sequence (thesis ch. 2.3.2, L318).

    The points of each sequence lie, in the order of their rows in ``Y``, equally
    spaced on a line along the diagonal ``(1, ..., 1) / sqrt(Q)``. Lines are
    stacked along ``(1, -1, 0, ...) / sqrt(2)`` at a spacing of
    ``length / length_to_spacing``. For Q = 1 the lines are laid end to end,
    separated by the same spacing. Sequences are ordered by their sorted labels.
    Finally the whole configuration is centred and scaled by one common factor so
    that its root-mean-square per latent dimension is ``std``.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Data (only N is used).
    latent_dim : int
        Q.
    sequences : array_like of int, shape (N,), optional
        Sequence label of each row; ``None`` means one sequence.
    length_to_spacing : float
        Line length divided by the distance between neighbouring lines (10 in the
        thesis).
    std : float
        Target root-mean-square per latent dimension after scaling.

    Returns
    -------
    Z : ndarray, shape (N, Q)

    """
    Y, latent_dim = _check_data(Y, latent_dim)
    n_points = Y.shape[0]
    seq = _check_sequences(sequences, n_points)
    if seq is None:
        seq = np.zeros(n_points, dtype=int)
    if not (np.isfinite(length_to_spacing) and length_to_spacing > 0):
        raise ValueError(f'length_to_spacing must be a positive float, got '
                         f'{length_to_spacing!r}')
    if not (np.isfinite(std) and std > 0):
        raise ValueError(f'std must be a positive float, got {std!r}')
    length = 1.0
    spacing = length / length_to_spacing
    labels = np.unique(seq)
    along = np.zeros(n_points)
    across = np.zeros(n_points)
    for n, label in enumerate(labels):
        rows = np.flatnonzero(seq == label)
        if rows.size == 1:
            t = np.array([0.5])
        else:
            t = np.linspace(0.0, 1.0, rows.size)
        along[rows] = length * t
        across[rows] = n * spacing
    Z = np.zeros((n_points, latent_dim))
    if latent_dim == 1:
        index = across / spacing                       # sequence number
        Z[:, 0] = along + index * (length + spacing)    # end to end, one gap apart
    else:
        diag = np.ones(latent_dim) / np.sqrt(latent_dim)
        perp = np.zeros(latent_dim)
        perp[0], perp[1] = 1.0 / np.sqrt(2.0), -1.0 / np.sqrt(2.0)
        Z = np.outer(along, diag) + np.outer(across, perp)
    Z -= Z.mean(axis=0)
    rms = np.sqrt(np.mean(Z ** 2))
    if rms > 0:
        Z *= std / rms
    return Z


def initialise(method, Y, latent_dim, *, sequences=None, rng=None, **opts):
    """
    Compute initial latent points for a GPLVM.

    Parameters
    ----------
    method : {'pca', 'mds', 'isomap', 'random', 'lines'}
        Initialisation method (see the module docstring and the functions
        :func:`pca`, :func:`mds`, :func:`isomap`, :func:`random`, :func:`lines`
        for the options each accepts in ``**opts``).
    Y : array_like, shape (N, D)
        Normalised data.
    latent_dim : int
        Q (1 <= Q < N; Q <= D for pca).
    sequences : array_like of int, shape (N,), optional
        Sequence label per row (used by 'lines'; checked for every method).
    rng : numpy.random.Generator or int or None
        Random source for 'random' and 'mds' (``None`` means seed 0).
    **opts
        Method-specific keyword options. An option named after a method with a
        dict value (e.g. ``mds={'n_starts': 50}, isomap={'n_neighbors': 8}``)
        applies to that method only and is ignored by the others, so one options
        dict can serve several methods (the GPLVM's ``init='best'``).

    Returns
    -------
    Z : ndarray, shape (N, Q)
        Initial latent points.

    """
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
    per_method = {m: opts.pop(m) for m in METHODS if m in opts}
    for m, value in per_method.items():
        if not isinstance(value, dict):
            raise ValueError(f'option {m!r} must be a dict of options for that method, got '
                             f'{type(value).__name__}')
    opts.update(per_method.get(method, {}))
    Y, latent_dim = _check_data(Y, latent_dim)
    _check_sequences(sequences, Y.shape[0])
    if method == 'pca':
        return pca(Y, latent_dim, **opts)
    if method == 'random':
        return random(Y, latent_dim, rng=rng, **opts)
    if method == 'lines':
        return lines(Y, latent_dim, sequences=sequences, **opts)
    if method == 'mds':
        return mds(Y, latent_dim, rng=rng, **opts)
    return isomap(Y, latent_dim, **opts)


# --------------------------------------------------------------------------------------
# GPLVM likelihood used to select among candidate initialisations
# --------------------------------------------------------------------------------------

def gplvm_log_likelihood(Z, Y, *, kernel=None, latent_prior=True):
    """
    GPLVM log-likelihood of latent points ``Z`` for data ``Y`` (eq. 3.8).

    ``L = -DN/2 log 2pi - D/2 log|K| - 1/2 tr(K^-1 Y Y^T)`` with the SE + bias +
    white kernel of :mod:`latent_control.kernels`, plus (``latent_prior=True``)
    ``sum_i log N(z_i | 0, I)``. Hyperparameters are held fixed; this is the
    score used to pick among candidate initialisations (thesis 3.4.3).

    Parameters
    ----------
    Z : array_like, shape (N, Q)
        Latent points.
    Y : array_like, shape (N, D)
        Data (used as given: no normalisation here).
    kernel : latent_control.kernels.KernelParams or dict, optional
        Hyperparameters (dict keys: variance, lengthscale, bias, noise); default
        ``KernelParams()`` (variance 1, lengthscale 1, bias 0.135, noise 0.01).
    latent_prior : bool
        Include the N(0, I) latent prior.

    Returns
    -------
    float
        Log-likelihood (nats); ``-inf`` if K is numerically singular.

    """
    from scipy.linalg import cho_factor, cho_solve

    from latent_control.kernels import kernel_matrix
    Z = np.asarray(Z, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if Z.ndim != 2 or Y.ndim != 2 or Z.shape[0] != Y.shape[0]:
        raise ValueError(f'Z (N, Q) and Y (N, D) must be 2-D with equal N, got {Z.shape} '
                         f'and {Y.shape}')
    params = _kernel_params(kernel)
    n_points, dim = Y.shape
    K = kernel_matrix(Z, params)
    jitter = 0.0
    for _ in range(6):
        try:
            factor = cho_factor(K + jitter * np.eye(n_points), lower=True)
            break
        except np.linalg.LinAlgError:
            jitter = 1e-8 * np.mean(np.diag(K)) if jitter == 0.0 else 10.0 * jitter
    else:
        return -np.inf
    logdet = 2.0 * np.sum(np.log(np.diag(factor[0])))
    alpha = cho_solve(factor, Y)
    value = (-0.5 * dim * n_points * np.log(2.0 * np.pi) - 0.5 * dim * logdet
             - 0.5 * np.sum(Y * alpha))
    if latent_prior:
        value += -0.5 * np.sum(Z ** 2) - 0.5 * Z.size * np.log(2.0 * np.pi)
    return float(value)


def _kernel_params(kernel):
    from latent_control.kernels import KernelParams
    if kernel is None:
        return KernelParams()
    if isinstance(kernel, KernelParams):
        return kernel
    if isinstance(kernel, dict):
        unknown = set(kernel) - set(KernelParams.NAMES)
        if unknown:
            raise ValueError(f'kernel has unknown keys {sorted(unknown)}; expected a subset '
                             f'of {KernelParams.NAMES}')
        return KernelParams(**{k: float(v) for k, v in kernel.items()})
    raise ValueError(f'kernel must be a KernelParams, a dict or None, got '
                     f'{type(kernel).__name__}')


def _make_score(Y, score, kernel, latent_prior=True):
    if score is not None:
        if not callable(score):
            raise ValueError('score must be a callable Z (N, Q) -> float')
        return score
    params = _kernel_params(kernel)
    return lambda Z: gplvm_log_likelihood(Z, Y, kernel=params, latent_prior=latent_prior)


# --------------------------------------------------------------------------------------
# GPLVM-MDS (thesis 3.1.3-3.2.1)
# --------------------------------------------------------------------------------------

def mds_dissimilarities(Y, *, lengthscale=1.0):
    """
    Latent-space distances implied by the data under the SE kernel (eq. 3.13-3.14).

    ``S_N = Y Y^T / D``; correlations ``r_ij = s_ij / sqrt(s_ii s_jj)``;
    ``d_ij = sqrt(-2 l^2 log r_ij)`` where ``r_ij > 0`` and missing (weight 0)
    where ``r_ij <= 0`` (the SE kernel has no distance for them, 3.1.3). Rows with
    ``s_ii = 0`` (a posture exactly at the data mean) have no correlations: all
    their entries are missing.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Data, used as given (the GPLVM's normalised data).
    lengthscale : float
        SE lengthscale ``l`` the distances are expressed in. GPLVM-MDS assumes the
        kernel with variance 1 and no noise, so the configuration it returns has
        the scale that matches this lengthscale (the true one in the thesis's
        synthetic experiments, the GPLVM's initial ``l = 1`` on motion data).

    Returns
    -------
    d : ndarray, shape (N, N)
        Target distances (0 where missing and on the diagonal).
    w : ndarray, shape (N, N)
        Weights: 1 observed, 0 missing; zero diagonal.

    """
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape[0] < 2:
        raise ValueError(f'Y must be a 2-D array (N, D) with N >= 2, got shape {Y.shape}')
    if not np.all(np.isfinite(Y)):
        raise ValueError('Y must contain only finite values (no NaN or inf)')
    if not (np.isfinite(lengthscale) and lengthscale > 0):
        raise ValueError(f'lengthscale must be a positive float, got {lengthscale!r}')
    return _gram_dissimilarities(Y @ Y.T / Y.shape[1], lengthscale)


def _gram_dissimilarities(S, lengthscale):
    """Distances and weights of :func:`mds_dissimilarities` from ``S = Y Y^T / D``."""
    s = np.diag(S).copy()
    ok = s > 1e-12 * max(float(s.max()), np.finfo(float).tiny)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = S / np.sqrt(np.outer(s, s))
    r[~(ok[:, None] & ok[None, :])] = 0.0
    np.minimum(r, 1.0, out=r)
    w = (r > 0).astype(float)
    np.fill_diagonal(w, 0.0)
    d = np.zeros_like(S)
    mask = w > 0
    d[mask] = np.sqrt(np.maximum(-2.0 * lengthscale ** 2 * np.log(r[mask]), 0.0))
    return d, w


def stress(Z, d, w):
    """
    Weighted Stress of a configuration (thesis eq. 3.15).

    ``Stress = sqrt( sum_ij w_ij (d_ij - |z_i - z_j|)^2 / sum_ij w_ij d_ij^2 )``.

    Parameters
    ----------
    Z : array_like, shape (N, Q) or (R, N, Q)
        One configuration or a stack of R.
    d, w : array_like, shape (N, N)
        Target distances and weights (symmetric, zero diagonal).

    Returns
    -------
    float or ndarray, shape (R,)

    """
    value, _ = stress_squared_and_grad(Z, d, w)
    return np.sqrt(value)


def stress_squared_and_grad(Z, d, w):
    """
    Squared Stress and its gradient with respect to the latent points.

    ``E = sum_{i<j} w_ij (d_ij - e_ij)^2 / sum_{i<j} w_ij d_ij^2`` with
    ``e_ij = |z_i - z_j|``, and
    ``dE/dz_i = 2 / den * sum_j w_ij (1 - d_ij / e_ij) (z_i - z_j)``
    (coincident points contribute 0, a subgradient).

    Parameters
    ----------
    Z : array_like, shape (N, Q) or (R, N, Q)
        Configuration(s); a stack is evaluated as R independent problems.
    d, w : array_like, shape (N, N)
        Target distances and weights (symmetric, zero diagonal).

    Returns
    -------
    E : float or ndarray, shape (R,)
        Squared Stress per configuration.
    G : ndarray, same shape as Z
        Gradient of E.

    """
    Z = np.asarray(Z, dtype=float)
    single = Z.ndim == 2
    if single:
        Z = Z[None]
    if Z.ndim != 3:
        raise ValueError(f'Z must have shape (N, Q) or (R, N, Q), got {Z.shape}')
    d = np.asarray(d, dtype=float)
    w = np.asarray(w, dtype=float)
    n_points = Z.shape[1]
    if d.shape != (n_points, n_points) or w.shape != (n_points, n_points):
        raise ValueError(f'd and w must have shape ({n_points}, {n_points}), got {d.shape} '
                         f'and {w.shape}')
    den = 0.5 * np.sum(w * d ** 2)
    if den <= 0:
        raise ValueError('no observed positive distance (sum of w * d^2 is 0)')
    sq = np.einsum('rnq,rnq->rn', Z, Z)
    e2 = sq[:, :, None] + sq[:, None, :] - 2.0 * np.matmul(Z, np.swapaxes(Z, 1, 2))
    np.maximum(e2, 0.0, out=e2)
    e = np.sqrt(e2)
    resid = d - e
    E = 0.5 * np.einsum('ij,rij->r', w, resid ** 2) / den
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(e > 1e-12, d / e, 0.0)
    A = w * (1.0 - ratio)
    G = (2.0 / den) * (A.sum(axis=2)[:, :, None] * Z - np.matmul(A, Z))
    if single:
        return float(E[0]), G[0]
    return E, G


def _stress_objective(d, w, shape):
    """
    Return ``fun(x) -> (sum of squared Stresses, gradient)`` for a flat stack.

    The same quantity as :func:`stress_squared_and_grad`, with the constants
    ``sum w d^2`` and ``w * d`` precomputed and the squared Stress expanded as
    ``(sum w d^2 - 2 sum w d e + sum w e^2) / (2 den)`` to save temporaries.
    """
    wd = w * d
    total = float(np.sum(wd * d))
    den = 0.5 * total

    def fun(x):
        Z = x.reshape(shape)
        sq = np.einsum('rnq,rnq->rn', Z, Z)
        e2 = np.matmul(Z, np.swapaxes(Z, 1, 2))
        e2 *= -2.0
        e2 += sq[:, :, None]
        e2 += sq[:, None, :]
        np.maximum(e2, 0.0, out=e2)
        e = np.sqrt(e2)
        value = 0.5 * (shape[0] * total - 2.0 * np.sum(wd * e) + np.sum(w * e2)) / den
        with np.errstate(divide='ignore'):
            inv = np.where(e > 1e-12, 1.0 / e, 0.0)
        A = wd * inv
        np.subtract(w, A, out=A)
        G = A.sum(axis=2)[:, :, None] * Z
        G -= np.matmul(A, Z)
        G *= 2.0 / den
        return float(value), G.ravel()

    return fun


def _minimise_stress(Z0, d, w, max_iter, tol):
    """L-BFGS-B on the sum of the squared Stresses of a stack (R, N, Q)."""
    from scipy.optimize import minimize
    shape = Z0.shape
    fun = _stress_objective(d, w, shape)

    res = minimize(fun, Z0.ravel(), jac=True, method='L-BFGS-B',
                   options={'maxiter': int(max_iter), 'ftol': tol * shape[0],
                            'gtol': 1e-10, 'maxcor': 20})
    Z = res.x.reshape(shape)
    E, _ = stress_squared_and_grad(Z, d, w)
    return Z, E, int(res.nit)


def completed_classical_start(d, w, latent_dim):
    """
    Deterministic Stress start: classical scaling of the completed distance matrix.

    Missing entries (weight 0) are filled with shortest-path distances over the
    observed ones (Floyd-Warshall; an upper bound of the Euclidean distance when
    the observed distances are exact; missing distances are the large ones,
    3.1.3), any still unreachable pair (and, above N = 1500 where O(N^3) paths
    get slow, every missing pair) with the largest finite distance; the result is
    embedded by :func:`classical_mds`. On the thesis's synthetic data and the
    robot demonstration sets one L-BFGS-B run from this start reached the lowest
    Stress of 20 random starts in 10 of 11 cases.

    Parameters
    ----------
    d, w : ndarray, shape (N, N)
        Target distances and weights.
    latent_dim : int
        Q.

    Returns
    -------
    ndarray, shape (N, Q)

    """
    from scipy.sparse.csgraph import shortest_path
    observed = (w > 0) & (d > 0)
    if d.shape[0] <= 1500:
        G = shortest_path(np.where(observed, d, 0.0), method='FW', directed=False)
    else:
        G = np.full(d.shape, np.inf)
    finite = np.isfinite(G)
    G[~finite] = np.max(G[finite]) if np.any(finite) else 1.0
    full = np.where(w > 0, d, G)
    np.fill_diagonal(full, 0.0)
    return classical_mds(full ** 2, latent_dim)


def stress_mds(d, w, latent_dim, *, rng=None, n_starts=20, max_iter=500, tol=1e-10,
               batch=1, classical_start=False):
    """
    Minimise the weighted Stress (eq. 3.15) from ``n_starts`` random starts.

    Starts are N(0, sigma^2 I) with ``sigma^2`` = mean observed ``d^2`` / (2 Q), so
    their spread matches the target distances. Each start is minimised by
    L-BFGS-B with the analytic gradient. ``batch`` > 1 stacks that many starts
    into one L-BFGS-B problem (the sum of their independent squared Stresses,
    vectorised over the stack; capped at 4e6 / N^2 starts for memory); measured
    on N = 100-123 this was slower (shared line search, the slowest start sets
    the pace: 3.3 s vs 0.5 s for 20 starts) and stopped at higher Stress, so the
    default is 1. Points without any observed distance are put at the centroid
    of the others; every result is centred.

    Parameters
    ----------
    d, w : array_like, shape (N, N)
        Target distances and weights (symmetric, zero diagonal, weight 0 =
        missing).
    latent_dim : int
        Q.
    rng : numpy.random.Generator or int or None
        Random source (``None`` means seed 0).
    n_starts : int
        R.
    max_iter : int
        L-BFGS-B iterations per problem.
    tol : float
        Relative tolerance on the squared Stress.
    batch : int
        Starts per L-BFGS-B problem (default 1, see above).
    classical_start : bool
        Replace the first random start by :func:`completed_classical_start`.

    Returns
    -------
    Zs : ndarray, shape (R, N, Q)
        Optimised configurations.
    stresses : ndarray, shape (R,)
        Their Stress values.
    iterations : list of int
        L-BFGS-B iterations per problem.

    """
    rng = as_rng(rng)
    d = np.asarray(d, dtype=float)
    w = np.asarray(w, dtype=float)
    n_points = d.shape[0]
    if d.ndim != 2 or d.shape != (n_points, n_points) or w.shape != d.shape:
        raise ValueError(f'd and w must be square (N, N) arrays of one shape, got {d.shape} '
                         f'and {w.shape}')
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(w))) or np.any(w < 0):
        raise ValueError('d and w must be finite and w non-negative')
    if isinstance(latent_dim, bool) or not isinstance(latent_dim, numbers.Integral) \
            or latent_dim < 1:
        raise ValueError(f'latent_dim must be a positive int, got {latent_dim!r}')
    if isinstance(n_starts, bool) or not isinstance(n_starts, numbers.Integral) \
            or n_starts < 1:
        raise ValueError(f'n_starts must be a positive int, got {n_starts!r}')
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) \
            or max_iter < 1:
        raise ValueError(f'max_iter must be a positive int, got {max_iter!r}')
    d = 0.5 * (d + d.T)
    w = 0.5 * (w + w.T)
    np.fill_diagonal(w, 0.0)
    observed = w > 0
    if not np.any(observed & (d > 0)):
        raise ValueError('no observed positive distance (all w * d are 0)')
    sigma = np.sqrt(max(float(np.mean(d[observed] ** 2)), 1e-12) / (2.0 * latent_dim))
    starts = sigma * rng.standard_normal((int(n_starts), n_points, int(latent_dim)))
    if classical_start:
        starts[0] = completed_classical_start(d, w, int(latent_dim))
    if isinstance(batch, bool) or not isinstance(batch, numbers.Integral) or batch < 1:
        raise ValueError(f'batch must be a positive int, got {batch!r}')
    chunk = max(1, min(int(batch), int(4e6 // (n_points * n_points))))
    Zs, Es, iters = [], [], []
    for lo in range(0, starts.shape[0], chunk):
        Z, E, nit = _minimise_stress(starts[lo:lo + chunk], d, w, max_iter, tol)
        Zs.append(Z)
        Es.append(E)
        iters.append(nit)
    Zs = np.concatenate(Zs)
    stresses = np.sqrt(np.concatenate(Es))
    isolated = ~np.any(observed, axis=1)
    if np.any(isolated) and not np.all(isolated):
        centroid = Zs[:, ~isolated].mean(axis=1)
        Zs[:, isolated] = centroid[:, None, :]
    Zs = Zs - Zs.mean(axis=1, keepdims=True)
    return Zs, stresses, iters


def auto_starts(n_points):
    """
    Return the default number R of Stress starts for N points.

    20 up to N = 200, then shrinking as ``20 (200 / N)^2`` (one start costs
    O(N^2) per iteration) but at least 3.

    Parameters
    ----------
    n_points : int
        N.

    Returns
    -------
    int

    """
    if n_points <= 200:
        return 20
    return max(3, int(round(20 * (200.0 / n_points) ** 2)))


def mds(Y, latent_dim, *, rng=None, lengthscale=1.0, scale='unit', n_starts=None,
        classical_start=True, max_iter=500, tol=1e-10, batch=1, select='stress', score=None,
        kernel=None, latent_prior=True, decentre='auto', return_info=False):
    """
    GPLVM-MDS: weighted-Stress MDS of the SE-kernel distances (thesis 3.1.3-3.2.1).

    The dissimilarities come from :func:`mds_dissimilarities` (correlations of
    ``Y Y^T / D``, ``d^2 = -2 l^2 log r``, non-positive correlations missing). The
    weighted Stress (eq. 3.15) is minimised with its analytic gradient by
    scipy's L-BFGS-B from ``n_starts`` configurations (:func:`stress_mds`):
    the classical scaling of the completed distances
    (:func:`completed_classical_start`) and random ones. Of the R results the
    one with the lowest Stress (``select='stress'``, thesis 3.2.1) or the highest
    GPLVM log-likelihood (``select='likelihood'``, thesis 3.4.3) is returned,
    centred.

    Scale: the distances ``l sqrt(-2 log r)`` are proportional to ``l``, so the
    lengthscale only sets the overall scale of the configuration (Stress and the
    Procrustes error are invariant to it). With ``scale='unit'`` (default) the
    result is scaled by one isotropic factor to a root-mean-square of 1 per latent
    dimension, the scale of the N(0, I) latent prior, and the GPLVM then learns
    ``l``. Measured on the thesis's synthetic data (N = 100, D = 65, true l =
    1.41, GPLVM started at l = 1): from the unit-scale configuration the fit
    reached the true-start likelihood, from the l = 1 scale (std about 0.7) it
    stalled 1.5-3 % below it after 4000 iterations. ``scale=None`` keeps the
    scale implied by ``lengthscale`` (the thesis's GPLVM-MDS, with the true l on
    synthetic data).

    Centred data (decentring; not in the thesis): GPLVM-MDS reads ``Y Y^T / D`` as
    the SE kernel matrix ``K`` of zero-mean GP draws, but the GPLVM centres every
    column first, and centred draws have ``Y Y^T / D ~ c H K H`` (``H`` the
    centring matrix), whose correlations shrink with distance from the data's
    centre and turn negative (missing) far sooner than ``K``'s. The selected
    configuration is therefore refined by ``decentre`` fixed-point steps: with
    ``m = K(Z) 1 / N`` and ``mu = mean(m)`` from the current configuration, the
    Gram matrix is corrected to ``Y Y^T / D + c (m 1^T + 1 m^T - mu)``
    (``c`` matched on the diagonal) and the Stress is minimised again from the
    current configuration. Measured on the synthetic data of thesis 3.3.1
    (N = 100, D = 65, l = 1.41, 6 draws, centred and scaled): the Procrustes
    error of the configuration fell from 0.14-0.23 to 0.03-0.07 after 4 steps
    (uncentred raw data: 0.03-0.08); one draw stayed at 0.2.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Normalised data.
    latent_dim : int
        Q.
    rng : numpy.random.Generator or int or None
        Random source of the starts (``None`` means seed 0).
    lengthscale : float
        SE lengthscale that sets the scale of the distances (default 1, the
        GPLVM's initial lengthscale; the true one for synthetic data). Only
        matters with ``scale=None``.
    scale : {'unit', None}
        'unit': rescale to root-mean-square 1 per latent dimension (default);
        None: keep the scale of the distances.
    n_starts : int, optional
        R, number of starts (default :func:`auto_starts`: 20 up to N = 200,
        fewer above). The thesis used 100-200 random starts; on N = 100 synthetic
        data 5 to 100 starts gave the same best Stress and Procrustes errors.
    classical_start : bool
        Make the first start :func:`completed_classical_start` (default True; the
        others are random).
    max_iter : int
        L-BFGS-B iterations per start.
    tol : float
        Relative tolerance on the squared Stress.
    batch : int
        Starts per L-BFGS-B problem (:func:`stress_mds`; default 1).
    select : {'stress', 'likelihood'}
        How the best start is chosen.
    score : callable, optional
        ``score(Z) -> float`` (larger is better) replacing the built-in likelihood
        when ``select='likelihood'``.
    kernel : KernelParams or dict, optional
        Hyperparameters of the built-in likelihood (default ``KernelParams()``).
    latent_prior : bool
        Include the N(0, I) latent prior in the built-in likelihood.
    decentre : 'auto' or int
        Number of decentring steps (see above). ``'auto'`` (default): 4 when every
        column of ``Y`` has mean 0 (to 1e-8 of its std, as the GPLVM's normalised
        data), else 0; 0 is the thesis's method. Measured on the 6 draws above,
        GPLVM fits (default settings, normalised data, 8,000 iterations, when the
        fits have levelled off): from the decentred configuration 5 of 6 end within
        2 % of the true-start likelihood with a Procrustes error below 0.02
        (ratios 0.98-1.00), without decentring 2 of 6 (ratios down to 0.56).
    return_info : bool
        Also return a dict (stress of every start, missing fraction, iterations).

    Returns
    -------
    Z : ndarray, shape (N, Q)
    info : dict
        Only with ``return_info=True``.

    """
    Y, latent_dim = _check_data(Y, latent_dim)
    rng = as_rng(rng)
    if n_starts is None:
        n_starts = auto_starts(Y.shape[0])
    if isinstance(n_starts, bool) or not isinstance(n_starts, numbers.Integral) \
            or n_starts < 1:
        raise ValueError(f'n_starts must be a positive int, got {n_starts!r}')
    if select not in ('stress', 'likelihood'):
        raise ValueError(f"select must be 'stress' or 'likelihood', got {select!r}")
    _check_scale(scale)
    d, w = mds_dissimilarities(Y, lengthscale=lengthscale)
    n_points = Y.shape[0]
    if not np.any(w):
        raise ValueError('Y has no positive correlations between postures: GPLVM-MDS has '
                         'no distances to work with')
    Zs, stresses, iters = stress_mds(d, w, latent_dim, rng=rng, n_starts=n_starts,
                                     max_iter=max_iter, tol=tol, batch=batch,
                                     classical_start=bool(classical_start))
    Zs_distance_units = Zs
    if scale == 'unit':
        Zs = _unit_rms(Zs)
    scores = None
    if select == 'stress':
        best = int(np.argmin(stresses))
    else:
        scorer = _make_score(Y, score, kernel, latent_prior)
        scores = np.array([scorer(Z) for Z in Zs])
        best = int(np.nanargmax(scores))
    Z = Zs[best]
    steps = _decentre_steps(Y, decentre)
    if steps:
        Z = _decentre(Zs_distance_units[best], Y @ Y.T / Y.shape[1], lengthscale, steps,
                      max_iter, tol)
        if scale == 'unit':
            Z = _unit_rms(Z[None])[0]
    if not return_info:
        return Z
    info = {
        'stress': float(stresses[best]),
        'stresses': stresses.tolist(),
        'missing_fraction': float(1.0 - w.sum() / (n_points * (n_points - 1))),
        'iterations': iters,
        'best_start': best,
        'scores': None if scores is None else scores.tolist(),
        'decentre_steps': steps,
    }
    return Z, info


def _decentre_steps(Y, decentre):
    """Resolve the ``decentre`` option of :func:`mds` to a number of steps."""
    if isinstance(decentre, str):
        if decentre != 'auto':
            raise ValueError(f"decentre must be 'auto' or an int >= 0, got {decentre!r}")
        spread = np.maximum(Y.std(axis=0), np.finfo(float).tiny)
        return 4 if np.all(np.abs(Y.mean(axis=0)) <= 1e-8 * spread) else 0
    if isinstance(decentre, bool) or not isinstance(decentre, numbers.Integral) \
            or decentre < 0:
        raise ValueError(f"decentre must be 'auto' or an int >= 0, got {decentre!r}")
    return int(decentre)


def _decentre(Z, S, lengthscale, steps, max_iter, tol):
    """Refine a GPLVM-MDS configuration (N, Q) of centred data (see :func:`mds`)."""
    from latent_control.kernels import se
    Z = np.asarray(Z, dtype=float)
    diag = np.diag(S)
    for _ in range(steps):
        m = se(Z, None, 1.0, lengthscale).mean(axis=1)
        mu = float(m.mean())
        c = float(diag.mean()) / max(float(np.mean(1.0 - 2.0 * m + mu)), 1e-12)
        d, w = _gram_dissimilarities(S + c * (m[:, None] + m[None, :] - mu), lengthscale)
        if not np.any(w):
            break
        Zs, _, _ = _minimise_stress(Z[None], d, w, max_iter, tol)
        Z = Zs[0] - Zs[0].mean(axis=0)
    return Z


# --------------------------------------------------------------------------------------
# Isomap (Tenenbaum et al. 2000; thesis 3.4.3)
# --------------------------------------------------------------------------------------

DEFAULT_NEIGHBOURS = (4, 5, 6, 8, 10, 12, 15, 20, 25, 30)


def geodesic_distances(Y, n_neighbors):
    """
    Shortest-path distances over the symmetric k-nearest-neighbour graph.

    Edges join each posture to its ``n_neighbors`` nearest neighbours (Euclidean,
    via ``scipy.spatial.cKDTree``), in both directions. A disconnected graph is
    joined by repeatedly adding, for every component but the largest, the
    shortest edge to a point outside it, so all distances are finite.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Data.
    n_neighbors : int
        k, 1 <= k < N.

    Returns
    -------
    G : ndarray, shape (N, N)
        Geodesic distances (symmetric, zero diagonal).
    n_components : int
        Number of connected components of the kNN graph before joining.

    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, shortest_path
    from scipy.spatial import cKDTree
    Y = np.asarray(Y, dtype=float)
    n_points = Y.shape[0]
    if isinstance(n_neighbors, bool) or not isinstance(n_neighbors, numbers.Integral) \
            or not 1 <= n_neighbors < n_points:
        raise ValueError(f'n_neighbors must be an int in [1, N - 1] = [1, {n_points - 1}], '
                         f'got {n_neighbors!r}')
    tree = cKDTree(Y)
    dist, idx = tree.query(Y, k=int(n_neighbors) + 1)
    rows = np.repeat(np.arange(n_points), n_neighbors + 1)
    cols = idx.ravel()
    vals = dist.ravel()
    keep = rows != cols
    rows, cols, vals = rows[keep], cols[keep], vals[keep]
    tiny = 1e-12 * max(float(np.max(dist)), 1.0)
    vals = np.maximum(vals, tiny)  # explicit zeros would be read as missing edges
    graph = coo_matrix((vals, (rows, cols)), shape=(n_points, n_points)).tocsr()
    graph = graph.maximum(graph.T)
    n_comp, labels = connected_components(graph, directed=False)
    first = n_comp
    while n_comp > 1:
        sizes = np.bincount(labels)
        extra_r, extra_c, extra_v = [], [], []
        for comp in range(n_comp):
            if comp == int(np.argmax(sizes)):
                continue
            inside = np.flatnonzero(labels == comp)
            outside = np.flatnonzero(labels != comp)
            dd, jj = cKDTree(Y[outside]).query(Y[inside], k=1)
            m = int(np.argmin(dd))
            extra_r.append(inside[m])
            extra_c.append(outside[jj[m]])
            extra_v.append(max(float(dd[m]), tiny))
        add = coo_matrix((extra_v + extra_v, (extra_r + extra_c, extra_c + extra_r)),
                         shape=(n_points, n_points)).tocsr()
        graph = graph.maximum(add)
        n_comp, labels = connected_components(graph, directed=False)
    G = shortest_path(graph, method='D', directed=False)
    return G, first


def classical_mds(D2, latent_dim):
    """
    Classical scaling of squared distances (thesis eq. 3.1-3.2).

    Parameters
    ----------
    D2 : array_like, shape (N, N)
        Squared distances.
    latent_dim : int
        Q.

    Returns
    -------
    Z : ndarray, shape (N, Q)
        ``V Gamma^(1/2)`` for the Q largest eigenvalues of ``B = -1/2 H D2 H``
        (negative eigenvalues clipped to 0); eigenvector signs fixed so their
        largest-magnitude entry is positive.

    """
    from scipy.linalg import eigh
    D2 = np.asarray(D2, dtype=float)
    n_points = D2.shape[0]
    if D2.shape != (n_points, n_points):
        raise ValueError(f'D2 must be square (N, N), got {D2.shape}')
    A = -0.5 * D2
    B = A - A.mean(axis=0)[None, :] - A.mean(axis=1)[:, None] + A.mean()
    B = 0.5 * (B + B.T)
    evals, evecs = eigh(B, subset_by_index=(n_points - latent_dim, n_points - 1))
    evals, evecs = evals[::-1], evecs[:, ::-1]
    idx = np.argmax(np.abs(evecs), axis=0)
    signs = np.sign(evecs[idx, np.arange(latent_dim)])
    signs[signs == 0] = 1.0
    return evecs * signs * np.sqrt(np.maximum(evals, 0.0))


def isomap(Y, latent_dim, *, n_neighbors=None, scale='unit', score=None, kernel=None,
           latent_prior=True, return_info=False):
    """
    Isomap: classical MDS of kNN-graph geodesics, k chosen by GPLVM likelihood.

    For every candidate neighbourhood size k the geodesic distances
    (:func:`geodesic_distances`) are embedded by :func:`classical_mds`, scaled
    (``scale``) and scored with the GPLVM log-likelihood at the initial
    hyperparameters (:func:`gplvm_log_likelihood`, or ``score``); the highest
    score wins (thesis 3.4.3 tried k = 1..50 the same way).

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Normalised data.
    latent_dim : int
        Q.
    n_neighbors : int or sequence of int, optional
        One k (no selection) or the candidates; default
        ``DEFAULT_NEIGHBOURS`` = (4, 5, 6, 8, 10, 12, 15, 20, 25, 30), clipped to
        k < N.
    scale : {'unit', None}
        'unit': one isotropic factor so the root-mean-square per latent dimension
        is 1 (matching the N(0, I) prior and l = 1); None: geodesic units of Y.
    score : callable, optional
        ``score(Z) -> float`` (larger is better) replacing the built-in likelihood.
    kernel : KernelParams or dict, optional
        Hyperparameters of the built-in likelihood (default ``KernelParams()``).
    latent_prior : bool
        Include the N(0, I) latent prior in the built-in likelihood.
    return_info : bool
        Also return a dict (chosen k, score per k, components per k).

    Returns
    -------
    Z : ndarray, shape (N, Q)
    info : dict
        Only with ``return_info=True``.

    """
    Y, latent_dim = _check_data(Y, latent_dim)
    n_points = Y.shape[0]
    _check_scale(scale)
    if n_neighbors is None:
        candidates = [k for k in DEFAULT_NEIGHBOURS if k < n_points] or [n_points - 1]
    elif isinstance(n_neighbors, numbers.Integral) and not isinstance(n_neighbors, bool):
        candidates = [int(n_neighbors)]
    else:
        try:
            candidates = [int(k) for k in n_neighbors]
        except TypeError:
            raise ValueError(f'n_neighbors must be an int or a sequence of ints, got '
                             f'{n_neighbors!r}') from None
        if not candidates:
            raise ValueError('n_neighbors must not be empty')
    for k in candidates:
        if not 1 <= k < n_points:
            raise ValueError(f'n_neighbors values must lie in [1, N - 1] = '
                             f'[1, {n_points - 1}], got {k}')
    scorer = _make_score(Y, score, kernel, latent_prior) if len(candidates) > 1 else None
    best = None
    record = []
    for k in candidates:
        G, n_comp = geodesic_distances(Y, k)
        Z = classical_mds(G ** 2, latent_dim)
        if scale == 'unit':
            Z = _unit_rms(Z)
        value = scorer(Z) if scorer is not None else 0.0
        record.append({'k': k, 'score': float(value), 'components': int(n_comp)})
        if best is None or value > best[0]:
            best = (value, k, Z)
    Z = best[2]
    if not return_info:
        return Z
    return Z, {'n_neighbors': best[1], 'candidates': record}
