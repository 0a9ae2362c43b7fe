"""
Gaussian process dynamics prior over latent sequences (GPDM, thesis 2.2.2.2, L281-283).

Wang et al.'s GPDM models the latent trajectory as an autoregressive GP: the output
``x_out[t]`` of each transition is a GP function of its input ``z_t`` with kernel

    k(a, b) = phi_se exp(-|a - b|^2 / (2 l^2)) + phi_lin a^T b + sigma^2 delta_ab,

independently for each of the Q latent dimensions. Integrating out the GP mapping
gives the negative log prior over the M transitions (inputs ``X_in`` (M, Q), outputs
``X_out`` (M, Q), ``K = k(X_in, X_in)`` (M, M)):

    -log p(Z) = Q/2 log|K| + 1/2 tr(K^-1 X_out X_out^T) + M Q/2 log(2 pi).

The thesis defined the dynamics on the *differences* ``x_out[t] = z_{t+1} - z_t``
(default ``mode='differences'``; ``mode='next'`` uses ``z_{t+1}`` as Wang et al.) and
fixed the kernel by hand instead of learning it: ``l = 2.236`` (inverse width 0.2),
``phi_se = phi_lin = 0.01``, ``sigma^2 = 1e-6`` (L283 and L1131). Only transitions
inside a sequence count: with several sequences the last point of one and the first
of the next are not linked. ``K`` is factorised with :func:`scipy.linalg.cho_factor`;
if it is not numerically positive definite, jitter is added (10x at a time).

Protocol for :class:`latent_control.gplvm.GPLVM` (option ``dynamics='gpdm'``):
``GPDMPrior(sequences, latent_dim, **settings).value_and_grad(Z)`` returns the
negative log prior (float, nats, constants included) and its gradient (N, Q) w.r.t.
the latent points; the model adds both to its objective. The dynamics prior has no
term for the first point of each sequence, so keep the model's ``N(0, I)`` latent
prior on (or another prior on location and scale): alone, shrinking the whole latent
configuration lowers this prior without bound through the ``log|K|`` term.
"""

from latent_control.latent_checks import check_latent_dim, check_matrix, check_positive
from latent_control.resampling import sequence_groups
import numpy as np
from scipy.linalg import cho_factor, cho_solve, LinAlgError
from scipy.linalg.lapack import dpotri

__all__ = ['GPDMPrior', 'transitions']

_LOG_2PI = np.log(2.0 * np.pi)
_MODES = ('differences', 'next')


def transitions(sequences, n_rows):
    """
    Index pairs (t, t+1) of consecutive points inside each sequence.

    Parameters
    ----------
    sequences : array_like, shape (N,), int, or None
        Sequence label of each row (rows of one sequence in time order); None means
        all rows form one sequence in row order.
    n_rows : int
        Number of latent points N.

    Returns
    -------
    src, dst : ndarray, shape (M,), int
        Rows of the transition inputs ``z_t`` and of their successors ``z_{t+1}``;
        ``M = N - S`` for S sequences.

    """
    if sequences is None:
        rows = np.arange(n_rows)
        return rows[:-1], rows[1:]
    _, groups = sequence_groups(sequences, n_rows)
    src = np.concatenate([g[:-1] for g in groups])
    dst = np.concatenate([g[1:] for g in groups])
    return src, dst


def _inverse_from_cholesky(L):
    """Return the symmetric inverse of ``L L^T`` from its lower Cholesky factor ``L``."""
    inv, info = dpotri(L, lower=1)
    if info != 0:
        raise LinAlgError(f'dpotri failed (info {info})')
    Kinv = np.tril(inv)
    Kinv += Kinv.T
    Kinv[np.diag_indices_from(Kinv)] *= 0.5
    return Kinv


