"""
The three reaching tasks of thesis 5.5.1-5.5.3 with their settings.

A :class:`Task` bundles the robot, the demonstrations, the reward in task space,
the obstacles, the constraint, the start distributions and the TD(0) settings.
``make_task(name, **overrides)`` builds one; any field can be overridden.

Settings from the thesis
------------------------
``bimanual_hands`` (5.5.1): y in R^4 (hand positions), Gaussian reward
``exp(-theta |x - x*|^2)``, theta 0.75, x* = (0, 0, 0.1, 0); a 0.5 x 0.5 m obstacle
between the mean start and the target; alpha 0.9, gamma 0.95, beta 10, dt 0.1;
5000 episodes x 500 steps; starts N((1, 1, 1.1, 1), 0.1); 20 x 20 latent grid,
20^4 grid and 8 actions for the full learner; 200 demonstrations.
``bimanual_arms`` (5.5.2): joint space of two 2-link arms; theta 0.35, alpha 0.8
(0.4 here, see below), gamma 0.99, dt 0.05, beta 20, diagonal actions (0.3 per latent
axis here, see below), 5000 x 1000, a corridor obstacle, starts uniform over the latent
space; 123 demonstrations.
``lwr_plane`` (5.5.3): as 5.5.2 with theta 4; 100 demonstrations on a plane.

Choices where the thesis is silent (and why)
--------------------------------------------
- Termination penalty ``R0 = -1`` *replaces* the step's reward (the transition into
  the infeasible state earns nothing else).
- ``bimanual_hands`` obstacle: the square ``[0.25, 0.75]^2`` m, centred on the line
  from the mean start (1, 1) to the target (0, 0); hit when the left hand, the right
  hand or the ball (their midpoint) is inside. Start std 0.1 m on the left hand, the
  right hand placed 0.1 m to +x (the full learner must start with the ball held);
  starts inside the obstacle are redrawn. Constraint tolerance 0.05 m (half the
  ball's width): with the thesis's 8 single-axis actions the 4-D learner moves one
  hand 0.01 m per step, so a tighter tolerance would make every action drop the ball.
- ``bimanual_hands`` latent action 0.3 per (standardised) latent axis, the full
  learner's 0.1 m/s as in the thesis. The thesis gives no scale of its latent
  space; here latents are standardised (unit std, about 0.55 m of hand motion per
  unit), so 0.1 moved the hands only ~0.005 m per step and the discount horizon
  ``1 / (1 - gamma) = 20`` steps covered 0.2 latent units. Measured with 4 trials
  x 400 episodes, greedy success from held-out starts: 1 % with 0.1 and 32 % with
  0.3 without the terminal-point update of :mod:`latent_control.rl.training`;
  with it 64 % with 0.2 and 84 % with 0.3 (0.3 moves the hands ~0.016 m per step,
  about the full learner's diagonal speed). A 25-trial x 5000-episode run with 0.1
  and no terminal update reached 0 % (greedy paths stalled at the obstacle).
- ``bimanual_arms`` / ``lwr_plane`` layout: the thesis only shows figures. Both are
  laid out from the demonstrations in their task plane (the hands' plane; the
  constraint plane of the LWR): the principal axes ``(s, t)`` of the demonstrated
  (left) end-effector positions. The target is the demonstrated posture nearest to
  ``s = s_min + 0.15 (s_max - s_min)`` on the median ``t``; a wall across the
  region at the middle of ``s`` (10 % of the ``s`` range thick) blocks the way.
  ``bimanual_arms``: the wall leaves a corridor of 30 % of the ``t`` range in the
  middle; ``lwr_plane``: the wall covers ``t`` from below up to 20 % of the range
  above the median, so the arm reaches *around* it. Constraint tolerances 0.005 m
  (hands 0.1 +- 0.005 m apart, Table 5.3) and 0.003 m (3 mm from the plane).
- ``bimanual_arms`` learning rate alpha 0.4, not the thesis's 0.8 (the thesis's
  features are not given; ours are normalised RBFs). With 0.8 some trials' greedy
  policies got worse with more training: 10 trials, seed 0, greedy success from 100
  held-out starts 78.3 % after 800 episodes (per trial 23-90 %) and 63.5 % after
  1500 (3-88 %; 53.8 % after 3000 in an earlier run); with 0.4 after 1500 episodes
  82.2 % (64-90 %, no failed trial) but after 3000 again 52.8 % (3-89 %; 77.8 %
  within twice the success radius, 141 of 1000 greedy runs into the wall): the
  smaller rate delays the decline, it does not stop it. The default run (25 x 5000,
  alpha 0.4, no terminal-point update, none of the rules below) gave 70.6 % (9
  trials 83-92 %, 15 trials 61-66 %, one 21 %); its failed greedy runs mostly left
  the learner's box (492 of 2500 runs, 187 timeouts). ``lwr_plane`` keeps 0.8
  (87.6 % after 10 x 1500, per trial 75-94 %; the default 25 x 5000 run 87.6 %,
  every trial 82-93 %).
- ``terminal_update``: every termination reason on ``bimanual_hands``, none on
  ``bimanual_arms`` and ``lwr_plane`` (measurements in
  :mod:`latent_control.rl.training`). On the arms task the greedy runs of the
  no-update default mostly end in the wall; updating the values at boundary ends
  alone gave 75.3 % after 10 trials x 3000 episodes (alpha 0.4, seed 0; 44-91 % per
  trial, no greedy run into the wall but 117 of 1000 into the obstacle) against
  52.8 % without, yet the default 25 x 5000 run with it gave 65.1 % (15 of 25 trials
  at 61-68 %, the failed starts walking into the obstacle: 541 of 2500 runs) against
  70.6 % without, so the default stays without.
- ``bimanual_arms`` ``lookahead_box``, ``init_infeasible`` and ``alpha_tau = 500``
  (the look-ahead gives steps out of the box the penalty, centres that decode to a
  terminal state start at the penalty, the learning rate decays; the rules and their
  measurements are in :mod:`latent_control.rl.training`): 81.5 % after 10 x 3000
  (seed 0) against 52.8 % without (66.3 % at seed 1); the default 25 x 5000 run
  78.4 % against 70.6 % (22 trials 82-88 %, three at 17, 19 and 63 %; no greedy
  run left the box, 34 of 2500 hit the obstacle, 481 timed out).
  ``tau = 500`` episodes: alpha halves by episode 500 (where the constant-rate runs
  were still near their best, 78.3 % after 800 episodes at alpha 0.8) and is 0.036
  by episode 5000; no other tau was measured. The other two tasks keep none of the
  three (their default runs were measured without them).
- ``bimanual_arms`` latent action 0.3 (as ``bimanual_hands``) and initial weights
  ``1e-3`` apart (``init_spread``; ``0.1`` on the other tasks). Measured with the three
  rules above, 10 trials x 3000 episodes, seed 1 (where the rules alone gave 66.3 %,
  two trials at 21 and 4 %): after 3000 episodes the weights of the centres around the
  target still differed by up to 11 across trials (94-106). The random part of the
  initial weights lies in directions of weight space that the visited states do not
  constrain, and at 0.1 it is 20 times the value contrast near the target (about 0.5
  of 100), so some trials kept a maximum off the target. Spread 0.01: 79.1 %; 0.001:
  80.6 % (every trial 77-83 %; success within twice the radius equal to success, so no
  maximum off the target). The failures left were starts beyond the wall: at 0.005
  latent units per step a path round the wall takes 500 or more steps and
  ``0.99^500 = 0.007`` hides the target's value (100) under the local rewards
  (0.04-0.3); the learnt value there was about 0 and flat and the greedy runs stalled.
  With spread 0.001, latent action 0.2: 90.7 % (every trial 82-98 %); 0.3: 93.0 %
  (83-99 %; 60 timeouts, 10 constraint, none into the obstacle or out of the box);
  0.3 with the spread 0.1: 87.1 % (one trial at 21 %, success within twice the
  radius 95.6 %), so both settings are needed.
  0.3 is the hands task's latent action (same standardised latent units); the plane
  task keeps 0.1 (its default run, 87.6 %, was measured with it). Also measured and
  dropped: ending training episodes at the success radius with the value of staying
  there, ``r / (1 - gamma)``, 74.8 % (seed 0) and 60.2 % (seed 1) against 81.5 % and
  66.3 % without (action 0.1, spread 0.1). The default 25 x 5000 run with all five
  settings: 95.6 % (every trial 84-99 %; of 2500 greedy runs 86 timed out and 25, one
  start in every trial, broke the constraint; none hit the obstacle or left the box;
  hands within 4.3 mm of 0.1 m apart on every successful path); PCA 0 % (2425 runs
  break the constraint). The same run with seed 1: 90.8 % (one trial at 37 %, the
  others 78-98 %; 206 timeouts, 25 constraint; success within twice the radius
  93.1 %: an off-target maximum is rarer, not impossible); PCA 0 %.
- Success (greedy evaluation): the task-space distance to the target falls below
  ``success_radius`` (0.1 m for the hands tasks' 4-vector; 5 % of the larger demo
  extent for ``lwr_plane``) before the episode is terminated or runs out of steps.
- Held-out evaluation starts: ``bimanual_hands`` draws from its start distribution
  with another seed; the other tasks use held-out demonstration postures (a new
  demonstration seed) outside the obstacle, so every learner is evaluated from the
  same valid task-space postures (encoded into its own space).

"""

