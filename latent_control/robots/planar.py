"""
Common base of the two bimanual robots whose two hands move in the z = 0 plane.

Both :class:`latent_control.robots.bimanual_hands.BimanualHands` and
:class:`latent_control.robots.bimanual_arms.BimanualArms` have 4 joints, two
end-effectors (left hand, right hand) at ``z = 0`` and the same task constraint
(thesis 5.5): the right hand sits ``HAND_OFFSET`` = 0.1 m to +x of the left one. A
subclass only says where the hands are, :meth:`PlanarBimanual.hands`; the 3-D
end-effector positions and the constraint error follow from it.
"""

import numpy as np

HAND_OFFSET = np.array([0.1, 0.0])
N_JOINTS = 4


def in_plane(points):
    """
    Lift planar points to 3-D points at ``z = 0``.

    Parameters
    ----------
    points : array_like, shape (..., n, 2)
        ``(x, y)``, m.

    Returns
    -------
    numpy.ndarray, shape (..., n, 3)
        ``(x, y, 0)``, m.

    """
    points = np.asarray(points, dtype=float)
    out = np.zeros(points.shape[:-1] + (3,))
    out[..., :2] = points
    return out


class PlanarBimanual:
    """
    Two hands in the z = 0 plane, driven by 4 joints.

    Subclasses set the attributes below (but ``n_effectors``) and implement
    ``_hands(q)``: the planar hand positions (..., 2, 2) of checked postures q.

    Attributes
    ----------
    name : str
        Name for :func:`latent_control.robots.make_robot`.
    joint_names : list of str
        The 4 joint names.
    lower, upper : numpy.ndarray, shape (4,)
        Joint limits (rad, or m for positions).
    n_effectors : int
        2 (left hand, right hand).
    home : numpy.ndarray, shape (4,)
        Default start posture (constraint kept).

    """

    n_effectors = 2

    @staticmethod
    def _check_q(q):
        q = np.asarray(q, dtype=float)
        if q.ndim < 1 or q.shape[-1] != N_JOINTS:
            raise ValueError(f'q must have shape (..., {N_JOINTS}), got {q.shape}')
        return q

    def _hands(self, q):
        raise NotImplementedError

    def hands(self, q):
        """
        Planar hand positions.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Postures.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 2)
            ``(x, y)`` of the left then the right hand, m.

        """
        return self._hands(self._check_q(q))

    def end_effectors(self, q):
        """
        Hand positions in 3-D.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Postures.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 3)
            Left then right hand, m; z = 0.

        """
        return in_plane(self.hands(q))

    def constraint_error(self, q):
        """
        Deviation from "right hand 0.1 m to +x of the left".

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Postures.

        Returns
        -------
        numpy.ndarray, shape (...,)
            ``|right - left - (0.1, 0)|``, m.

        """
        hands = self.hands(q)
        return np.linalg.norm(hands[..., 1, :] - hands[..., 0, :] - HAND_OFFSET, axis=-1)
