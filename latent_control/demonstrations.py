"""
Demonstration data sets of the thesis set-ups, generated from the robots' kinematics.

Tasks (``make_demonstrations(task)``):

``bimanual_hands`` (thesis 5.5.1)
    200 postures ``(left_x, left_y, right_x, right_y)``, the left hand uniform in the
    box ``[-0.5, 1.4] x [-0.5, 1.5]`` m, the right hand at left + (0.1, 0).
``bimanual_arms`` (5.5.2)
    123 postures of the two planar arms with the hands 0.1 m apart side by side: the
    left hand uniform (by area) over the part of the upper half plane where both hands
    are 0.4-2.1 m from the origin (away from the stretched and folded singularities,
    and away from the +-pi wrap of the shoulder angle); both elbows on the +1 branch.
``lwr_plane`` (5.5.3)
    100 LWR postures with the flange on the vertical plane x = 0.48 m, uniform over
    y in [-0.41, 0.49], z in [0.4, 0.8] m, at the fixed orientation
    ``Rz(20 deg) Ry(30 deg)`` (tool axis forward, 60 deg up, turned 20 deg to +y) and
    swivel angle 4.2 rad. The thesis gives neither the plane nor the orientation; this
    plane is the position set's (below), which is inside the joint limits throughout.
``lwr_alpha`` (2.3.1, the "alpha set")
    36 straight upward flange trajectories at x = 0.48, y = 0.04 m, z from 0.4 to
    0.8 m, same fixed orientation, swivel alpha = 2.2, 2.3, ..., 5.7 rad (one per
    trajectory).
``lwr_position`` (2.3.1, the "position set")
    alpha = 4.2 rad; 36 upward trajectories (z 0.4 to 0.8 m) started at 36 points
    evenly spaced on the base-plane line from (0.48, -0.41) to (0.48, 0.49) m.

The thesis states neither the heights nor the number of samples per trajectory of
the DLR sets; here each trajectory has ``samples = 20`` postures evenly spaced in
height (0.4 to 0.8 m, a 2 cm step). The swivel angle is the one of
:mod:`latent_control.robots.lwr` (0 = elbow down, pi = elbow up); with it,
alpha in 5.5-5.7 rad leaves the joint limits on this line (joint 2 exceeds 120 deg
by up to 0.19 rad) (``info['alpha_out_of_limits']``
lists them and the joints that break): those three trajectories are kept, exact in
task space and continuous, but they exceed the limits (a simulated driver clamps them).

Redundancy is resolved consistently: every LWR posture is solved with the IK branch
nearest a neighbouring solution (continuation along height, alpha or position, and
for ``lwr_plane`` from a dense grid over the plane), so no trajectory flips branch.
Everything is deterministic from ``seed`` (the DLR sets use it only for ``noise``).
"""

from dataclasses import dataclass, field
import functools

from latent_control.robots import make_robot
from latent_control.robots.lwr import _ry, _rz
from latent_control.robots.planar import HAND_OFFSET
import numpy as np

TASKS = ('bimanual_hands', 'bimanual_arms', 'lwr_plane', 'lwr_alpha', 'lwr_position')
DEFAULT_N = {'bimanual_hands': 200, 'bimanual_arms': 123, 'lwr_plane': 100,
             'lwr_alpha': 36, 'lwr_position': 36}
ROBOT_OF_TASK = {'bimanual_hands': 'bimanual_hands', 'bimanual_arms': 'bimanual_arms',
                 'lwr_plane': 'lwr', 'lwr_alpha': 'lwr', 'lwr_position': 'lwr'}

LWR_ROTATION = _rz(np.deg2rad(20.0)) @ _ry(np.deg2rad(30.0))
LWR_LINE_X = 0.48
LWR_POSITION_Y = (-0.41, 0.49)
LWR_ALPHA_Y = 0.04
LWR_HEIGHTS = (0.4, 0.8)
LWR_POSITION_ALPHA = 4.2
LWR_ALPHAS = tuple(np.round(np.arange(2.2, 5.7 + 1e-9, 0.1), 1).tolist())
# IK branch (signs of q2, q4, q6) of the first posture; continuation from there.
LWR_START_BRANCH = (1, 1, -1)
ARMS_RADII = (0.4, 2.1)


