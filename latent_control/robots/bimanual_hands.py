"""
The bimanual end-effector-space plant of thesis 5.5.1.

The state is the planar positions of two hands, ``y = (left_x, left_y, right_x,
right_y)`` in metres, moved with linear dynamics ``y' = y + dt B u`` (eq. 5.13, B = I).
The task constraint (eq. 5.14) holds the ball between the hands: the right hand sits
0.1 m to +x of the left (``right_x = left_x + 0.1``, ``right_y = left_y``). The thesis
prints eq. 5.14 as ``x1 = x3 + delta``, but its target ``(0, 0, 0.1, 0)`` and start
mean ``(1, 1, 1.1, 1)`` both have the right hand at +x, which is what is used here.

The thesis does not state the state-space box; it is chosen here as
``[-0.5, 1.5]`` m for every coordinate, which holds the target ``(0, 0, 0.1, 0)``, the
start distribution ``N((1, 1, 1.1, 1), 0.1)`` (+-3 standard deviations of 0.1 m)
and the 0.5 x 0.5 m obstacle between them. The "joint" limits are this box.
"""

import numpy as np

JOINT_NAMES = ['left_x', 'left_y', 'right_x', 'right_y']
BOX_LOWER = -0.5
BOX_UPPER = 1.5
HAND_OFFSET = np.array([0.1, 0.0])


class BimanualHands:
    """
    Two hands in the plane, actuated directly (B = I).

    Attributes
    ----------
    name : str
    joint_names : list of str
        ``left_x, left_y, right_x, right_y``.
    lower, upper : numpy.ndarray, shape (4,)
        The state-space box, m.
    n_effectors : int
        2 (left hand, right hand).
    home : numpy.ndarray, shape (4,)
        Default start state, the thesis's start mean (1, 1, 1.1, 1).

    """

    name = 'bimanual_hands'
    n_effectors = 2

    def __init__(self):
        self.joint_names = list(JOINT_NAMES)
        self.lower = np.full(4, BOX_LOWER)
        self.upper = np.full(4, BOX_UPPER)
        self.home = np.array([1.0, 1.0, 1.1, 1.0])

    @staticmethod
    def _check_q(q):
        q = np.asarray(q, dtype=float)
        if q.ndim < 1 or q.shape[-1] != 4:
            raise ValueError(f'q must have shape (..., 4), got {q.shape}')
        return q

    def end_effectors(self, q):
        """
        Hand positions.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            ``(left_x, left_y, right_x, right_y)``, m.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 3)
            Left then right hand, m; z = 0.

        """
        q = self._check_q(q)
        out = np.zeros(q.shape[:-1] + (2, 3))
        out[..., 0, :2] = q[..., 0:2]
        out[..., 1, :2] = q[..., 2:4]
        return out

    def step(self, y, u, dt):
        """
        One step of the linear plant ``y + dt u`` (eq. 5.13), clipped to the box.

        Parameters
        ----------
        y : array_like, shape (..., 4)
            State, m.
        u : array_like, shape (..., 4)
            Action, m/s.
        dt : float
            s.

        Returns
        -------
        numpy.ndarray, shape (..., 4)

        """
        y = self._check_q(y)
        u = self._check_q(u)
        return np.clip(y + float(dt) * u, self.lower, self.upper)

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
        q = self._check_q(q)
        return np.linalg.norm(q[..., 2:4] - q[..., 0:2] - HAND_OFFSET, axis=-1)
