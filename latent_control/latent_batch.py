"""
Shape check of latent query points: one point (Q,) or a batch (M, Q).

The latent models (:class:`latent_control.gplvm.GPLVM`,
:class:`latent_control.pca.PCAModel`) decode either a single latent point or a
batch of them; :func:`as_latent_batch` turns both into an (M, Q) float array and
raises ``ValueError`` naming the argument and the expected shape otherwise.
"""

import numpy as np

__all__ = ['as_latent_batch']


def as_latent_batch(Z, latent_dim, *, name='Z', finite=False):
    """
    Return latent points as an (M, Q) float array.

    Parameters
    ----------
    Z : array_like, shape (Q,) or (M, Q)
        One latent point or M of them.
    latent_dim : int
        The latent dimensionality Q.
    name : str
        Argument name for the error messages.
    finite : bool
        Also require every entry to be finite.

    Returns
    -------
    numpy.ndarray, shape (M, Q)
        ``Z`` as floats; a single point becomes a batch of one (M = 1).

    Raises
    ------
    ValueError
        If ``Z`` is not of shape (Q,) or (M, Q), or (with ``finite``) not finite.

    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim == 1:
        Z = Z[None, :]
    if Z.ndim != 2 or Z.shape[1] != latent_dim:
        raise ValueError(f'{name} must have shape (Q,) or (M, Q) with Q = '
                         f'{latent_dim}, got {np.shape(Z)}')
    if finite and not np.all(np.isfinite(Z)):
        raise ValueError(f'{name} must be finite')
    return Z
