"""
Procrustes error between two configurations of latent points (thesis 3.2.3, 3.3).

The thesis compares a reconstructed configuration with the true latent points
after a Procrustes analysis that allows translation, rotation, reflection and
(isotropic) scaling of the reconstruction (Matlab's ``procrustes``), and reports
the residual as the normalised sum of squared errors (footnote 5, L579)::

    nSSE(X, Xhat) = sum_ij (xhat_ij - x_ij)^2 / ||X_c||_F^2

where ``Xhat`` is the aligned reconstruction and ``X_c`` the reference with
centred columns. An nSSE of 0.1 means the error is roughly a tenth of the spread
of the reference points. This equals ``scipy.spatial.procrustes``'s disparity
(both standardise the reference to unit Frobenius norm and fit the other optimally).
"""

import numpy as np


def _check_pair(reference, other):
    X = np.asarray(reference, dtype=float)
    Y = np.asarray(other, dtype=float)
    if X.ndim != 2:
        raise ValueError(f'reference must be a 2-D array (N, Q), got shape {X.shape}')
    if Y.ndim != 2 or Y.shape[0] != X.shape[0]:
        raise ValueError(f'other must be a 2-D array (N, Q2) with the N = {X.shape[0]} '
                         f'rows of reference, got shape {Y.shape}')
    if X.shape[0] < 2:
        raise ValueError(f'need at least 2 points, got {X.shape[0]}')
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError('reference and other must be finite (no NaN or inf)')
    return X, Y


def procrustes_align(reference, other, *, scaling=True, reflection=True):
    """
    Align ``other`` to ``reference`` by translation, rotation, reflection, scaling.

    Parameters
    ----------
    reference : array_like, shape (N, Q)
        Reference configuration (e.g. the true latent points).
    other : array_like, shape (N, Q')
        Configuration to align; if Q' != Q the narrower one is padded with zero
        columns (as Matlab's ``procrustes`` does).
    scaling : bool
        Allow an isotropic scale factor.
    reflection : bool
        Allow reflections (otherwise a proper rotation, det = +1).

    Returns
    -------
    aligned : ndarray, shape (N, max(Q, Q'))
        ``b * other_c @ T + mean(reference)``.
    error : float
        nSSE of the aligned configuration against ``reference`` (see module
        docstring); 0 for a perfect match, at most 1 with scaling allowed.

    """
    X, Y = _check_pair(reference, other)
    q = max(X.shape[1], Y.shape[1])
    X = np.pad(X, ((0, 0), (0, q - X.shape[1])))
    Y = np.pad(Y, ((0, 0), (0, q - Y.shape[1])))
    mu = X.mean(axis=0)
    Xc = X - mu
    Yc = Y - Y.mean(axis=0)
    ssx = float(np.sum(Xc ** 2))
    ssy = float(np.sum(Yc ** 2))
    if ssx == 0.0:
        raise ValueError('reference has all points equal: the error is undefined')
    if ssy == 0.0:
        return np.tile(mu, (X.shape[0], 1)), 1.0
    U, s, Vt = np.linalg.svd(Yc.T @ Xc)
    if not reflection and np.linalg.det(U @ Vt) < 0:
        U[:, -1] *= -1.0
        s = s.copy()
        s[-1] *= -1.0
    T = U @ Vt
    b = float(np.sum(s)) / ssy if scaling else 1.0
    aligned = b * Yc @ T + mu
    error = float(np.sum((aligned - X) ** 2)) / ssx
    return aligned, error


def procrustes_error(reference, other, **kwargs):
    """
    Return the nSSE between ``reference`` and ``other`` after Procrustes alignment.

    Parameters
    ----------
    reference : array_like, shape (N, Q)
        Reference configuration (true latent points).
    other : array_like, shape (N, Q')
        Reconstructed configuration.
    **kwargs
        ``scaling``, ``reflection`` as in :func:`procrustes_align`.

    Returns
    -------
    float
        Residual normalised sum of squared errors (thesis footnote 5).

    """
    return procrustes_align(reference, other, **kwargs)[1]