class GPDMPrior:
    """
    Negative log GPDM dynamics prior with fixed SE + linear + noise kernel.

    Parameters
    ----------
    sequences : array_like, shape (N,), int, or None
        Sequence label of each latent point (rows of one sequence in time order);
        None: all N points form one sequence in row order.
    latent_dim : int
        Latent dimensionality Q.
    lengthscale : float
        SE lengthscale ``l`` (latent units), default ``sqrt(5) = 2.236``.
    se_variance : float
        SE variance ``phi_se``, default 0.01.
    linear_variance : float
        Linear-kernel variance ``phi_lin``, default 0.01.
    noise : float
        White-noise variance ``sigma^2``, default 1e-6.
    mode : {'differences', 'next'}
        Transition outputs: ``z_{t+1} - z_t`` (thesis) or ``z_{t+1}`` (Wang et al.).
    n_rows : int, optional
        Number of latent points N; required when ``sequences`` is None.

    Attributes
    ----------
    src, dst : ndarray, shape (M,), int
        Rows of the transition inputs and their successors.
    last_jitter : float
        Jitter added to ``K``'s diagonal in the last evaluation (0 if none).

    """

    def __init__(self, sequences, latent_dim, *, lengthscale=np.sqrt(5.0), se_variance=0.01,
                 linear_variance=0.01, noise=1e-6, mode='differences', n_rows=None):
        self.latent_dim = check_latent_dim(latent_dim)
        self.lengthscale = check_positive('lengthscale', lengthscale)
        self.se_variance = check_positive('se_variance', se_variance, strict=False)
        self.linear_variance = check_positive('linear_variance', linear_variance, strict=False)
        self.noise = check_positive('noise', noise)
        if mode not in _MODES:
            raise ValueError(f'mode must be one of {_MODES}; got {mode!r}')
        if sequences is None:
            if n_rows is None:
                raise ValueError('n_rows is required when sequences is None '
                                 '(all rows then form one sequence)')
            n = int(n_rows)
        else:
            seq = np.asarray(sequences)
            if seq.ndim != 1:
                raise ValueError(f'sequences must have shape (N,); got {seq.shape}')
            n = seq.shape[0]
            if n_rows is not None and n_rows != n:
                raise ValueError(f'sequences must have shape ({n_rows},); got {seq.shape}')
        self.src, self.dst = transitions(sequences, n)
        if self.src.size == 0:
            raise ValueError('the GPDM prior needs at least one sequence with 2 or more points')
        self.n_rows = n
        self.mode = mode
        self.last_jitter = 0.0

    @property
    def n_transitions(self):
        """Return the number of transitions M."""
        return self.src.size

    def _check(self, Z):
        return check_matrix('Z', Z, (self.n_rows, self.latent_dim))

    def _io(self, Z):
        X_in = Z[self.src]
        X_out = Z[self.dst] - X_in if self.mode == 'differences' else Z[self.dst]
        return X_in, X_out

    def kernel(self, A, B=None):
        """
        Dynamics kernel matrix (SE + linear; white noise only when ``B`` is None).

        Parameters
        ----------
        A : ndarray, shape (M, Q)
            Inputs.
        B : ndarray, shape (P, Q), optional
            Second inputs; default ``A`` (then ``noise`` is added on the diagonal).

        Returns
        -------
        K : ndarray, shape (M, P)
        Kse : ndarray, shape (M, P)
            The SE part alone.

        """
        same = B is None
        B = A if same else B
        AB = A @ B.T
        Kse = AB * 2.0
        Kse -= np.sum(A ** 2, 1)[:, None]
        Kse -= np.sum(B ** 2, 1)[None, :]
        np.minimum(Kse, 0.0, out=Kse)                 # -|a - b|^2
        Kse *= 0.5 / self.lengthscale ** 2
        np.exp(Kse, out=Kse)
        Kse *= self.se_variance
        K = AB
        K *= self.linear_variance
        K += Kse
        if same:
            K[np.diag_indices_from(K)] += self.noise
        return K, Kse

    def _factor(self, K):
        jitter = 0.0
        scale = max(np.mean(np.diag(K)), self.noise)
        for _ in range(8):
            try:
                if jitter > 0:
                    Kj = K.copy()
                    Kj[np.diag_indices_from(Kj)] += jitter
                else:
                    Kj = K
                factor = cho_factor(Kj, lower=True, check_finite=False)
                if np.all(np.diag(factor[0]) > 0):
                    self.last_jitter = jitter
                    return factor
            except LinAlgError:
                pass
            jitter = scale * 1e-9 if jitter == 0 else jitter * 10.0
        raise LinAlgError('GPDM dynamics kernel is not positive definite even with jitter '
                          f'{jitter / 10.0:.3g}')

    def value_and_grad(self, Z):
        """
        Negative log dynamics prior and its gradient.

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Latent points (rows as in ``sequences``).

        Returns
        -------
        value : float
            ``Q/2 log|K| + 1/2 tr(K^-1 X_out X_out^T) + M Q/2 log 2 pi`` (nats).
        grad : ndarray, shape (N, Q)
            Its gradient w.r.t. Z (through both the kernel inputs and the outputs).

        """
        Z = self._check(Z)
        Q, M = self.latent_dim, self.n_transitions
        X_in, X_out = self._io(Z)
        K, Kse = self.kernel(X_in)
        factor = self._factor(K)
        alpha = cho_solve(factor, X_out, check_finite=False)          # K^-1 X_out
        Kinv = _inverse_from_cholesky(factor[0])
        logdet = 2.0 * np.sum(np.log(np.diag(factor[0])))
        value = 0.5 * Q * logdet + 0.5 * np.sum(X_out * alpha) + 0.5 * M * Q * _LOG_2PI
        # dvalue/dK (symmetric) and the kernel-input gradient
        G = 0.5 * (Q * Kinv - alpha @ alpha.T)
        H = G * Kse
        d_in = (-2.0 / self.lengthscale ** 2) * (H.sum(1)[:, None] * X_in - H @ X_in)
        d_in += 2.0 * self.linear_variance * (G @ X_in)
        grad = np.zeros_like(Z)
        grad[self.src] += d_in
        grad[self.dst] += alpha
        if self.mode == 'differences':
            grad[self.src] -= alpha
        return float(value), grad

    def predict_next(self, Z, z):
        """
        Mean GPDM prediction of the next latent point(s).

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Training latent points defining the transitions.
        z : array_like, shape (Q,) or (P, Q)
            Current latent point(s).

        Returns
        -------
        ndarray, shape (Q,) or (P, Q)
            ``E[z_{t+1} | z_t = z]`` (for ``mode='differences'`` the predicted step
            added to ``z``).

        """
        Z = self._check(Z)
        z = np.asarray(z, dtype=float)
        single = z.ndim == 1
        zz = np.atleast_2d(z)
        if zz.ndim != 2 or zz.shape[1] != self.latent_dim:
            raise ValueError(f'z must have shape (Q,) or (P, Q) with Q = {self.latent_dim}; '
                             f'got {z.shape}')
        X_in, X_out = self._io(Z)
        K, _ = self.kernel(X_in)
        alpha = cho_solve(self._factor(K), X_out, check_finite=False)
        ks, _ = self.kernel(zz, X_in)
        out = ks @ alpha
        if self.mode == 'differences':
            out = out + zz
        return out[0] if single else out