from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

__all__ = ['Task', 'make_task', 'TASK_NAMES']

TASK_NAMES = ('bimanual_hands', 'bimanual_arms', 'lwr_plane')
_ROBOT = {'bimanual_hands': 'bimanual_hands', 'bimanual_arms': 'bimanual_arms',
          'lwr_plane': 'lwr'}


@dataclass
class Task:
    """
    A reaching task: robot, demonstrations, reward, obstacles, constraint, settings.

    Attributes
    ----------
    name : str
    robot : object
        ``latent_control.robots`` robot (``end_effectors``, ``lower``, ``upper``).
    Y : numpy.ndarray, shape (N, D)
        Demonstrated postures.
    target : numpy.ndarray, shape (T,)
        Task-space target ``x*`` (flattened end-effector coordinates, m).
    theta : float
        Reward width; ``reward`` is ``'gaussian'`` ``exp(-theta |x - x*|^2)`` or
        ``'laplacian'`` ``exp(-theta |x - x*|)``.
    plane_origin : numpy.ndarray, shape (P,)
        Origin of the 2-D task-plane frame the obstacles live in (P = 2 or 3).
    plane_axes : numpy.ndarray, shape (2, P)
        Orthonormal rows ``s``, ``t`` of the task-plane frame.
    obstacles : list of (lo (2,), hi (2,))
        Axis-aligned boxes in plane coordinates.
    obstacle_points : str
        ``'hands_and_ball'`` (left, right and midpoint) or ``'all'`` effectors.
    constraint_tol : float or None
        Constraint error (m) above which an episode ends.
    variance_threshold : float or None
        Predictive variance above which an episode ends.
    start : str
        Training starts: ``'task_gaussian'`` or ``'latent_uniform'``.
    start_mean, start_std : numpy.ndarray / float
        For ``'task_gaussian'`` (left-hand position, m).
    alpha, gamma, beta, dt : float
        TD(0) and policy settings.
    episodes, steps : int
    action_magnitude : float
        Per-axis speed (learner units / s).
    latent_action_magnitude : float or None
        Per-axis speed of the latent learners when it differs from the full
        learner's (``bimanual_hands``).
    diagonals : bool
    latent_grid : int
        RBF centres per latent dimension; ``full_grid`` for the full learner.
    full_grid : int
    success_radius : float
        m, task space.
    learners : tuple of str
        Learners the experiment compares.
    terminal_update : tuple of str
        Termination reasons whose end point also gets the terminal-point value
        update of :func:`latent_control.rl.training.train_td0` (empty: none).
    lookahead_box : bool
        Look-ahead candidates outside the learner's box get the value ``penalty``
        (:func:`latent_control.rl.policy.box_lookahead`), in training and evaluation.
    init_infeasible : bool
        RBF centres that decode to a terminal state start at ``penalty`` instead of
        the optimistic initial weight.
    alpha_tau : float or None
        Learning rate ``alpha / (1 + e / alpha_tau)`` in episode ``e`` (None: constant).
    init_spread : float
        Initial weights are uniform in ``[1, 1 + init_spread) / (1 - gamma)``.

    """

    name: str
    robot: object
    Y: np.ndarray
    target: np.ndarray
    theta: float
    reward: str = 'gaussian'
    penalty: float = -1.0
    plane_origin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    plane_axes: np.ndarray = field(default_factory=lambda: np.eye(2))
    obstacles: list = field(default_factory=list)
    obstacle_points: str = 'all'
    constraint_tol: Optional[float] = None
    variance_threshold: Optional[float] = None
    start: str = 'latent_uniform'
    start_mean: Optional[np.ndarray] = None
    start_std: float = 0.1
    alpha: float = 0.9
    gamma: float = 0.95
    beta: float = 10.0
    dt: float = 0.1
    episodes: int = 5000
    steps: int = 500
    action_magnitude: float = 0.1
    latent_action_magnitude: Optional[float] = None
    diagonals: bool = False
    latent_grid: int = 20
    full_grid: int = 20
    success_radius: float = 0.1
    learners: tuple = ('gplvm',)
    terminal_update: tuple = ('obstacle', 'boundary', 'constraint', 'variance')
    lookahead_box: bool = False
    init_infeasible: bool = False
    alpha_tau: Optional[float] = None
    init_spread: float = 0.1
    demo_seed: int = 0
    info: dict = field(default_factory=dict)

    # ------------------------------------------------------------ task space
    def effectors(self, y):
        """
        End-effector positions used by the task.

        Parameters
        ----------
        y : numpy.ndarray, shape (B, D)
            Postures (joint units).

        Returns
        -------
        numpy.ndarray, shape (B, n_eff, P)
            P = 2 (planar tasks) or 3 (LWR), m.

        """
        eff = self.robot.end_effectors(y)
        return eff[..., :2] if self.name != 'lwr_plane' else eff

    def task_space(self, eff):
        """
        Flatten effector positions to the task-space vector ``x``.

        Parameters
        ----------
        eff : numpy.ndarray, shape (B, n_eff, P)
            End-effector positions, m.

        Returns
        -------
        numpy.ndarray, shape (B, T)

        """
        return eff.reshape(eff.shape[0], -1)

    def rewards(self, x):
        """
        Return the reward of task-space states (eq. 5.15, or the Laplacian).

        Parameters
        ----------
        x : numpy.ndarray, shape (B, T)
            Task-space states, m.

        Returns
        -------
        numpy.ndarray, shape (B,)

        """
        d2 = ((x - self.target) ** 2).sum(axis=1)
        if self.reward == 'laplacian':
            return np.exp(-self.theta * np.sqrt(d2))
        return np.exp(-self.theta * d2)

    def distance(self, x):
        """Task-space distance to the target, shape (B,), m."""
        return np.sqrt(((x - self.target) ** 2).sum(axis=1))

    def plane(self, points):
        """
        Project points into the 2-D task-plane frame.

        Parameters
        ----------
        points : numpy.ndarray, shape (..., P)
            Positions, m.

        Returns
        -------
        numpy.ndarray, shape (..., 2)

        """
        return (points - self.plane_origin) @ self.plane_axes.T

    def in_obstacle(self, eff):
        """
        Return which agents touch an obstacle.

        Parameters
        ----------
        eff : numpy.ndarray, shape (B, n_eff, P)
            End-effector positions, m.

        Returns
        -------
        numpy.ndarray of bool, shape (B,)

        """
        if not self.obstacles:
            return np.zeros(eff.shape[0], dtype=bool)
        pts = eff
        if self.obstacle_points == 'hands_and_ball':
            pts = np.concatenate([eff, eff.mean(axis=1, keepdims=True)], axis=1)
        st = self.plane(pts)
        hit = np.zeros(eff.shape[0], dtype=bool)
        for lo, hi in self.obstacles:
            inside = np.all((st >= lo) & (st <= hi), axis=-1)
            hit |= inside.any(axis=1)
        return hit

    def constraint_error(self, y):
        """
        Return the task constraint error of postures.

        Parameters
        ----------
        y : numpy.ndarray, shape (B, D)
            Postures (joint units).

        Returns
        -------
        numpy.ndarray, shape (B,)
            m (hand offset deviation; distance to the plane for ``lwr_plane``).

        """
        if self.name == 'lwr_plane':
            p = self.robot.end_effectors(y)[..., 0, :]
            n = np.asarray(self.info['plane_normal'], dtype=float)
            n = n / np.linalg.norm(n)
            return np.abs((p - np.asarray(self.info['plane_point'], dtype=float)) @ n)
        return self.robot.constraint_error(y)

    def within_limits(self, y):
        """Return which postures are inside the joint limits, shape (B,) bool."""
        return np.all((y >= self.robot.lower) & (y <= self.robot.upper), axis=1)

    # ---------------------------------------------------------------- starts
    def task_gaussian_starts(self, n, rng):
        """
        Draw ``n`` constrained postures from the Gaussian start distribution.

        Parameters
        ----------
        n : int
            Number of postures.
        rng : numpy.random.Generator
            Random generator.

        Returns
        -------
        numpy.ndarray, shape (n, D)
            Postures outside the obstacle and inside the box.

        """
        out = np.empty((0, self.Y.shape[1]))
        offset = np.asarray(self.info.get('hand_offset', (0.1, 0.0)))
        while out.shape[0] < n:
            left = self.start_mean[None, :2] + self.start_std * rng.standard_normal((2 * n, 2))
            y = np.concatenate([left, left + offset], axis=1)
            ok = self.within_limits(y) & ~self.in_obstacle(self.effectors(y))
            out = np.concatenate([out, y[ok]])
        return out[:n]

    def heldout_starts(self, n, seed):
        """
        Return ``n`` held-out start postures for the greedy evaluation.

        Parameters
        ----------
        n : int
            Number of postures.
        seed : int
            Seed of the random generator.

        Returns
        -------
        numpy.ndarray, shape (n, D)

        """
        rng = np.random.default_rng(seed)
        if self.start == 'task_gaussian':
            return self.task_gaussian_starts(n, rng)
        out = np.empty((0, self.Y.shape[1]))
        k = 0
        while out.shape[0] < n and k < 20:
            Y = _load_demonstrations(self.name, seed=10007 + 31 * seed + k,
                                     n=max(n, self.Y.shape[0]))[0]
            eff = self.effectors(Y)
            ok = ~self.in_obstacle(eff) & (self.distance(self.task_space(eff))
                                           > 2 * self.success_radius)
            out = np.concatenate([out, Y[ok]])
            k += 1
        return out[:n]

    def settings(self):
        """Return the scalar settings as a JSON-serialisable dict."""
        keys = ['name', 'theta', 'reward', 'penalty', 'constraint_tol', 'variance_threshold',
                'start', 'start_std', 'alpha', 'gamma', 'beta', 'dt', 'episodes', 'steps',
                'action_magnitude', 'latent_action_magnitude', 'diagonals', 'latent_grid',
                'full_grid', 'success_radius', 'lookahead_box', 'init_infeasible', 'alpha_tau',
                'init_spread']
        out = {k: getattr(self, k) for k in keys}
        out['terminal_update'] = list(self.terminal_update)
        out['target'] = np.asarray(self.target).tolist()
        out['obstacles'] = [[np.asarray(lo).tolist(), np.asarray(hi).tolist()]
                            for lo, hi in self.obstacles]
        out['learners'] = list(self.learners)
        return out

    def with_settings(self, **overrides):
        """Return a copy with fields replaced."""
        return replace(self, **overrides)