@dataclass
class Demonstrations:
    """
    A demonstration data set.

    Attributes
    ----------
    Y : numpy.ndarray, shape (N, D)
        Postures (joint angles in rad; hand positions in m for ``bimanual_hands``).
    sequences : numpy.ndarray of int, shape (N,), or None
        Index of the sequence each row belongs to (rows of one sequence are
        consecutive and in time order); None for keyframe data sets.
    joint_names : list of str, length D
    robot : str
        Name for :func:`latent_control.robots.make_robot`.
    task : str
    info : dict
        Task-specific details (see each task's entries in the module docstring).

    """

    Y: np.ndarray
    sequences: object
    joint_names: list
    robot: str
    task: str
    info: dict = field(default_factory=dict)

    @property
    def n_sequences(self):
        """Return the number of sequences (0 for keyframe sets)."""
        return 0 if self.sequences is None else int(np.max(self.sequences)) + 1

    def sequence(self, k):
        """Return the rows of sequence ``k``, shape (T_k, D)."""
        if self.sequences is None:
            raise ValueError('this data set has no sequences')
        return self.Y[self.sequences == k]


def _check_task(task):
    if task not in TASKS:
        raise ValueError(f'task must be one of {list(TASKS)}, got {task!r}')


def _check_n(n, task):
    if n is None:
        return DEFAULT_N[task]
    n = int(n)
    if n < 1:
        raise ValueError(f'n must be >= 1, got {n}')
    return n


# ------------------------------------------------------------------ bimanual sets
def _bimanual_hands(rng, n):
    left = np.column_stack([rng.uniform(-0.5, 1.5 - HAND_OFFSET[0], n),
                            rng.uniform(-0.5, 1.5, n)])
    Y = np.concatenate([left, left + HAND_OFFSET], axis=1)
    info = {'hand_offset': HAND_OFFSET.tolist(), 'box': [-0.5, 1.5],
            'left_x_range': [-0.5, 1.4], 'left_y_range': [-0.5, 1.5]}
    return Y, info


def _bimanual_arms(rng, n):
    robot = make_robot('bimanual_arms')
    r_lo, r_hi = ARMS_RADII
    hands = []
    while len(hands) < n:
        # Uniform by area over the half annulus, then reject right hands out of range.
        radius = np.sqrt(rng.uniform(r_lo ** 2, r_hi ** 2))
        angle = rng.uniform(0.0, np.pi)
        left = radius * np.array([np.cos(angle), np.sin(angle)])
        right_r = np.linalg.norm(left + HAND_OFFSET)
        if r_lo <= right_r <= r_hi:
            hands.append(left)
    hands = np.array(hands)
    Y = robot.ik(hands, elbow_sign=1)
    info = {'hand_offset': HAND_OFFSET.tolist(), 'elbow_sign': 1,
            'hand_radius_range': list(ARMS_RADII), 'left_hands': hands}
    return Y, info


# ---------------------------------------------------------------------- LWR sets
def _solve_path(robot, points, alphas, reference):
    """IK along a path, each solution the branch nearest the previous one."""
    return robot.ik_path(points, LWR_ROTATION, alphas, reference=reference)


def _start_posture(robot, point, alpha):
    return robot.ik(point, LWR_ROTATION, alpha, branch=LWR_START_BRANCH, check_limits=False)


def _lwr_sequences(starts, alphas, samples):
    """Trajectories (S, T, 7) from start points (S, 2) upward, with continuation."""
    robot = make_robot('lwr')
    heights = np.linspace(LWR_HEIGHTS[0], LWR_HEIGHTS[1], samples)
    points = np.empty((len(starts), samples, 3))
    points[:, :, :2] = starts[:, None, :]
    points[:, :, 2] = heights[None, :]
    # Continuation across trajectories on the first sample, then up each trajectory.
    first = _solve_path(robot, points[:, 0], alphas,
                        _start_posture(robot, points[0, 0], alphas[0]))
    Q = np.empty((len(starts), samples, 7))
    for s in range(len(starts)):
        Q[s] = _solve_path(robot, points[s], np.full(samples, alphas[s]), first[s])
    return Q, points, heights


