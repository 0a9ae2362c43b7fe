"""
The simulated robots of the thesis tasks (pure numpy, no rclpy).

Every robot has ``name``, ``joint_names`` (list of D str), ``lower`` and ``upper``
(D,) joint limits (rad; m for ``bimanual_hands``), ``n_effectors`` and
``end_effectors(q)`` -> (..., n_effectors, 3) positions in metres, batched over
``q`` (..., D). ``lwr`` adds ``pose(q)``, ``ik(position, rotation, swivel)`` and
``swivel(q)``.

Robots: ``bimanual_hands`` (:mod:`.bimanual_hands`), ``bimanual_arms``
(:mod:`.bimanual_arms`), ``lwr`` (:mod:`.lwr`). The two bimanual robots share the
base class :class:`.planar.PlanarBimanual` (hands in the plane, hand-offset constraint).
"""

from latent_control.robots.bimanual_arms import BimanualArms
from latent_control.robots.bimanual_hands import BimanualHands
from latent_control.robots.lwr import LWR

ROBOTS = {
    'bimanual_hands': BimanualHands,
    'bimanual_arms': BimanualArms,
    'lwr': LWR,
}


def make_robot(name):
    """
    Construct a robot by name.

    Parameters
    ----------
    name : str
        ``'bimanual_hands'``, ``'bimanual_arms'`` or ``'lwr'``.

    Returns
    -------
    BimanualHands or BimanualArms or LWR

    Raises
    ------
    ValueError
        For an unknown name.

    """
    try:
        cls = ROBOTS[name]
    except KeyError:
        raise ValueError(f'robot must be one of {sorted(ROBOTS)}, got {name!r}') from None
    return cls()


def clamp(robot, q):
    """
    Clip postures to a robot's joint limits.

    Parameters
    ----------
    robot : object
        Has ``lower`` and ``upper``, shape (D,).
    q : array_like, shape (..., D)
        Postures.

    Returns
    -------
    numpy.ndarray, shape (..., D)

    """
    import numpy as np
    return np.clip(np.asarray(q, dtype=float), robot.lower, robot.upper)


__all__ = ['BimanualArms', 'BimanualHands', 'LWR', 'ROBOTS', 'clamp', 'make_robot']