# ------------------------------------------------------------------ loading
def _load_demonstrations(name, seed=0, n=None):
    """Return ``(Y, info)`` from :func:`latent_control.demonstrations.make_demonstrations`."""
    from latent_control.demonstrations import make_demonstrations
    demos = make_demonstrations(name, seed=seed, n=n)
    return np.asarray(demos.Y, dtype=float), dict(demos.info or {})


def _layout_from_points(P, gap, wall_from_below):
    """
    Lay out the target and a wall from demonstrated 2-D or 3-D points.

    Parameters
    ----------
    P : numpy.ndarray, shape (N, P)
        Demonstrated (left) end-effector positions.
    gap : float
        Corridor width as a fraction of the ``t`` range (``wall_from_below=False``).
    wall_from_below : bool
        Wall from below up to 20 % above the median ``t`` (reach around it).

    Returns
    -------
    origin, axes, target_index, obstacles, extent

    """
    origin = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - origin, full_matrices=False)
    axes = vt[:2]
    st = (P - origin) @ axes.T
    smin, smax = st[:, 0].min(), st[:, 0].max()
    tmin, tmax = st[:, 1].min(), st[:, 1].max()
    ds, dt = smax - smin, tmax - tmin
    tmed = np.median(st[:, 1])
    aim = np.array([smin + 0.15 * ds, tmed])
    target_index = int(np.argmin(((st - aim) ** 2).sum(axis=1)))
    smid = 0.5 * (smin + smax)
    half = 0.05 * ds
    far = 10.0 * max(ds, dt)
    if wall_from_below:
        obstacles = [(np.array([smid - half, tmin - far]),
                      np.array([smid + half, tmed + 0.2 * dt]))]
    else:
        obstacles = [(np.array([smid - half, tmin - far]),
                      np.array([smid + half, tmed - 0.5 * gap * dt])),
                     (np.array([smid - half, tmed + 0.5 * gap * dt]),
                      np.array([smid + half, tmax + far]))]
    return origin, axes, target_index, obstacles, max(ds, dt)


