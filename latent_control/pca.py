"""
Probabilistic PCA as a latent-space model: the linear baseline of the thesis.

:class:`PCAModel` follows the GPLVM's shape contract (``fit``, ``latent_``,
``decode``, ``decode_with_grad``, ``encode``, ``log_likelihood``) so experiments
and the RL code can swap one for the other.

Model (Tipping and Bishop 1999; thesis eq. 3.5 and appendix A), on data
normalised like the GPLVM's (each column centred and scaled to unit std, units
undone on output)::

    yn = W z + e,   z ~ N(0, I),   e ~ N(0, sigma^2 I)
    W = U (L - sigma^2 I)^(1/2),   sigma^2 = mean of the D - Q discarded eigenvalues

with ``U``, ``L`` the Q leading eigenvectors and eigenvalues of the sample
covariance ``S_D = Yn^T Yn / N``. The latent points are the appendix-A points
``Z = Yn U L^(-1/2)`` (unit std per dimension, as ``initialise('pca', ...)``).

- ``decode(Z)`` -> the reconstruction ``yn = U L^(1/2) Z`` (which maps the training
  latent points back to the projections of the training data on the principal
  subspace) in the units of Y, and the constant residual variance ``sigma^2``
  (normalised units, like the GPLVM's predictive variance).
- ``encode(Y)`` -> the linear projection ``((Y - mean) / scale) U L^(-1/2)``, the
  exact inverse of ``decode`` on the principal subspace.
"""

import numbers

from latent_control.batch_shape import as_batch
import numpy as np

__all__ = ['PCAModel']


