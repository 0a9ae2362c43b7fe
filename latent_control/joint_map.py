"""
Match named joint values (as carried by a JointState) to a fixed joint order.

Pure Python/numpy: the node adapters pass ``msg.name`` and ``msg.position`` here and
turn a :class:`RejectedInput` into a counted, throttled warning.
"""

import math

import numpy as np


class RejectedInput(ValueError):
    """
    A message that must not be used, with a short machine-readable reason.

    Attributes
    ----------
    reason : str
        One of ``'length_mismatch'``, ``'non_finite'``, ``'unknown_name'``,
        ``'missing_name'``, ``'duplicate_name'``, ``'empty'``, ``'wrong_dimension'``.

    """

    def __init__(self, reason, detail):
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


class JointMap:
    """
    A fixed, ordered set of joint names and the lookup of named values into it.

    Parameters
    ----------
    names : sequence of str
        Joint names in the order of the arrays this map produces, length D.

    """

    def __init__(self, names):
        names = [str(n) for n in names]
        if not names:
            raise ValueError('names must not be empty')
        if len(set(names)) != len(names):
            raise ValueError(f'names contain duplicates: {names}')
        self.names = names
        self._index = {n: i for i, n in enumerate(names)}

    def __len__(self):
        return len(self.names)

    def index(self, names, *, allow_subset=False):
        """
        Return the indices of ``names`` in this map.

        Parameters
        ----------
        names : sequence of str
            Names as received, length K.
        allow_subset : bool
            If False, every joint of the map must be present exactly once.

        Returns
        -------
        numpy.ndarray of int, shape (K,)

        Raises
        ------
        RejectedInput
            On unknown, duplicate or (without ``allow_subset``) missing names.

        """
        if len(names) == 0:
            raise RejectedInput('empty', 'no joint names')
        idx = []
        for name in names:
            i = self._index.get(name)
            if i is None:
                raise RejectedInput('unknown_name', f'unknown joint {name!r}')
            idx.append(i)
        if len(set(idx)) != len(idx):
            raise RejectedInput('duplicate_name', 'a joint name appears twice')
        if not allow_subset and len(idx) != len(self.names):
            missing = [n for n in self.names if n not in set(names)]
            raise RejectedInput('missing_name', f'missing joints {missing}')
        return np.asarray(idx, dtype=int)

    def extract(self, names, values, *, allow_subset=False):
        """
        Order named values into this map's order.

        Parameters
        ----------
        names : sequence of str
            Received names, length K.
        values : sequence of float
            Received values, length K.
        allow_subset : bool
            Accept K < D; then the returned array holds NaN for the absent joints.

        Returns
        -------
        numpy.ndarray, shape (D,)

        Raises
        ------
        RejectedInput
            On mismatched lengths, non-finite values or bad names.

        """
        if len(names) != len(values):
            raise RejectedInput(
                'length_mismatch', f'{len(names)} names but {len(values)} values')
        idx = self.index(names, allow_subset=allow_subset)
        vals = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(vals)):
            bad = [n for n, v in zip(names, vals) if not math.isfinite(v)]
            raise RejectedInput('non_finite', f'non-finite values for {bad}')
        out = np.full(len(self.names), np.nan)
        out[idx] = vals
        return out


def latent_names(latent_dim):
    """
    Axis labels of a latent space: ``['latent_0', ..., 'latent_{Q-1}']``.

    Parameters
    ----------
    latent_dim : int
        Q.

    Returns
    -------
    list of str

    """
    return [f'latent_{i}' for i in range(int(latent_dim))]
