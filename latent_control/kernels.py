"""
Squared-exponential + bias + white-noise kernel with analytic gradients.

The GPLVM kernel of thesis eq. 3.19 (and L316)::

    k(a_i, b_j) = variance * exp(-|a_i - b_j|^2 / (2 lengthscale^2)) + bias
                  + noise * delta_ij                     (delta only for K(Z, Z))

Functional core (all arrays numpy, shapes in the docstrings):

- ``sq_dist(A, B=None)`` -> (N, M) squared Euclidean distances.
- ``se(A, B, variance, lengthscale)`` -> (N, M) squared-exponential part only.
- ``KernelParams(variance=1.0, lengthscale=1.0, bias=0.135, noise=0.01)``: the
  hyperparameters, with ``to_log()`` / ``KernelParams.from_log(theta)`` packing in
  log space in the order of ``KernelParams.NAMES`` = (variance, lengthscale, bias,
  noise); ``with_log(index, value)``; ``copy()``.
- ``kernel_matrix(Z, params, jitter=0.0)`` -> (N, N) full training kernel
  (SE + bias + (noise + jitter) I).
- ``cross_kernel(A, B, params)`` -> (N, M) SE + bias (no white noise), e.g. k_* for
  prediction or K_uf for sparse approximations.
- ``kernel_grads(Z, params, G, Kse=None)`` -> (dZ (N, Q), dlog (4,)): the gradient
  of a scalar f w.r.t. the inputs Z and the log-hyperparameters, given the
  symmetric matrix ``G = df/dK`` for ``K = kernel_matrix(Z, params)``.
- ``cross_kernel_grads(A, B, params, G, Kse=None)`` -> (dA (N, Q), dB (M, Q),
  dlog (4,)): the same for ``K = cross_kernel(A, B, params)`` and a general
  (N, M) ``G = df/dK`` (noise gradient is 0).
- ``se_grad_input(z, B, params, kse=None)`` -> (M, Q) derivative of the (M,)
  vector ``k(z, B)`` w.r.t. the single point ``z`` (Q,).
- ``se_rows(A, Bt, Bsq, neg_half_inv_l2)`` -> (M, N) unit-variance SE rows from
  new points A to a fixed set B given by ``B.T`` and its squared norms (the
  prediction / encoding hot path, in place after one GEMM).

Everything is pure numpy; nothing here allocates more than a few (N, M) arrays.
"""

from dataclasses import dataclass

import numpy as np

__all__ = [
    'KernelParams', 'sq_dist', 'se', 'kernel_matrix', 'cross_kernel', 'kernel_grads',
    'cross_kernel_grads', 'se_grad_input', 'se_rows',
]


def _as_2d(A, name):
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise ValueError(f'{name} must be a 2-D array (N, Q), got shape {A.shape}')
    return A


def sq_dist(A, B=None):
    """
    Squared Euclidean distances between the rows of A and B.

    Parameters
    ----------
    A : array (N, Q)
        First set of points (rows).
    B : array (M, Q), optional
        Defaults to A (then the diagonal is exactly 0 and the result symmetric).

    Returns
    -------
    D2 : array (N, M)
        ``|a_i - b_j|^2``, clipped at 0 against round-off.

    """
    A = _as_2d(A, 'A')
    same = B is None
    B = A if same else _as_2d(B, 'B')
    if A.shape[1] != B.shape[1]:
        raise ValueError(f'A (N, Q) and B (M, Q) need the same Q, got {A.shape} and {B.shape}')
    a2 = np.einsum('ij,ij->i', A, A)
    b2 = a2 if same else np.einsum('ij,ij->i', B, B)
    D2 = a2[:, None] + b2[None, :] - 2.0 * (A @ B.T)
    np.maximum(D2, 0.0, out=D2)
    if same:
        np.fill_diagonal(D2, 0.0)
    return D2


def se_rows(A, Bt, Bsq, neg_half_inv_l2):
    """
    Unit-variance SE kernel rows ``exp(-|a_i - b_j|^2 / (2 l^2))`` to a fixed set.

    Parameters
    ----------
    A : array (M, Q)
        New points (rows).
    Bt : array (Q, N)
        The fixed points, transposed (C-contiguous for speed).
    Bsq : array (N,)
        Their squared norms ``|b_j|^2``.
    neg_half_inv_l2 : float
        ``-1 / (2 l^2)``.

    Returns
    -------
    K : array (M, N)
        C-ordered, freshly allocated (callers may scale it in place).

    """
    d2 = A @ Bt
    d2 *= -2.0
    d2 += Bsq
    d2 += np.einsum('ij,ij->i', A, A)[:, None]
    np.maximum(d2, 0.0, out=d2)
    d2 *= neg_half_inv_l2
    np.exp(d2, out=d2)
    return d2


