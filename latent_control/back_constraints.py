"""
Kernel-based-regression back-constraints for the GPLVM (BC-GPLVM, thesis L277).

Lawrence and Quinonero-Candela's back-constrained GPLVM does not optimise the latent
points directly: they are a smooth function of the (normalised) data,

    Z = K_bc(Y, Y) A (+ 1 b^T),   K_bc[i, j] = exp(-|y_i - y_j|^2 / (2 l_bc^2)),

and the model optimises the weights ``A`` (N, Q) (and the optional bias ``b`` (Q,))
instead. Points close in data space are then close in latent space, and the same
map is an out-of-sample encoder: ``z* = k_bc(y*, Y) A (+ b)`` (the ``bc`` encoder).
The thesis used an RBF width ``l_bc = 2.236`` (inverse width 0.2, L277 and L1131),
the default here.

Protocol for :class:`latent_control.gplvm.GPLVM` (option ``back_constraints``): build
``bc = BackConstraint(Yn, latent_dim, **settings)`` on the *normalised* training data,
start from ``theta = bc.initial_params(Z0)`` (a ridge fit of the weights to the
initial latent points, so ``bc.latent(theta)`` is close to ``Z0``), optimise
``theta`` (a flat vector of ``bc.n_params`` values) in place of Z with
``Z = bc.latent(theta)`` and chain the objective's latent gradient ``dZ`` (N, Q) by
``dtheta = bc.grad(theta, dZ)``; encode new normalised postures with
``bc.encode(Yn_new, theta)``. ``latent`` and ``grad`` are linear maps, so any latent
prior composes with them.

Note on what constrains: the RBF matrix of distinct postures is positive definite,
so in exact arithmetic ``K_bc A`` can reach any Z; the smoothing comes from its fast
decaying spectrum (directions of small eigenvalues are numerically unreachable) and
from optimising in weight space, where the gradient ``K_bc dZ`` damps non-smooth
directions -- as in Lawrence and Quinonero-Candela's formulation. The same damping
makes BC fits converge more slowly: on 5 synthetic sequences (N = 75, D = 7) a PCA
start reached a log posterior of 157-169 after 300-1,000 L-BFGS-B iterations
against 585 for the free GPLVM after 300. Give it more iterations, or a smaller
``lengthscale`` for a weaker constraint.
"""

from latent_control.latent_checks import check_latent_dim, check_matrix, check_positive
import numpy as np
from scipy.linalg import cho_factor, cho_solve, LinAlgError

__all__ = ['BackConstraint', 'rbf_kernel']

THESIS_LENGTHSCALE = np.sqrt(5.0)


def _sq_dist(A, B):
    sq = np.sum(A ** 2, 1)[:, None] + np.sum(B ** 2, 1)[None, :] - 2.0 * A @ B.T
    return np.maximum(sq, 0.0)


def rbf_kernel(A, B, lengthscale):
    """
    Unit-variance RBF kernel ``exp(-|a - b|^2 / (2 l^2))``.

    Parameters
    ----------
    A : ndarray, shape (M, D)
        First inputs.
    B : ndarray, shape (P, D)
        Second inputs.
    lengthscale : float
        Kernel width ``l`` (units of the inputs).

    Returns
    -------
    ndarray, shape (M, P)

    """
    return np.exp(-0.5 / lengthscale ** 2 * _sq_dist(A, B))


