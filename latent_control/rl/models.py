"""
State-space models for the learner: the identity model of the full-space learner.

A *state model* is anything with ``decode(Z) -> (mean (M, D), var (M,))`` and
``encode(Y, method) -> (M, Q)`` (the GPLVM of :mod:`latent_control.gplvm`, the PCA
baseline of :mod:`latent_control.pca`). :class:`IdentityModel` makes the full state
space look like one, so the same environment and learner run the "full" learner.
"""

import numpy as np

__all__ = ['IdentityModel']


class IdentityModel:
    """
    The identity map ``z = y`` (full state space), zero predictive variance.

    Parameters
    ----------
    dim : int
        State dimension D.
    lower, upper : array_like, shape (D,), optional
        The state-space box (used by the learner as its RBF box).

    """

    def __init__(self, dim, lower=None, upper=None):
        self.dim = int(dim)
        if self.dim < 1:
            raise ValueError(f'dim must be >= 1, got {dim}')
        self.latent_dim = self.dim
        self.lower = None if lower is None else np.asarray(lower, dtype=float).reshape(self.dim)
        self.upper = None if upper is None else np.asarray(upper, dtype=float).reshape(self.dim)

    def _check(self, X, name):
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f'{name} must have shape (M, {self.dim}), got {X.shape}')
        return X

    def decode(self, Z):
        """
        Return ``(Z, 0)``.

        Parameters
        ----------
        Z : array_like, shape (M, D)
            Points in the model coordinates.

        Returns
        -------
        mean : numpy.ndarray, shape (M, D)
        var : numpy.ndarray, shape (M,)

        """
        Z = self._check(Z, 'Z')
        return Z.copy(), np.zeros(Z.shape[0])

    def encode(self, Y, method=None):
        """
        Return ``Y`` (``method`` is ignored).

        Parameters
        ----------
        Y : array_like, shape (M, D)
            Postures (joint units).
        method : str, optional
            Ignored.

        Returns
        -------
        numpy.ndarray, shape (M, D)

        """
        return self._check(Y, 'Y').copy()
