"""
Normalised Gaussian radial basis functions on a regular grid (thesis eq. 5.7).

``b_i(x) = K(x - c_i) / sum_j K(x - c_j)`` with a squared-exponential kernel
``K(d) = exp(-sum_k d_k^2 / (2 sigma_k^2))`` around centres ``c_i`` on a regular
``n_1 x ... x n_Q`` grid over a box.

Separability
------------
On a grid the kernel factorises over the dimensions and so does its sum over all
centres, ``sum_j K(x - c_j) = prod_k sum_i exp(-(x_k - c_{k,i})^2 / (2 sigma_k^2))``.
The normalised feature vector is therefore the outer product of ``Q`` normalised
1-D feature vectors. :meth:`RBFGrid.active` exploits this and, for locality, keeps
in each dimension only the ``window`` centres nearest to ``x`` (renormalised over
the kept ones, so the features still sum to exactly 1): an evaluation costs
``O(Q window + window^Q)`` instead of ``O(prod n_k)``, which makes a 20^4 grid cheap.

Choices (the thesis says only "width chosen to yield a suitable overlap")
-------------------------------------------------------------------------
- ``sigma_k = width * spacing_k`` with ``width = 0.6``: neighbouring features
  overlap (value 0.25 of the peak half-way between centres before normalisation)
  while a feature is still local.
- ``window`` is the smallest even number of centres such that the nearest centre
  left out has (unnormalised) kernel value below ``tol = 1e-2`` of the peak; for
  ``width = 0.6`` that is 4 centres per dimension (256 active features in 4-D).
- Points outside the box are clamped to the box for the feature evaluation (the
  learner terminates episodes at the box boundary anyway).

"""

import numpy as np

__all__ = ['RBFGrid']