class BackConstraint:
    """
    Latent points as kernel-based regression on the data, ``Z = K_bc(Y, Y) A (+ b)``.

    Parameters
    ----------
    Yn : array_like, shape (N, D)
        Normalised training data (the GPLVM's data after centring and scaling).
    latent_dim : int
        Latent dimensionality Q.
    lengthscale : float or 'median', optional
        RBF width ``l_bc`` in normalised data units. Default (None): the thesis's
        2.236; ``'median'``: the median pairwise distance of ``Yn``.
    ridge : float
        Ridge added to ``K_bc``'s diagonal in :meth:`initial_params`, default 1e-3
        (larger values give smoother maps and better-scaled weights).
    bias : bool
        Add a free latent offset ``b`` (Q,) to the map, default False.

    Attributes
    ----------
    K : ndarray, shape (N, N)
        ``K_bc(Yn, Yn)``.
    lengthscale : float
    n_params : int
        ``N Q`` (+ ``Q`` with bias).

    """

    def __init__(self, Yn, latent_dim, *, lengthscale=None, ridge=1e-3, bias=False):
        Yn = np.asarray(Yn, dtype=float)
        if Yn.ndim != 2 or Yn.shape[0] < 2:
            raise ValueError(f'Yn must have shape (N, D) with N >= 2; got {Yn.shape}')
        if not np.all(np.isfinite(Yn)):
            raise ValueError('Yn must be finite (no NaN or inf)')
        latent_dim = check_latent_dim(latent_dim)
        if lengthscale is None:
            lengthscale = THESIS_LENGTHSCALE
        elif isinstance(lengthscale, str):
            if lengthscale != 'median':
                raise ValueError(f"lengthscale must be a positive float, None or 'median'; "
                                 f'got {lengthscale!r}')
            d = np.sqrt(_sq_dist(Yn, Yn)[np.triu_indices(Yn.shape[0], 1)])
            lengthscale = float(np.median(d)) if np.median(d) > 0 else 1.0
        self.Yn = Yn
        self.latent_dim = latent_dim
        self.lengthscale = check_positive('lengthscale', lengthscale)
        self.ridge = check_positive('ridge', ridge, strict=False)
        self.bias = bool(bias)
        self.K = rbf_kernel(Yn, Yn, self.lengthscale)

    @property
    def n_rows(self):
        """Return the number of training points N."""
        return self.Yn.shape[0]

    @property
    def n_params(self):
        """Return the length of the parameter vector theta."""
        return (self.n_rows + self.bias) * self.latent_dim

    def _unpack(self, theta):
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_params,):
            raise ValueError(f'theta must have shape (n_params,) = ({self.n_params},); '
                             f'got {theta.shape}')
        W = theta.reshape(self.n_rows + self.bias, self.latent_dim)
        if self.bias:
            return W[:-1], W[-1]
        return W, None

    def _pack(self, A, b):
        if self.bias:
            return np.concatenate([A.ravel(), b])
        return A.ravel().copy()

    def initial_params(self, Z0):
        """
        Weights whose latent points best fit ``Z0`` (kernel ridge regression).

        Parameters
        ----------
        Z0 : array_like, shape (N, Q)
            Initial latent points (e.g. from PCA).

        Returns
        -------
        theta : ndarray, shape (n_params,)
            ``A = (K_bc + ridge I)^-1 (Z0 - b)`` with ``b`` the column mean of ``Z0``
            (with bias) or 0, flattened row-major (then ``b``).

        """
        Z0 = check_matrix('Z0', Z0, (self.n_rows, self.latent_dim), finite=True)
        b = Z0.mean(axis=0) if self.bias else np.zeros(self.latent_dim)
        ridge = self.ridge
        for _ in range(10):
            Kr = self.K + max(ridge, 0.0) * np.eye(self.n_rows)
            try:
                A = cho_solve(cho_factor(Kr, lower=True, check_finite=False), Z0 - b,
                              check_finite=False)
                break
            except LinAlgError:
                ridge = 1e-10 if ridge == 0 else ridge * 10.0
        else:
            A = np.linalg.lstsq(self.K, Z0 - b, rcond=None)[0]
        return self._pack(A, b)

    def latent(self, theta):
        """
        Latent points of the parameters.

        Parameters
        ----------
        theta : array_like, shape (n_params,)
            Flattened weights ``A`` (N, Q) (then bias ``b`` (Q,)).

        Returns
        -------
        ndarray, shape (N, Q)
            ``Z = K_bc A (+ b)``.

        """
        A, b = self._unpack(theta)
        Z = self.K @ A
        return Z + b if self.bias else Z

    def grad(self, theta, dZ):
        """
        Chain a latent gradient to the parameters.

        Parameters
        ----------
        theta : array_like, shape (n_params,)
            Current parameters (the map is linear, so only their shape is used).
        dZ : array_like, shape (N, Q)
            Gradient of a scalar objective w.r.t. ``Z = latent(theta)``.

        Returns
        -------
        ndarray, shape (n_params,)
            ``dA = K_bc^T dZ`` (then ``db = sum_n dZ[n]``).

        """
        self._unpack(theta)
        dZ = check_matrix('dZ', dZ, (self.n_rows, self.latent_dim))
        return self._pack(self.K.T @ dZ, dZ.sum(axis=0))

    def encode(self, Y_new, theta):
        """
        Back-constraint (``bc``) encoder of new normalised postures.

        Parameters
        ----------
        Y_new : array_like, shape (D,) or (M, D)
            Normalised postures (the model's normalisation applied).
        theta : array_like, shape (n_params,)
            Fitted parameters.

        Returns
        -------
        ndarray, shape (Q,) or (M, Q)
            ``k_bc(y*, Y) A (+ b)``; equals ``latent(theta)`` on the training data.

        """
        A, b = self._unpack(theta)
        Y_new = np.asarray(Y_new, dtype=float)
        single = Y_new.ndim == 1
        Yq = np.atleast_2d(Y_new)
        if Yq.ndim != 2 or Yq.shape[1] != self.Yn.shape[1]:
            raise ValueError(f'Y_new must have shape (D,) or (M, D) with D = {self.Yn.shape[1]}; '
                             f'got {Y_new.shape}')
        if not np.all(np.isfinite(Yq)):
            raise ValueError('Y_new must be finite (no NaN or inf)')
        Z = rbf_kernel(Yq, self.Yn, self.lengthscale) @ A
        if self.bias:
            Z = Z + b
        return Z[0] if single else Z
