"""Synthetic sequence data sets shared by the tests of the GPLVM variants (not a test module)."""

import numpy as np


def smooth_sequences(S=4, T=15, D=7, seed=0):
    """
    S sequences of T postures on a smooth 2-D (time, style) manifold in D dims.

    Parameters
    ----------
    S : int
        Number of sequences (the style parameter runs evenly over [0, 1]).
    T : int
        Postures per sequence (time runs evenly over [0, 1]).
    D : int
        Data dimensionality.
    seed : int
        Seed of the random linear map from the 3 smooth features to D dims.

    Returns
    -------
    Y : numpy.ndarray, shape (S * T, D)
        Postures, sequence after sequence, values in (-1, 1).
    sequences : numpy.ndarray, shape (S * T,), int
        Sequence label 0 ... S - 1 of each row.

    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)
    W = rng.standard_normal((3, D))
    Y = np.concatenate([
        np.tanh(np.stack([np.sin(2.5 * t + a), np.cos(1.5 * t) * (1 + a), a * t ** 2], 1) @ W)
        for a in np.linspace(0, 1, S)])
    return Y, np.repeat(np.arange(S), T)
