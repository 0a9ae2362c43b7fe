"""
Soft-max policy with one-step look-ahead (thesis eq. 5.11-5.12).

``Q(z, u_i) = V(z + dt u_i)`` (eq. 5.12, the latent transition ``f(z, u) = u``) and
``p(u_i | z) = exp(beta Q(z, u_i)) / sum_j exp(beta Q(z, u_j))`` (eq. 5.11, with the
normalising exponential that the printed equation drops). Probabilities are computed
with the maximum subtracted (numerically stable; mathematically the same).
"""

import numpy as np

__all__ = ['axis_actions', 'softmax_probabilities', 'sample_actions', 'softmax_step',
           'box_lookahead']


def axis_actions(dim, magnitude=0.1, diagonals=False):
    """
    Return the discrete action set: +-magnitude along every axis (and diagonals).

    Parameters
    ----------
    dim : int
        State dimension Q.
    magnitude : float
        Speed along an axis (state units per unit time).
    diagonals : bool
        Also the ``2 Q (Q - 1)`` diagonal actions ``magnitude (+-e_i +- e_j)`` (5.5.2;
        a diagonal is the sum of two axis actions, as on a grid with 8 neighbours).

    Returns
    -------
    numpy.ndarray, shape (A, Q)
        ``A = 2 Q`` (or ``2 Q^2`` with diagonals).

    """
    dim = int(dim)
    if dim < 1:
        raise ValueError(f'dim must be >= 1, got {dim}')
    eye = np.eye(dim)
    acts = [s * eye[i] for i in range(dim) for s in (1.0, -1.0)]
    if diagonals:
        for i in range(dim):
            for j in range(i + 1, dim):
                for si in (1.0, -1.0):
                    for sj in (1.0, -1.0):
                        acts.append(si * eye[i] + sj * eye[j])
    return magnitude * np.array(acts)


def softmax_probabilities(q, beta):
    """
    Return Boltzmann probabilities over actions (eq. 5.11).

    Parameters
    ----------
    q : array_like, shape (..., A)
        Action values ``Q(z, u_i)``.
    beta : float
        Inverse temperature.

    Returns
    -------
    numpy.ndarray, shape (..., A)

    """
    q = np.asarray(q, dtype=float)
    e = np.exp(beta * (q - q.max(axis=-1, keepdims=True)))
    return e / e.sum(axis=-1, keepdims=True)


def sample_actions(q, beta, rng, greedy=False):
    """
    Draw one action per row from the soft-max (or take the arg-max).

    Parameters
    ----------
    q : numpy.ndarray, shape (B, A)
        Action values.
    beta : float
        Inverse temperature.
    rng : numpy.random.Generator
        Random generator.
    greedy : bool
        Take the arg-max instead of sampling.

    Returns
    -------
    numpy.ndarray of int, shape (B,)

    """
    if greedy:
        return np.argmax(q, axis=1)
    p = softmax_probabilities(q, beta)
    c = np.cumsum(p, axis=1)
    u = rng.random((q.shape[0], 1)) * c[:, -1:]
    return np.minimum((c < u).sum(axis=1), q.shape[1] - 1)


def softmax_step(value_fn, z, actions, dt, beta, rng=None, greedy=False, box='auto',
                 penalty=-1.0):
    """
    Choose an action by soft-max look-ahead and return the next (latent) point.

    With a box the look-ahead value of a candidate outside it is ``penalty``
    (:func:`box_lookahead`), the rule the value function was trained with when its
    ``meta['box_penalty']`` is set.

    Parameters
    ----------
    value_fn : ValueFunction or callable
        ``value_fn.value(Z)`` (or ``value_fn(Z)``) -> (N,) for Z (N, Q).
    z : array_like, shape (Q,)
        Current point.
    actions : array_like, shape (A, Q)
        Discrete action set.
    dt : float
        Time step (s).
    beta : float
        Inverse temperature.
    rng : numpy.random.Generator, optional
        Needed unless ``greedy``.
    greedy : bool
        Take the action with the highest look-ahead value.
    box : 'auto', None or (lower (Q,), upper (Q,))
        ``'auto'``: the box of ``value_fn.grid`` with the penalty
        ``value_fn.meta['box_penalty']`` when that is set (not None), else no rule;
        None: no rule; a pair: that box with ``penalty``.
    penalty : float
        Value of the candidates outside an explicitly given ``box``.

    Returns
    -------
    z_next : numpy.ndarray, shape (Q,)
        ``z + dt u_i``.
    index : int
        Chosen action ``i``.

    """
    z = np.asarray(z, dtype=float)
    actions = np.asarray(actions, dtype=float)
    if z.ndim != 1:
        raise ValueError(f'z must have shape (Q,), got {z.shape}')
    if actions.ndim != 2 or actions.shape[1] != z.size:
        raise ValueError(f'actions must have shape (A, {z.size}), got {actions.shape}')
    if rng is None and not greedy:
        raise ValueError('rng (numpy.random.Generator) is required unless greedy=True')
    cand = z[None, :] + dt * actions
    fn = value_fn.value if hasattr(value_fn, 'value') else value_fn
    q = np.array(fn(cand), dtype=float).reshape(1, -1)
    if isinstance(box, str):
        if box != 'auto':
            raise ValueError(f"box must be 'auto', None or (lower, upper), got {box!r}")
        box_penalty = getattr(value_fn, 'meta', {}).get('box_penalty')
        box = None
        if box_penalty is not None:
            box, penalty = (value_fn.grid.lower, value_fn.grid.upper), float(box_penalty)
    if box is not None:
        lower, upper = (np.broadcast_to(np.asarray(b, dtype=float), z.shape) for b in box)
        box_lookahead(q, z[None, :], dt * actions, lower, upper, penalty)
    i = int(sample_actions(q, beta, rng, greedy=greedy)[0])
    return cand[i], i


def box_lookahead(q, z, steps, lower, upper, penalty):
    """
    Give candidates that leave the learner's box the termination penalty, in place.

    A look-ahead point ``z + steps_i`` outside ``[lower, upper]`` ends the episode
    (state-space boundary) with the reward ``penalty`` and no successor, so its TD
    target ``r + gamma V`` is exactly ``penalty``; the value function itself, clamped
    at the box, would return the value of the nearest box point instead.

    Parameters
    ----------
    q : numpy.ndarray, shape (B, A)
        Look-ahead values ``V(z + steps_i)``; modified in place.
    z : numpy.ndarray, shape (B, Q)
        Current points.
    steps : numpy.ndarray, shape (A, Q)
        ``dt`` times the actions.
    lower, upper : numpy.ndarray, shape (Q,)
        The learner's box.
    penalty : float
        Termination penalty ``R0``.

    Returns
    -------
    numpy.ndarray of bool, shape (B, A)
        Which candidates were outside.

    """
    cand = z[:, None, :] + steps[None, :, :]
    out = np.any((cand < lower) | (cand > upper), axis=2)
    q[out] = penalty
    return out