def se(A, B, variance, lengthscale):
    """
    Squared-exponential kernel ``variance * exp(-|a - b|^2 / (2 lengthscale^2))``.

    Parameters
    ----------
    A : array (N, Q)
        First set of points (rows).
    B : array (M, Q) or None (then B = A and the diagonal is exactly ``variance``)
        Second set of points (rows).
    variance : float
        Signal variance phi (> 0).
    lengthscale : float
        Lengthscale l (> 0), in latent units.

    Returns
    -------
    K : array (N, M)

    """
    A = _as_2d(A, 'A')
    same = B is None
    B = A if same else _as_2d(B, 'B')
    if A.shape[1] != B.shape[1]:
        raise ValueError(f'A (N, Q) and B (M, Q) need the same Q, got {A.shape} and {B.shape}')
    # One GEMM gives c |a - b|^2 + log(variance) with c = -1 / (2 l^2):
    # [-2c A, c |a|^2 + log phi, c] @ [B, 1, |b|^2]^T.
    c = -0.5 / lengthscale ** 2
    logv = np.log(variance)
    a2 = np.einsum('ij,ij->i', A, A)
    b2 = a2 if same else np.einsum('ij,ij->i', B, B)
    n, m, q = A.shape[0], B.shape[0], A.shape[1]
    Aa = np.empty((n, q + 2))
    Aa[:, :q] = A
    Aa[:, :q] *= -2.0 * c
    Aa[:, q] = c * a2 + logv
    Aa[:, q + 1] = c
    Ba = np.empty((m, q + 2))
    Ba[:, :q] = B
    Ba[:, q] = 1.0
    Ba[:, q + 1] = b2
    E = Aa @ Ba.T
    np.minimum(E, logv, out=E)
    np.exp(E, out=E)
    if same:
        E.flat[::n + 1] = variance
    return E


@dataclass
class KernelParams:
    """
    Hyperparameters of the SE + bias + white kernel.

    Attributes
    ----------
    variance : float
        SE signal variance phi (default 1, thesis L844).
    lengthscale : float
        SE lengthscale l (default 1).
    bias : float
        Constant (bias) kernel variance b (default 0.135, thesis L316).
    noise : float
        White-noise variance s^2 (default 0.01).

    """

    variance: float = 1.0
    lengthscale: float = 1.0
    bias: float = 0.135
    noise: float = 0.01

    NAMES = ('variance', 'lengthscale', 'bias', 'noise')

    def __post_init__(self):
        for name in self.NAMES:
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'kernel {name} must be a finite positive float, got {value!r}')
            setattr(self, name, value)

    def to_log(self):
        """Return the log-hyperparameters (4,) in the order of ``NAMES``."""
        return np.log([self.variance, self.lengthscale, self.bias, self.noise])

    @classmethod
    def from_log(cls, theta):
        """Build from log-hyperparameters ``theta`` (4,) in the order of ``NAMES``."""
        theta = np.asarray(theta, dtype=float).ravel()
        if theta.shape != (4,):
            raise ValueError(f'theta must have shape (4,), got {theta.shape}')
        if not np.all(np.isfinite(theta)):
            raise ValueError(f'theta must be finite, got {theta}')
        v = np.exp(np.clip(theta, -700.0, 700.0)).tolist()
        # exp of a finite, clipped value is finite and positive: skip re-validation
        obj = cls.__new__(cls)
        obj.variance, obj.lengthscale, obj.bias, obj.noise = v
        return obj

    def with_log(self, index, value):
        """Return a copy with log-hyperparameter ``index`` set to ``value``."""
        theta = self.to_log()
        theta[index] = value
        return KernelParams.from_log(theta)

    def copy(self):
        """Return an independent copy."""
        return KernelParams(self.variance, self.lengthscale, self.bias, self.noise)

    def as_dict(self):
        """Return the hyperparameters as a plain dict of floats."""
        return {name: getattr(self, name) for name in self.NAMES}

    @classmethod
    def check_names(cls, names, argument):
        """
        Return hyperparameter names as a tuple, each checked against ``NAMES``.

        Parameters
        ----------
        names : str or iterable of str
            One name or several.
        argument : str
            The caller's argument name, for the error message.

        Returns
        -------
        tuple of str

        Raises
        ------
        ValueError
            If a name is not one of ``NAMES``.

        """
        names = (names,) if isinstance(names, str) else tuple(names)
        for name in names:
            if name not in cls.NAMES:
                raise ValueError(f'{argument} names must be in {cls.NAMES}, got {name!r}')
        return names


def kernel_matrix(Z, params, jitter=0.0, return_se=False):
    """
    Full training kernel ``K = SE(Z, Z) + bias + (noise + jitter) I``.

    Parameters
    ----------
    Z : array (N, Q)
        Latent points (rows).
    params : KernelParams
        Kernel hyperparameters.
    jitter : float
        Extra diagonal added for numerical stability.
    return_se : bool
        Also return the SE part (N, N) (needed by ``kernel_grads``).

    Returns
    -------
    K : array (N, N)
    Kse : array (N, N), only if ``return_se``

    """
    Kse = se(Z, None, params.variance, params.lengthscale)
    K = Kse + params.bias
    K.flat[::K.shape[0] + 1] += params.noise + jitter
    if return_se:
        return K, Kse
    return K