def _limit_report(robot, Q, labels):
    out = []
    for s, label in enumerate(labels):
        bad = (Q[s] < robot.lower) | (Q[s] > robot.upper)
        if np.any(bad):
            joints = sorted({robot.joint_names[j] for j in np.nonzero(bad)[1]})
            excess = np.maximum(Q[s] - robot.upper, robot.lower - Q[s]).max()
            out.append({'trajectory': s, 'value': float(label), 'joints': joints,
                        'max_excess_rad': float(excess)})
    return out


@functools.lru_cache(maxsize=8)
def _lwr_line_set_clean(task, samples):
    """Return the noise-free DLR set (cached: read-only arrays, copy before use)."""
    if task == 'lwr_alpha':
        alphas = np.array(LWR_ALPHAS)
        starts = np.tile([LWR_LINE_X, LWR_ALPHA_Y], (len(alphas), 1))
    else:
        ys = np.linspace(LWR_POSITION_Y[0], LWR_POSITION_Y[1], 36)
        starts = np.column_stack([np.full(36, LWR_LINE_X), ys])
        alphas = np.full(36, LWR_POSITION_ALPHA)
    Q, points, heights = _lwr_sequences(starts, alphas, samples)
    labels = alphas if task == 'lwr_alpha' else starts[:, 1]
    report = _limit_report(make_robot('lwr'), Q, labels)
    for array in (Q, points, heights, alphas, starts):
        array.flags.writeable = False
    return Q, points, heights, alphas, starts, tuple(report)


def _lwr_line_set(task, n, samples, noise, rng):
    Q, points, heights, alphas, starts, report = _lwr_line_set_clean(task, samples)
    report = [dict(r) for r in report]
    Q, points, alphas, starts = (a[:n].copy() for a in (Q, points, alphas, starts))
    heights = heights.copy()
    info = {
        'rotation': LWR_ROTATION.copy(),
        'samples': int(samples),
        'heights': heights,
        'alphas': alphas.copy(),
        'start_points': starts.copy(),
        'task_positions': points.copy(),
        'swivel': np.repeat(alphas, samples),
        'max_step_rad': float(np.abs(np.diff(Q, axis=1)).max()),
        'max_step_across_rad': float(np.abs(np.diff(Q, axis=0)).max()) if len(Q) > 1 else 0.0,
    }
    if task == 'lwr_alpha':
        info['line_xy'] = [LWR_LINE_X, LWR_ALPHA_Y]
        info['alpha_out_of_limits'] = report
        info['alpha_within_limits'] = [a for a in LWR_ALPHAS
                                       if a not in {r['value'] for r in report}]
    else:
        info['plane_point'] = np.array([LWR_LINE_X, 0.0, 0.0])
        info['plane_normal'] = np.array([1.0, 0.0, 0.0])
        info['out_of_limits'] = report
    Y = Q.reshape(-1, 7)
    info['Y_clean'] = Y.copy()
    if noise > 0:
        # Thesis Fig. 2.6: Gaussian noise with std = noise x the data std per joint.
        Y = Y + rng.normal(size=Y.shape) * (noise * Y.std(axis=0))
    info['noise'] = float(noise)
    sequences = np.repeat(np.arange(len(Q)), samples)
    return Y, sequences, info


