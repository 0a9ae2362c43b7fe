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


def _as_rng(rng):
    """Return a numpy Generator (``None`` -> seed 0, int -> that seed)."""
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
    rng = _as_rng(rng)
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
        Z[:, 0] = along + across * length_to_spacing + across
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
    Initial latent points for a GPLVM.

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
        Method-specific keyword options.

    Returns
    -------
    Z : ndarray, shape (N, Q)
        Initial latent points.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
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


def mds(Y, latent_dim, *, rng=None, **opts):
    """GPLVM-MDS (placeholder until the Stress minimiser lands: falls back to PCA)."""
    return pca(Y, latent_dim)


def isomap(Y, latent_dim, **opts):
    """Isomap (placeholder until the geodesic MDS lands: falls back to PCA)."""
    return pca(Y, latent_dim)
