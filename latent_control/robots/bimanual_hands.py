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

from latent_control.robots.planar import PlanarBimanual
import numpy as np

JOINT_NAMES = ['left_x', 'left_y', 'right_x', 'right_y']
BOX_LOWER = -0.5
BOX_UPPER = 1.5


class BimanualHands(PlanarBimanual):
    """
    Two hands in the plane, actuated directly (B = I).

    Joints ``left_x, left_y, right_x, right_y`` (m), limited to the state-space box;
    ``home`` is the thesis's start mean (1, 1, 1.1, 1). Attributes, end-effector
    positions and constraint error as in
    :class:`latent_control.robots.planar.PlanarBimanual`.

    """

    name = 'bimanual_hands'

    def __init__(self):
        self.joint_names = list(JOINT_NAMES)
        self.lower = np.full(4, BOX_LOWER)
        self.upper = np.full(4, BOX_UPPER)
        self.home = np.array([1.0, 1.0, 1.1, 1.0])

    def _hands(self, q):
        # The state is the hand positions: (..., 4) -> (..., 2, 2).
        return q.reshape(q.shape[:-1] + (2, 2))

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
