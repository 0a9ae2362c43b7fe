"""
Shape check of query points: one point (d,) or a batch (M, d).

The latent models (:class:`latent_control.gplvm.GPLVM`,
:class:`latent_control.pca.PCAModel`) decode either a single latent point or a
batch of them, and the encoders likewise take one posture or a batch;
:func:`as_batch` turns both forms into an (M, d) float array and raises
``ValueError`` naming the argument and the expected shape otherwise.
"""

import numpy as np

__all__ = ['as_batch']


def as_batch(X, dim, *, name='Z', dim_name='Q', finite=False):
    """
    Return points as an (M, d) float array.

    Parameters
    ----------
    X : array_like, shape (d,) or (M, d)
        One point or M of them.
    dim : int
        Their dimensionality d (e.g. the latent Q or the data D).
    name : str
        Argument name for the error messages.
    dim_name : str
        Symbol of ``dim`` in the error messages (``'Q'`` for latent points).
    finite : bool
        Also require every entry to be finite.

    Returns
    -------
    numpy.ndarray, shape (M, d)
        ``X`` as floats; a single point becomes a batch of one (M = 1).

    Raises
    ------
    ValueError
        If ``X`` is not of shape (d,) or (M, d), or (with ``finite``) not finite.

    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != dim:
        raise ValueError(f'{name} must have shape ({dim_name},) or (M, {dim_name}) with '
                         f'{dim_name} = {dim}, got {np.shape(X)}')
    if finite and not np.all(np.isfinite(X)):
        raise ValueError(f'{name} must be finite')
    return X