class RBFGrid:
    """
    Normalised Gaussian RBFs on a regular grid over a box.

    Parameters
    ----------
    lower, upper : array_like, shape (Q,)
        Box corners. Centres lie on ``linspace(lower_k, upper_k, n_k)``.
    n : int or array_like of int, shape (Q,)
        Centres per dimension (>= 2).
    width : float
        Kernel standard deviation in units of the grid spacing.
    window : int, optional
        Centres kept per dimension (default from ``tol``; ``window >= n_k`` gives
        the exact, untruncated features).
    tol : float
        Truncation tolerance used to choose ``window``.

    """

    def __init__(self, lower, upper, n=20, *, width=0.6, window=None, tol=1e-2):
        lower = np.atleast_1d(np.asarray(lower, dtype=float))
        upper = np.atleast_1d(np.asarray(upper, dtype=float))
        if lower.ndim != 1 or lower.shape != upper.shape:
            raise ValueError(f'lower and upper must both have shape (Q,), got {lower.shape} '
                             f'and {upper.shape}')
        if not np.all(upper > lower):
            raise ValueError('upper must exceed lower in every dimension')
        q = lower.size
        n = np.broadcast_to(np.asarray(n, dtype=int), (q,)).copy()
        if np.any(n < 2):
            raise ValueError(f'n must be >= 2 per dimension, got {n}')
        if not width > 0:
            raise ValueError(f'width must be positive, got {width}')
        self.lower = lower
        self.upper = upper
        self.n = n
        self.width = float(width)
        self.spacing = (upper - lower) / (n - 1)
        self.sigma = self.width * self.spacing
        if window is None:
            reach = self.width * np.sqrt(2.0 * np.log(1.0 / tol))
            window = 2 * int(np.ceil(reach))
        self.window = np.minimum(int(window), n)
        self.size = int(np.prod(n))
        # row-major strides of the flattened grid index
        self.strides = np.array([int(np.prod(n[k + 1:])) for k in range(q)], dtype=np.int64)
        # offsets of the window^Q block relative to its first corner
        grids = np.meshgrid(*[np.arange(w) for w in self.window], indexing='ij')
        self._block = sum(g.ravel() * s for g, s in zip(grids, self.strides)).astype(np.int64)
        self.tol = float(tol)
        self._inv_spacing = 1.0 / self.spacing
        self._g_coef = -0.5 / self.width ** 2
        self._arange = [np.arange(w, dtype=float) for w in self.window]
        self._steps = np.array([-1.0, 0.0, 1.0])
        self._nm1 = (n - 1).astype(float)
        self._nmw = (n - self.window).astype(np.int64)
        L = int(self.window[0]) + 2
        self._ext_arange = np.arange(L, dtype=np.int64)
        if np.all(n >= L):
            grids = np.meshgrid(*[np.arange(L)] * q, indexing='ij')
            self._ext_block = sum(g.ravel() * s for g, s in zip(grids, self.strides)
                                  ).astype(np.int64)

    @property
    def dim(self):
        """Return the number of input dimensions Q."""
        return self.lower.size

    def centres(self, k=None):
        """
        Return the grid centres.

        Parameters
        ----------
        k : int, optional
            Only the centres of dimension ``k``, shape (n_k,).

        Returns
        -------
        numpy.ndarray, shape (M, Q) or (n_k,)

        """
        axes = [np.linspace(lo, hi, m) for lo, hi, m in zip(self.lower, self.upper, self.n)]
        if k is not None:
            return axes[k]
        grids = np.meshgrid(*axes, indexing='ij')
        return np.stack([g.ravel() for g in grids], axis=-1)

    def _check(self, X):
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f'X must have shape (N, {self.dim}), got {X.shape}')
        return X

    def active(self, X, check=True):
        """
        Return the active features of each point (separable, truncated evaluation).

        Parameters
        ----------
        X : array_like, shape (N, Q)
            Points.
        check : bool
            Validate the shape (inner loops pass False).

        Returns
        -------
        idx : numpy.ndarray of int64, shape (N, K)
            Flat grid indices of the ``K = prod(window)`` kept features (unique per row).
        val : numpy.ndarray, shape (N, K)
            Their normalised values; each row sums to 1.

        """
        if check:
            X = self._check(X)
        n_pts = X.shape[0]
        idx = None
        val = None
        for k in range(self.dim):
            w = self.window[k]
            u = X[:, k] - self.lower[k]
            u *= self._inv_spacing[k]
            np.minimum(np.maximum(u, 0.0, out=u), self.n[k] - 1.0, out=u)
            first = np.floor(u).astype(np.int64)
            first -= w // 2 - 1
            np.minimum(np.maximum(first, 0, out=first), self.n[k] - w, out=first)
            d = (first - u)[:, None] + self._arange[k]
            d *= d
            d *= self._g_coef
            g = np.exp(d, out=d)
            g /= g.sum(axis=1)[:, None]
            first *= self.strides[k]
            if idx is None:
                idx, val = first, g
            else:
                idx += first
                val = (val[:, :, None] * g[:, None, :]).reshape(n_pts, -1)
        return idx[:, None] + self._block, val

    def stencil_supported(self, delta):
        """
        Tell whether :meth:`stencil` applies to per-dimension steps ``delta``.

        Parameters
        ----------
        delta : array_like, shape (Q,)
            Step size per dimension (``dt`` times the action magnitude).

        Returns
        -------
        bool
            True when every dimension has the same window, at least ``window + 2``
            centres, and ``|delta_k|`` is below one grid spacing (so a step moves a
            window by at most one centre).

        """
        delta = np.abs(np.asarray(delta, dtype=float))
        return (delta.shape == (self.dim,) and np.all(self.window == self.window[0])
                and np.all(self.n >= self.window[0] + 2) and np.all(delta < self.spacing))

    def stencil(self, X, delta):
        """
        Features of ``x + s delta_k e_k`` (s in -1, 0, 1) on an extended window.

        For every point the window of ``L = window + 2`` centres per dimension around
        its own window contains the windows of all its neighbours ``x + s delta``, so
        the value of every axis and diagonal neighbour follows from one gathered
        ``L^Q`` block of weights by contracting one dimension at a time (the
        separability of the features). Features outside a point's own window are 0,
        inside they equal those of :meth:`active`.

        Parameters
        ----------
        X : numpy.ndarray, shape (B, Q)
            Points.
        delta : numpy.ndarray, shape (Q,)
            Must pass :meth:`stencil_supported`.

        Returns
        -------
        idx : numpy.ndarray of int64, shape (B, L^Q)
            Flat indices of the extended block (row-major, dimension 0 slowest).
        G : numpy.ndarray, shape (B, Q, 3, L)
            1-D normalised features per dimension for the offsets -1, 0, +1.

        """
        w = int(self.window[0])
        u = (X[:, :, None] + self._steps * delta[:, None] - self.lower[:, None]) \
            * self._inv_spacing[:, None]
        np.minimum(np.maximum(u, 0.0, out=u), self._nm1[:, None], out=u)
        f = np.floor(u).astype(np.int64)
        f -= w // 2 - 1
        np.minimum(np.maximum(f, 0, out=f), self._nmw[:, None], out=f)
        e = np.minimum(np.maximum(f[:, :, 1] - 1, 0), self._nmw - 2)
        pos = e[:, :, None, None] + self._ext_arange
        rel = pos - f[:, :, :, None]
        d = pos - u[:, :, :, None]
        d *= d
        d *= self._g_coef
        g = np.exp(d, out=d)
        g *= (rel >= 0) & (rel < w)
        g /= g.sum(axis=3)[:, :, :, None]
        idx = (e * self.strides).sum(axis=1)[:, None] + self._ext_block
        return idx, g

    def dense(self, X):
        """
        Return the full, untruncated feature matrix (for tests and small grids).

        Parameters
        ----------
        X : array_like, shape (N, Q)
            Points.

        Returns
        -------
        numpy.ndarray, shape (N, M)
            ``b(x)`` for every point, rows summing to 1.

        """
        X = self._check(X)
        C = self.centres()
        d2 = (((X[:, None, :] - C[None, :, :]) / self.sigma) ** 2).sum(-1)
        K = np.exp(-0.5 * d2)
        return K / K.sum(axis=1, keepdims=True)

    def to_sparse_dense(self, X):
        """
        Return the truncated features scattered into a dense (N, M) matrix.

        Parameters
        ----------
        X : array_like, shape (N, Q)
            Points.

        Returns
        -------
        numpy.ndarray, shape (N, M)

        """
        idx, val = self.active(X)
        out = np.zeros((idx.shape[0], self.size))
        np.put_along_axis(out, idx, val, axis=1)
        return out

    def settings(self):
        """Return the constructor settings as a JSON-serialisable dict."""
        return {'lower': self.lower.tolist(), 'upper': self.upper.tolist(),
                'n': self.n.tolist(), 'width': self.width,
                'window': int(self.window.max()), 'tol': self.tol}
