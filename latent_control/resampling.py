"""
Sequences of postures: grouping rows by sequence and resampling to equal length.

A data set is ``Y`` (N, D) plus ``sequences`` (N,) integer labels, one per row; the
rows of one sequence are in time order, in the order in which they appear in ``Y``
(they need not be contiguous). The template prior (:mod:`latent_control.template_prior`)
and DMPs need sequences of equal length; the thesis resampled its mocap punches to a
common length with cubic splines along time (thesis L162: 27, 33 and 37 frames to 33).
:func:`resample_sequences` does that along *normalised* time, ``t`` in [0, 1] for each
sequence, so every sequence keeps its start and end posture.
"""

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = ['sequence_groups', 'resample_sequences']


def sequence_groups(sequences, n_rows):
    """
    Row indices of each sequence, in order of the sequences' first appearance.

    Parameters
    ----------
    sequences : array_like, shape (N,), int
        Sequence label of each row.
    n_rows : int
        Expected number of rows N (the length of ``Y``).

    Returns
    -------
    labels : ndarray, shape (S,)
        The distinct labels, in order of first appearance.
    groups : list of ndarray
        ``groups[s]`` holds the row indices of sequence ``labels[s]`` in time order.

    Raises
    ------
    ValueError
        If ``sequences`` is None, not one-dimensional of length ``n_rows``, or not
        integer valued.

    """
    if sequences is None:
        raise ValueError('sequences is required: an (N,) array of integer sequence labels')
    seq = np.asarray(sequences)
    if seq.ndim != 1 or seq.shape[0] != n_rows:
        raise ValueError(
            f'sequences must have shape ({n_rows},), one label per row of Y; got {seq.shape}')
    if seq.dtype.kind not in 'iub':
        if seq.dtype.kind != 'f' or not np.all(np.isfinite(seq)) or np.any(seq != np.round(seq)):
            raise ValueError('sequences must hold integer labels')
        seq = seq.astype(np.int64)
    labels, first, inverse = np.unique(seq, return_index=True, return_inverse=True)
    order = np.argsort(first, kind='stable')
    # stable argsort of the label index keeps time order inside each sequence
    rows = np.argsort(inverse, kind='stable')
    counts = np.bincount(inverse, minlength=labels.size)
    split = np.split(rows, np.cumsum(counts)[:-1])
    return labels[order], [split[k] for k in order]


def resample_sequences(Y, sequences, length=None):
    """
    Resample every sequence to ``length`` postures by cubic splines in normalised time.

    Sequence ``s`` with ``T_s`` rows is given the sample times ``linspace(0, 1, T_s)``;
    a :class:`scipy.interpolate.CubicSpline` (not-a-knot ends) through its postures is
    evaluated at ``linspace(0, 1, length)``. First and last postures are kept exactly;
    a sequence that already has ``length`` rows is returned unchanged.

    Parameters
    ----------
    Y : array_like, shape (N, D)
        Postures (any units, e.g. rad); rows of one sequence in time order.
    sequences : array_like, shape (N,), int
        Sequence label of each row.
    length : int, optional
        Number of postures per output sequence, >= 2. Default: the median sequence
        length, rounded (the thesis's choice of 33 for lengths 27, 33, 37).

    Returns
    -------
    Y_new : ndarray, shape (S * length, D)
        Resampled postures, sequence after sequence (in order of first appearance).
    sequences_new : ndarray, shape (S * length,), int
        The original label of each new row.

    Raises
    ------
    ValueError
        On a wrong shape of ``Y`` or ``sequences``, non-finite ``Y``, a sequence with
        fewer than 2 rows, or ``length`` < 2.

    """
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise ValueError(f'Y must have shape (N, D); got {Y.shape}')
    if not np.all(np.isfinite(Y)):
        raise ValueError('Y must be finite (no NaN or inf)')
    labels, groups = sequence_groups(sequences, Y.shape[0])
    lengths = np.array([g.size for g in groups])
    if np.any(lengths < 2):
        bad = labels[lengths < 2].tolist()
        raise ValueError(f'every sequence needs at least 2 rows to resample; sequences {bad}'
                         ' have fewer')
    if length is None:
        length = int(np.round(np.median(lengths)))
    if int(length) != length or length < 2:
        raise ValueError(f'length must be an integer >= 2; got {length!r}')
    length = int(length)
    t_new = np.linspace(0.0, 1.0, length)
    out = np.empty((labels.size * length, Y.shape[1]))
    for s, rows in enumerate(groups):
        block = Y[rows]
        if rows.size == length:
            out[s * length:(s + 1) * length] = block
            continue
        spline = CubicSpline(np.linspace(0.0, 1.0, rows.size), block, axis=0)
        out[s * length:(s + 1) * length] = spline(t_new)
    return out, np.repeat(labels, length)