def _lwr_plane(rng, n):
    robot = make_robot('lwr')
    (y0, y1), (z0, z1) = LWR_POSITION_Y, LWR_HEIGHTS
    # A dense grid solved by continuation fixes one smooth branch over the region.
    gy, gz = np.linspace(y0, y1, 19), np.linspace(z0, z1, 9)
    starts = np.column_stack([np.full(len(gy), LWR_LINE_X), gy])
    grid_q, _, _ = _lwr_sequences(starts, np.full(len(gy), LWR_POSITION_ALPHA), len(gz))
    grid_p = np.stack(np.meshgrid(gy, gz, indexing='ij'), axis=-1).reshape(-1, 2)
    grid_q = grid_q.reshape(-1, 7)
    Y, positions = [], []
    while len(Y) < n:
        yz = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
        ref = grid_q[np.argmin(np.sum((grid_p - yz) ** 2, axis=1))]
        p = np.array([LWR_LINE_X, yz[0], yz[1]])
        q = robot.ik(p, LWR_ROTATION, LWR_POSITION_ALPHA, reference=ref, check_limits=False)
        if robot.within_limits(q) and np.abs(q - ref).max() < 0.5:
            Y.append(q)
            positions.append(p)
    info = {'plane_point': np.array([LWR_LINE_X, 0.0, 0.0]),
            'plane_normal': np.array([1.0, 0.0, 0.0]),
            'rotation': LWR_ROTATION.copy(), 'swivel': LWR_POSITION_ALPHA,
            'y_range': list(LWR_POSITION_Y), 'z_range': list(LWR_HEIGHTS),
            'positions': np.array(positions)}
    return np.array(Y), info


def make_demonstrations(task, *, seed=0, n=None, samples=20, noise=0.0):
    """
    Generate the demonstration set of a thesis task.

    Parameters
    ----------
    task : str
        One of ``bimanual_hands``, ``bimanual_arms``, ``lwr_plane``, ``lwr_alpha``,
        ``lwr_position`` (see the module docstring).
    seed : int
        Seed of the sampler (keyframe sets) and of ``noise``.
    n : int or None
        Number of postures (keyframe sets) or of sequences (the first ``n`` of the
        DLR sets); default the thesis's (200, 123, 100, 36, 36).
    samples : int
        Postures per trajectory of the DLR sets (default 20; the thesis gives none).
    noise : float
        DLR sets only: add Gaussian noise with std ``noise`` x each joint's std
        (thesis Fig. 2.6 used 0.01). The clean postures stay in ``info['Y_clean']``.

    Returns
    -------
    Demonstrations

    Raises
    ------
    ValueError
        For an unknown task or ``n < 1``, ``samples < 2``, ``noise < 0``.

    """
    _check_task(task)
    n = _check_n(n, task)
    if int(samples) < 2:
        raise ValueError(f'samples must be >= 2, got {samples}')
    if noise < 0:
        raise ValueError(f'noise must be >= 0, got {noise}')
    rng = np.random.default_rng(seed)
    sequences = None
    if task == 'bimanual_hands':
        Y, info = _bimanual_hands(rng, n)
    elif task == 'bimanual_arms':
        Y, info = _bimanual_arms(rng, n)
    elif task == 'lwr_plane':
        Y, info = _lwr_plane(rng, n)
    else:
        Y, sequences, info = _lwr_line_set(task, n, int(samples), float(noise), rng)
    robot = make_robot(ROBOT_OF_TASK[task])
    info['seed'] = int(seed)
    return Demonstrations(Y=np.asarray(Y, dtype=float), sequences=sequences,
                          joint_names=list(robot.joint_names), robot=robot.name,
                          task=task, info=info)


def constraint_error(task, q):
    """
    How far postures are from a task's constraint.

    Parameters
    ----------
    task : str
        ``bimanual_hands`` / ``bimanual_arms``: deviation of the hand offset from
        0.1 m side by side, ``|right - left - (0.1, 0)|``. ``lwr_plane`` and
        ``lwr_position``: distance of the flange from the plane x = 0.48 m.
        ``lwr_alpha``: distance of the flange from the vertical line
        (0.48, 0.04) m. Orientation and swivel are not part of the error.
    q : array_like, shape (..., D)
        Postures of the task's robot.

    Returns
    -------
    numpy.ndarray, shape (...,)
        Metres.

    """
    _check_task(task)
    robot = make_robot(ROBOT_OF_TASK[task])
    q = np.asarray(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != len(robot.joint_names):
        raise ValueError(
            f'q must have shape (..., {len(robot.joint_names)}) for {task}, got {q.shape}')
    if task in ('bimanual_hands', 'bimanual_arms'):
        return robot.constraint_error(q)
    position = robot.pose(q)[0]
    if task == 'lwr_alpha':
        return np.hypot(position[..., 0] - LWR_LINE_X, position[..., 1] - LWR_ALPHA_Y)
    return np.abs(position[..., 0] - LWR_LINE_X)