def make_task(name, **overrides):
    """
    Build one of the thesis tasks with its settings.

    Parameters
    ----------
    name : str
        ``'bimanual_hands'``, ``'bimanual_arms'`` or ``'lwr_plane'``.
    **overrides
        Any :class:`Task` field (e.g. ``episodes=200``, ``Y=array``), plus
        ``demo_seed`` (int) and ``n_demos`` (int) for the demonstrations.

    Returns
    -------
    Task

    """
    if name not in TASK_NAMES:
        raise ValueError(f'name must be one of {TASK_NAMES}, got {name!r}')
    from latent_control.robots import make_robot
    robot = make_robot(_ROBOT[name])
    demo_seed = int(overrides.pop('demo_seed', 0))
    n_demos = overrides.pop('n_demos', None)
    if 'Y' in overrides:
        Y, info = np.asarray(overrides.pop('Y'), dtype=float), dict(overrides.pop('info', {}))
    else:
        Y, info = _load_demonstrations(name, seed=demo_seed, n=n_demos)
    if name == 'bimanual_hands':
        base = {
            'target': np.array([0.0, 0.0, 0.1, 0.0]), 'theta': 0.75,
            'obstacles': [(np.array([0.25, 0.25]), np.array([0.75, 0.75]))],
            'obstacle_points': 'hands_and_ball', 'constraint_tol': 0.05,
            'start': 'task_gaussian', 'start_mean': np.array([1.0, 1.0, 1.1, 1.0]),
            'start_std': 0.1, 'alpha': 0.9, 'gamma': 0.95, 'beta': 10.0, 'dt': 0.1,
            'episodes': 5000, 'steps': 500, 'diagonals': False, 'success_radius': 0.1,
            'latent_action_magnitude': 0.3,
            'learners': ('gplvm', 'full')}
        info.setdefault('hand_offset', [0.1, 0.0])
    else:
        base = {'theta': 0.35 if name == 'bimanual_arms' else 4.0,
                'alpha': 0.4 if name == 'bimanual_arms' else 0.8,
                'gamma': 0.99, 'beta': 20.0, 'dt': 0.05, 'episodes': 5000, 'steps': 1000,
                'diagonals': True, 'start': 'latent_uniform', 'learners': ('gplvm', 'pca'),
                'terminal_update': ()}
        tmp = Task(name=name, robot=robot, Y=Y, target=np.zeros(1), theta=1.0, info=info)
        eff = tmp.effectors(Y)
        if name == 'bimanual_arms':
            origin, axes, ti, obstacles, extent = _layout_from_points(eff[:, 0, :], 0.3, False)
            base.update(constraint_tol=0.005, success_radius=0.1, obstacle_points='all',
                        lookahead_box=True, init_infeasible=True, alpha_tau=500.0,
                        latent_action_magnitude=0.3, init_spread=1e-3)
        else:
            if 'plane_normal' not in info or 'plane_point' not in info:
                raise ValueError('lwr_plane demonstrations must give info plane_point and '
                                 'plane_normal')
            origin, axes, ti, obstacles, extent = _layout_from_points(eff[:, 0, :], 0.0, True)
            base.update(constraint_tol=0.003, success_radius=0.05 * extent,
                        obstacle_points='all')
        base.update(plane_origin=origin, plane_axes=axes, obstacles=obstacles,
                    target=tmp.task_space(eff[ti:ti + 1])[0])
        info = dict(info, target_posture=Y[ti].tolist())
    base.update(overrides)
    return Task(name=name, robot=robot, Y=Y, info=info, demo_seed=demo_seed, **base)
