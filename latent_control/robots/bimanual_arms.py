"""
Two planar 2-link arms rooted at the origin (thesis 5.5.2).

Each arm has an upper arm of 1.2 m and a lower arm of 1.0 m. The shoulder angle is
measured from the x axis, the elbow angle relative to the upper arm, both
counter-clockwise positive; joint limits are [-pi, pi]. The hand of an arm with
angles ``(s, e)`` is at ``(L1 cos s + L2 cos(s + e), L1 sin s + L2 sin(s + e), 0)``.
The task constraint ("hands 0.1 m apart, side by side") puts the right hand at the
left hand + (0.1, 0, 0) (see
:meth:`latent_control.robots.planar.PlanarBimanual.constraint_error`).
"""

from latent_control.robots.planar import HAND_OFFSET, in_plane, PlanarBimanual
import numpy as np

UPPER_ARM = 1.2
LOWER_ARM = 1.0
JOINT_NAMES = ['left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow']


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


class BimanualArms(PlanarBimanual):
    """
    Two planar 2-link arms; joints ``left_shoulder, left_elbow, right_shoulder, right_elbow``.

    Joint limits are -pi and pi; ``home`` puts the left hand at (1, 1) m with the
    constraint kept. Attributes, end-effector positions and constraint error as in
    :class:`latent_control.robots.planar.PlanarBimanual`.

    """

    name = 'bimanual_arms'

    def __init__(self):
        self.joint_names = list(JOINT_NAMES)
        self.lower = np.full(4, -np.pi)
        self.upper = np.full(4, np.pi)
        # Left hand at (1, 1) m, right hand at (1.1, 1) m.
        self.home = self.ik(np.array([1.0, 1.0]))
        self.lengths = (UPPER_ARM, LOWER_ARM)

    def _hands(self, q):
        # Forward kinematics of each arm: (..., 4) -> (..., 2, 2).
        return np.stack([planar_fk(q[..., 0], q[..., 1]),
                         planar_fk(q[..., 2], q[..., 3])], axis=-2)

    def elbows(self, q):
        """
        Elbow positions in 3-D (for plots).

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Rad.

        Returns
        -------
        numpy.ndarray, shape (..., 2, 3)
            Left then right elbow, m; z = 0.

        """
        shoulders = self._check_q(q)[..., 0::2]
        return in_plane(UPPER_ARM * np.stack([np.cos(shoulders), np.sin(shoulders)], axis=-1))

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