class PCAModel:
    """
    Probabilistic PCA with the GPLVM's fit / decode / encode interface.

    Parameters
    ----------
    latent_dim : int
        Q (1 <= Q < D).
    normalise : bool
        Centre each column and scale it to unit std before fitting (default True,
        as the GPLVM); False only centres (PCA needs centred data). Outputs are in
        the original units either way.

    Attributes (after ``fit``)
    --------------------------
    latent_ : ndarray (N, Q)
        Training latent points (mean 0, std 1 per dimension).
    components_ : ndarray (D, Q)
        Principal directions ``U`` in normalised units.
    eigenvalues_ : ndarray (Q,)
        Leading eigenvalues ``L`` of the normalised sample covariance.
    noise_variance_ : float
        ``sigma^2``, mean of the discarded eigenvalues (normalised units).
    mean_, scale_ : ndarray (D,)
        Normalisation, ``Yn = (Y - mean_) / scale_``.
    explained_variance_ratio_ : float
        Fraction of the normalised variance in the Q components.

    """

    def __init__(self, latent_dim=2, *, normalise=True):
        if isinstance(latent_dim, bool) or not isinstance(latent_dim, numbers.Integral) \
                or latent_dim < 1:
            raise ValueError(f'latent_dim must be a positive int, got {latent_dim!r}')
        self.latent_dim = int(latent_dim)
        self.normalise = bool(normalise)
        self._fitted = False

    def fit(self, Y, sequences=None, max_iter=None):
        """
        Fit the principal subspace.

        Parameters
        ----------
        Y : array_like, shape (N, D)
            Data (e.g. joint angles, rad), N >= 2, D > Q.
        sequences : ignored
            Accepted for interface compatibility with the GPLVM.
        max_iter : ignored
            Accepted for interface compatibility (PCA is closed form).

        Returns
        -------
        self

        """
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2:
            raise ValueError(f'Y must be a 2-D array (N, D), got shape {Y.shape}')
        n_points, dim = Y.shape
        if n_points < 2:
            raise ValueError(f'Y needs at least 2 rows (N, D), got shape {Y.shape}')
        if not np.all(np.isfinite(Y)):
            raise ValueError('Y must contain only finite values (no NaN or inf)')
        if self.latent_dim >= dim:
            raise ValueError(f'latent_dim must be smaller than D = {dim} (Y columns), got '
                             f'{self.latent_dim}')
        if self.normalise:
            mean = Y.mean(axis=0)
            scale = Y.std(axis=0)
            scale[scale < 1e-12] = 1.0
        else:
            mean = Y.mean(axis=0)
            scale = np.ones(dim)
        Yn = (Y - mean) / scale
        evals, evecs = np.linalg.eigh(Yn.T @ Yn / n_points)
        order = np.argsort(evals)[::-1]
        evals = np.maximum(evals[order], 0.0)
        evecs = evecs[:, order]
        q = self.latent_dim
        idx = np.argmax(np.abs(evecs[:, :q]), axis=0)
        signs = np.sign(evecs[idx, np.arange(q)])
        signs[signs == 0] = 1.0
        U = evecs[:, :q] * signs
        top = evals[:q]
        if top[-1] <= 1e-12 * max(top[0], np.finfo(float).tiny):
            raise ValueError(f'Y has rank below latent_dim = {q}: its covariance has '
                             f'(near-)zero eigenvalues among the leading {q}')
        self.mean_ = mean
        self.scale_ = scale
        self.components_ = U
        self.eigenvalues_ = top
        self.noise_variance_ = float(np.mean(evals[q:])) if dim > q else 0.0
        total = float(np.sum(evals))
        self.explained_variance_ratio_ = float(np.sum(top) / total) if total > 0 else 1.0
        self._project = U / np.sqrt(top)            # (D, Q): yn -> z
        self._reconstruct = (U * np.sqrt(top)).T    # (Q, D): z -> yn
        self.latent_ = Yn @ self._project
        self._Yn = Yn
        self._fitted = True
        return self

    def _check_fitted(self):
        if not self._fitted:
            raise RuntimeError('the PCAModel is not fitted; call fit(Y) first')

    def _latent_2d(self, Z, name='Z'):
        return as_batch(Z, self.latent_dim, name=name, finite=True)

    def decode(self, Z):
        """
        Reconstruct postures from latent points.

        Parameters
        ----------
        Z : array_like, shape (Q,) or (M, Q)
            Latent point(s).

        Returns
        -------
        mean : ndarray, shape (M, D)
            ``mean_ + scale_ * (Z L^(1/2) U^T)`` in the units of Y.
        var : ndarray, shape (M,)
            The constant residual variance ``sigma^2`` (normalised units).

        """
        self._check_fitted()
        Z = self._latent_2d(Z)
        mean = (Z @ self._reconstruct) * self.scale_ + self.mean_
        return mean, np.full(Z.shape[0], self.noise_variance_)

    def decode_with_grad(self, z):
        """
        Decode one latent point with gradients (GPLVM interface).

        Parameters
        ----------
        z : array_like, shape (Q,)
            One latent point.

        Returns
        -------
        mean : ndarray (D,)
        var : float
        dmean : ndarray (D, Q)
            Constant Jacobian ``diag(scale_) U L^(1/2)``.
        dvar : ndarray (Q,)
            Zeros (the variance is constant).

        """
        self._check_fitted()
        z = np.asarray(z, dtype=float)
        if z.shape != (self.latent_dim,):
            raise ValueError(f'z must have shape (Q,) = ({self.latent_dim},), got {z.shape}')
        mean, var = self.decode(z)
        dmean = self._reconstruct.T * self.scale_[:, None]
        return mean[0], float(var[0]), dmean, np.zeros(self.latent_dim)

    def encode(self, Y, method=None):
        """
        Project postures onto the latent space.

        Parameters
        ----------
        Y : array_like, shape (D,) or (M, D)
            Postures in the units of the training data.
        method : ignored
            Accepted so callers written for the GPLVM (``method='gp'`` etc.) work.

        Returns
        -------
        Z : ndarray, shape (M, Q)
            ``((Y - mean_) / scale_) U L^(-1/2)``.

        """
        self._check_fitted()
        Y = np.asarray(Y, dtype=float)
        if Y.ndim == 1:
            Y = Y[None, :]
        dim = self.mean_.shape[0]
        if Y.ndim != 2 or Y.shape[1] != dim:
            raise ValueError(f'Y must have shape (D,) or (M, D) with D = {dim}, got '
                             f'{np.shape(Y)}')
        if not np.all(np.isfinite(Y)):
            raise ValueError('Y must be finite')
        return ((Y - self.mean_) / self.scale_) @ self._project

    def log_likelihood(self):
        """
        Log-likelihood of the normalised training data under the fitted PPCA model.

        ``sum_n log N(yn_n | 0, W W^T + sigma^2 I)`` (latent points integrated
        out; Tipping and Bishop 1999, eq. 4), in normalised units; ``-inf`` if
        ``sigma^2 = 0``.

        Returns
        -------
        float

        """
        self._check_fitted()
        n_points, dim = self._Yn.shape
        s2 = self.noise_variance_
        if s2 <= 0:
            return -np.inf
        C = self.components_ @ np.diag(self.eigenvalues_ - s2) @ self.components_.T \
            + s2 * np.eye(dim)
        _, logdet = np.linalg.slogdet(C)
        S = self._Yn.T @ self._Yn / n_points
        quad = np.trace(np.linalg.solve(C, S))
        return float(-0.5 * n_points * (dim * np.log(2 * np.pi) + logdet + quad))