def cross_kernel(A, B, params):
    """
    Cross kernel ``SE(A, B) + bias`` without the white-noise term.

    Parameters
    ----------
    A : array (N, Q)
        First set of points (rows).
    B : array (M, Q)
        Second set of points (rows).
    params : KernelParams
        Kernel hyperparameters.

    Returns
    -------
    K : array (N, M)

    """
    K = se(A, B, params.variance, params.lengthscale)
    K += params.bias
    return K


def kernel_grads(Z, params, G, Kse=None):
    """
    Chain rule through ``K = kernel_matrix(Z, params)``.

    Parameters
    ----------
    Z : array (N, Q)
        The inputs K was built from.
    params : KernelParams
        Its hyperparameters.
    G : array (N, N)
        Symmetric ``df/dK`` of some scalar f (treating K's entries as independent).
    Kse : array (N, N), optional
        The SE part, if already computed.

    Returns
    -------
    dZ : array (N, Q)
        df/dZ.
    dlog : array (4,)
        df/d log(variance, lengthscale, bias, noise).

    """
    Z = _as_2d(Z, 'Z')
    if Kse is None:
        Kse = se(Z, None, params.variance, params.lengthscale)
    l2 = params.lengthscale ** 2
    W = G * Kse
    dlog = np.empty(4)
    dlog[0] = W.sum()
    # dK_se/dlog l = K_se * r^2 / l^2; r^2 recovered from Kse would lose precision, so
    # use the identity sum W_ij r_ij^2 = 2 sum_i w_i |z_i|^2 - 2 sum_ij W_ij z_i.z_j
    # (W symmetric), w_i = row sums.
    w = W.sum(axis=1)
    WZ = W @ Z
    dlog[1] = (2.0 * np.dot(w, np.einsum('ij,ij->i', Z, Z)) - 2.0 * np.sum(WZ * Z)) / l2
    dlog[2] = params.bias * G.sum()
    dlog[3] = params.noise * np.trace(G)
    # d/dz_i of sum_jk G_jk K_jk = 2 sum_j G_ij dK_ij/dz_i = -2/l^2 sum_j W_ij (z_i - z_j)
    dZ = (-2.0 / l2) * (w[:, None] * Z - WZ)
    return dZ, dlog


def cross_kernel_grads(A, B, params, G, Kse=None):
    """
    Chain rule through ``K = cross_kernel(A, B, params)``.

    Parameters
    ----------
    A : array (N, Q)
        The points of K's rows.
    B : array (M, Q)
        The points of K's columns.
    params : KernelParams
        Hyperparameters of K.
    G : array (N, M)
        ``df/dK``.
    Kse : array (N, M), optional
        The SE part ``se(A, B, ...)``, if already computed.

    Returns
    -------
    dA : array (N, Q)
    dB : array (M, Q)
    dlog : array (4,)
        Gradient w.r.t. log(variance, lengthscale, bias, noise); the noise entry is 0.

    """
    A = _as_2d(A, 'A')
    B = _as_2d(B, 'B')
    if Kse is None:
        Kse = se(A, B, params.variance, params.lengthscale)
    l2 = params.lengthscale ** 2
    W = G * Kse
    wa = W.sum(axis=1)
    wb = W.sum(axis=0)
    WB = W @ B
    WtA = W.T @ A
    dlog = np.empty(4)
    dlog[0] = W.sum()
    r2w = (np.dot(wa, np.einsum('ij,ij->i', A, A)) + np.dot(wb, np.einsum('ij,ij->i', B, B))
           - 2.0 * np.sum(WB * A))
    dlog[1] = r2w / l2
    dlog[2] = params.bias * G.sum()
    dlog[3] = 0.0
    dA = (-1.0 / l2) * (wa[:, None] * A - WB)
    dB = (-1.0 / l2) * (wb[:, None] * B - WtA)
    return dA, dB, dlog


def se_grad_input(z, B, params, kse=None):
    """
    Differentiate the vector ``k(z, B)`` (M,) w.r.t. a single input point z.

    Parameters
    ----------
    z : array (Q,)
        One latent point.
    B : array (M, Q)
        Second set of points (rows).
    params : KernelParams
        Kernel hyperparameters.
    kse : array (M,), optional
        ``se(z[None], B, ...)[0]`` if already computed.

    Returns
    -------
    dk : array (M, Q)
        ``dk_j/dz = -k_se(z, b_j) (z - b_j) / l^2`` (the bias part is constant).

    """
    z = np.asarray(z, dtype=float).ravel()
    if kse is None:
        kse = se(z[None, :], B, params.variance, params.lengthscale)[0]
    return (-kse / params.lengthscale ** 2)[:, None] * (z[None, :] - B)
