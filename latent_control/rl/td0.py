"""
TD(0) V-learning with a linear RBF value function (thesis 5.4.2, eq. 5.7-5.10).

``V(z) = w^T b(z)``; after each step the temporal difference
``delta_t = r_t + gamma V(z_{t+1}) - V(z_t)`` (eq. 5.8) updates
``w <- w + alpha delta_t b(z_t)`` (eq. 5.10). At a terminal transition (an episode
aborted with the penalty) the successor value is not bootstrapped: ``delta_t = r_t -
V(z_t)``. When an episode merely runs out of steps the last transition is
bootstrapped as usual (the time limit is not part of the state).

Everything is vectorised over ``B`` independent agents (trials): the weights are a
``(B, M)`` array and one call updates every agent.
"""

import numpy as np

__all__ = ['td_error', 'td_update', 'batch_values', 'ValueFunction']


def batch_values(W, idx, val):
    """
    Evaluate ``V = w_b^T b(z)`` for points belonging to agents.

    Parameters
    ----------
    W : numpy.ndarray, shape (B, M)
        Weights of every agent.
    idx, val : numpy.ndarray, shape (B, P, K)
        Active feature indices and values (:meth:`RBFGrid.active`) of ``P`` points
        per agent.

    Returns
    -------
    numpy.ndarray, shape (B, P)

    """
    b = W.shape[0]
    gathered = np.take_along_axis(W, idx.reshape(b, -1), axis=1).reshape(idx.shape)
    return np.einsum('bpk,bpk->bp', gathered, val)


def td_error(r, v, v_next, gamma, terminal):
    """
    Return the temporal difference (eq. 5.8).

    Parameters
    ----------
    r, v, v_next : numpy.ndarray, shape (B,)
        Reward, ``V(z_t)`` and ``V(z_{t+1})``.
    gamma : float
        Discount factor.
    terminal : numpy.ndarray of bool, shape (B,)
        Transitions into a terminal (aborted) state: no bootstrap.

    Returns
    -------
    numpy.ndarray, shape (B,)

    """
    return r + gamma * np.where(terminal, 0.0, v_next) - v


def td_update(W, idx, val, delta, alpha, mask=None):
    """
    Apply ``w_b <- w_b + alpha delta_b b(z_b)`` in place (eq. 5.10).

    Parameters
    ----------
    W : numpy.ndarray, shape (B, M)
        Weights, modified in place.
    idx, val : numpy.ndarray, shape (B, K)
        Active features of ``z_t`` per agent (indices unique within a row).
    delta : numpy.ndarray, shape (B,)
        Temporal differences.
    alpha : float
        Learning rate.
    mask : numpy.ndarray of bool, shape (B,), optional
        Only these agents learn.

    Returns
    -------
    numpy.ndarray
        ``W``.

    """
    step = alpha * delta
    if mask is not None:
        step = np.where(mask, step, 0.0)
    flat = idx + (np.arange(W.shape[0], dtype=np.int64) * W.shape[1])[:, None]
    W.reshape(-1)[flat] += step[:, None] * val
    return W


class ValueFunction:
    """
    A learnt value function ``V(z) = w^T b(z)`` over an :class:`RBFGrid`.

    Parameters
    ----------
    grid : latent_control.rl.features.RBFGrid
        Basis functions.
    weights : array_like, shape (M,)
        Weights.
    meta : dict, optional
        JSON-serialisable information (task, learner, settings, model reference).

    """

    def __init__(self, grid, weights, meta=None):
        weights = np.asarray(weights, dtype=float)
        if weights.shape != (grid.size,):
            raise ValueError(f'weights must have shape ({grid.size},), got {weights.shape}')
        self.grid = grid
        self.weights = weights
        self.meta = dict(meta or {})

    @property
    def dim(self):
        """Return the input dimension Q."""
        return self.grid.dim

    def value(self, Z):
        """
        Evaluate the value function.

        Parameters
        ----------
        Z : array_like, shape (N, Q) or (Q,)
            Points (latent or full state space).

        Returns
        -------
        numpy.ndarray, shape (N,) (or a float for a single point)

        """
        Z = np.asarray(Z, dtype=float)
        single = Z.ndim == 1
        if single:
            Z = Z[None, :]
        idx, val = self.grid.active(Z)
        v = np.einsum('nk,nk->n', self.weights[idx], val)
        return float(v[0]) if single else v

    def __call__(self, Z):
        """Evaluate the value function (alias of :meth:`value`)."""
        return self.value(Z)

    def save(self, path, *, model_path=None):
        """
        Write the value function to an ``.npz`` file (no pickle).

        Parameters
        ----------
        path : str or os.PathLike
            File name.
        model_path : str, optional
            File of the latent model this value function belongs to; its path and
            SHA-256 are stored, and :meth:`load` can check them.

        """
        from latent_control.rl.value_file import save_value_function
        save_value_function(path, self, model_path=model_path)

    @classmethod
    def load(cls, path, *, check_model=True):
        """
        Read a value function written by :meth:`save`.

        Parameters
        ----------
        path : str or os.PathLike
            File name.
        check_model : bool
            Raise ``ValueError`` when the referenced model file exists but its
            SHA-256 differs from the one stored.

        Returns
        -------
        ValueFunction

        """
        from latent_control.rl.value_file import load_value_function
        return load_value_function(path, check_model=check_model)
