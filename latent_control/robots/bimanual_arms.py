"""
Two planar 2-link arms rooted at the origin (thesis 5.5.2).

Each arm has an upper arm of 1.2 m and a lower arm of 1.0 m. The shoulder angle is
measured from the x axis, the elbow angle relative to the upper arm, both
counter-clockwise positive; joint limits are [-pi, pi]. The hand of an arm with
angles ``(s, e)`` is at ``(L1 cos s + L2 cos(s + e), L1 sin s + L2 sin(s + e), 0)``.
The task constraint ("hands 0.1 m apart, side by side") puts the right hand at the
left hand + (0.1, 0, 0) (see :func:`constraint_error`).
"""

import numpy as np

UPPER_ARM = 1.2
LOWER_ARM = 1.0
HAND_OFFSET = np.array([0.1, 0.0])
JOINT_NAMES = ['left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow']


def _check_q(q):
    q = np.asarray(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f'q must have shape (..., 4), got {q.shape}')
    return q


def planar_fk(shoulder, elbow):
    """
    Hand position of one 2-link arm.

    Parameters
    ----------
    shoulder, elbow : array_like, shape (...,)
        Rad.

    Returns
    -------
    numpy.ndarray, shape (..., 2)
        m.

    """
    shoulder = np.asarray(shoulder, dtype=float)
    total = shoulder + np.asarray(elbow, dtype=float)
    return np.stack([UPPER_ARM * np.cos(shoulder) + LOWER_ARM * np.cos(total),
                     UPPER_ARM * np.sin(shoulder) + LOWER_ARM * np.sin(total)], axis=-1)


def planar_ik(hand, elbow_sign=1):
    """
    Joint angles of one 2-link arm that put its hand at ``hand``.

    Parameters
    ----------
    hand : array_like, shape (..., 2)
        m.
    elbow_sign : {1, -1}
        Sign of the elbow angle (the elbow branch).

    Returns
    -------
    numpy.ndarray, shape (..., 2)
        ``(shoulder, elbow)``, rad, in (-pi, pi].

    Raises
    ------
    ValueError
        If a hand is out of reach (distance outside [0.2, 2.2] m).

    """
    hand = np.asarray(hand, dtype=float)
    if hand.ndim < 1 or hand.shape[-1] != 2:
        raise ValueError(f'hand must have shape (..., 2), got {hand.shape}')
    if elbow_sign not in (1, -1):
        raise ValueError(f'elbow_sign must be 1 or -1, got {elbow_sign}')
    r2 = np.sum(hand ** 2, axis=-1)
    c = (r2 - UPPER_ARM ** 2 - LOWER_ARM ** 2) / (2 * UPPER_ARM * LOWER_ARM)
    if np.any(np.abs(c) > 1.0 + 1e-12):
        raise ValueError('hand out of reach (distance from the origin outside [0.2, 2.2] m)')
    elbow = elbow_sign * np.arccos(np.clip(c, -1.0, 1.0))
    shoulder = np.arctan2(hand[..., 1], hand[..., 0]) - np.arctan2(
        LOWER_ARM * np.sin(elbow), UPPER_ARM + LOWER_ARM * np.cos(elbow))
    shoulder = np.angle(np.exp(1j * shoulder))
    return np.stack([shoulder, elbow], axis=-1)


class BimanualArms:
    """
    Two planar 2-link arms; joints ``left_shoulder, left_elbow, right_shoulder, right_elbow``.

    Attributes
    ----------
    name : str
    joint_names : list of str
    lower, upper : numpy.ndarray, shape (4,)
        -pi and pi.
    n_effectors : int
        2 (left hand, right hand).
    home : numpy.ndarray, shape (4,)
        Default start posture (left hand at (1, 1) m, constraint kept).

    """

    name = 'bimanual_arms'
    n_effectors = 2

    def __init__(self):
        self.joint_names = list(JOINT_NAMES)
        self.lower = np.full(4, -np.pi)
        self.upper = np.full(4, np.pi)
        # Left hand at (1, 1) m, right hand at (1.1, 1) m.
        self.home = self.ik(np.array([1.0, 1.0]))
        self.lengths = (UPPER_ARM, LOWER_ARM)

    def end_effectors(self, q):
        """
        Hand positions.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Rad.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 3)
            Left then right hand, m; z = 0.

        """
        q = _check_q(q)
        left = planar_fk(q[..., 0], q[..., 1])
        right = planar_fk(q[..., 2], q[..., 3])
        out = np.zeros(q.shape[:-1] + (2, 3))
        out[..., 0, :2] = left
        out[..., 1, :2] = right
        return out

    def elbows(self, q):
        """
        Elbow positions, shape (..., 2, 3), m (for plots).

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Postures.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 3)

        """
        q = _check_q(q)
        out = np.zeros(q.shape[:-1] + (2, 3))
        for k, s in enumerate((q[..., 0], q[..., 2])):
            out[..., k, 0] = UPPER_ARM * np.cos(s)
            out[..., k, 1] = UPPER_ARM * np.sin(s)
        return out

    def ik(self, left_hand, elbow_sign=1):
        """
        Posture that puts the left hand at ``left_hand`` and the right hand 0.1 m to +x.

        Parameters
        ----------
        left_hand : array_like, shape (..., 2)
            m.
        elbow_sign : {1, -1}
            Elbow branch of both arms.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            Rad.

        """
        left_hand = np.asarray(left_hand, dtype=float)
        left = planar_ik(left_hand, elbow_sign)
        right = planar_ik(left_hand + HAND_OFFSET, elbow_sign)
        return np.concatenate([left, right], axis=-1)

    def constraint_error(self, q):
        """
        Deviation of the hand offset from "right hand 0.1 m to +x of the left".

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Postures.

        Returns
        -------
        numpy.ndarray, shape (...,)
            ``|right - left - (0.1, 0)|``, m.

        """
        hands = self.end_effectors(q)
        return np.linalg.norm(hands[..., 1, :2] - hands[..., 0, :2] - HAND_OFFSET, axis=-1)
