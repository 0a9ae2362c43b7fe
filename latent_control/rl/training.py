"""
Training TD(0) learners over trials x episodes, vectorised, and greedy evaluation.

All trials run as one batch of agents: every step evaluates the soft-max look-ahead
of every agent at once (``B A`` feature evaluations), executes the ``B`` chosen
latent points through the environment in one ``decode`` call, and applies the ``B``
TD(0) updates in one scatter. Agents run their episodes independently (an agent
whose episode ends is reset at once, in a batch with the others that ended that
step); an agent that has finished its episodes idles until the last one is done.

Choices the thesis leaves open
------------------------------
- Initial weights "initialised randomly in every trial": uniform in
  ``init_scale * [1, 1.1)`` with ``init_scale = 1 / (1 - gamma)``, the largest
  return of rewards <= 1: random, and optimistic everywhere. With small initial
  weights every visited state soon looks better than the unvisited ones (all
  rewards are positive) and measured runs stalled where they first collected
  reward, short of the target (the same happened with weights uniform in
  ``[0, 1 / (1 - gamma))``: the hovering plateau's value ``r / (1 - gamma)`` beat
  the unvisited target's mean initial value); optimism everywhere makes the soft-max
  explore what it has not seen until the values there are learnt. The random part,
  ``init_spread`` (``Task.init_spread``, 0.1 by default, 0.001 on ``bimanual_arms``),
  persists where the visited states leave the weights unconstrained; on the arms task
  it was larger than the value contrast near the target and left maxima off the
  target (measured in :mod:`latent_control.rl.tasks`).
- Terminal points: the look-ahead evaluates ``V(z + dt u)`` also where the step
  would end the episode (inside an obstacle, beyond the boundary), but TD(0) only
  updates the states an episode passes through, so those values kept their
  optimistic initial weights and the greedy policy stepped into the obstacle
  (measured: 68 % of greedy runs on ``bimanual_hands``). The terminal-point update
  also moves the value of the point a terminal transition ended at towards the
  penalty, ``w += alpha (R0 - V(z')) b(z')``, so the look-ahead learns where the
  episode ends. It is a per-task setting (``Task.terminal_update``: the termination
  reasons it applies to; ``terminal_update=`` overrides it): on for every reason on
  ``bimanual_hands``, where it was measured to help (4 trials x 400 episodes, greedy
  success 32 % without, 84 % with), and off on ``bimanual_arms`` and ``lwr_plane``,
  where it hurts. Measured on both with 4 trials x
  800 episodes, seed 0, alpha 0.8, the same GPLVM, greedy success from 100 held-out
  starts per trial, every reason on or none:
  ``bimanual_arms`` 60.3 % with it (per trial 68, 85, 2, 86 %) and 85.5 % without
  (84-87 %); ``lwr_plane`` 59.3 % with it (77, 0, 72, 88 %) and 88.0 % without
  (84-93 %). Restricted to
  obstacle ends (``('obstacle',)``) it hurts as much on ``bimanual_arms`` (61.0 %:
  87, 68, 87, 2 %), so the constraint ends near the edge of the demonstrations are
  not the cause. The failed trials' greedy paths time out short of the target
  rather than hit the wall: with the update 80 % (arms) and 81 % (plane) of the
  greedy runs came within twice the success radius against 60 % and 59 % within it
  (without: 85.5 % and 88.0 % for both radii), suggesting a learnt value maximum
  a radius or two off the target in those trials. The mechanism is not isolated;
  the update, with alpha 0.8 from optimistic weights near ``1 / (1 - gamma) =
  100``, makes large changes to every RBF overlapping an end point and so changes
  where the optimistic agents explore. Ten-trial runs (10 x 1500 episodes): 57.5 %
  arms and 67.5 % plane with the update; without it 87.6 % plane, and 63.5 % arms
  at alpha 0.8, which also needed a smaller learning rate (see
  :mod:`latent_control.rl.tasks`; runs before the update existed, with an earlier
  GPLVM fit, had given 91.2 % and 88.1 %). Without any update the arms task
  declines with longer training (52.8 % after 10 x 3000 at alpha 0.4; its failed
  greedy runs there time out (305 of 1000) or walk into the obstacle (141); in the
  default 25 x 5000 run 492 of 2500 walk out of the box); the update on boundary
  ends alone, ``('boundary',)``, gave 75.3 % after 10 x 3000 but 65.1 % in the
  default 25 x 5000 run (against 70.6 % without; the failed runs then walk into
  the obstacle), so it is not used. The three rules below replace it there.
- Look-ahead at the box (``Task.lookahead_box``, setting ``lookahead_box=``): a
  candidate ``z + dt u`` outside the learner's box gets the value ``R0``
  (:func:`~latent_control.rl.policy.box_lookahead`), in training and in the greedy
  evaluation alike. It is exact and needs no decode: that transition ends the
  episode with the penalty and no successor, so its TD target ``r + gamma V`` is
  ``R0``, whereas the features, clamped at the box, would give it the value of the
  nearest box point (unvisited beyond the feasible region, so still optimistic).
  The value functions store it as ``meta['box_penalty']``, which
  :func:`~latent_control.rl.policy.softmax_step` applies by default.
- Infeasible initial weights (``Task.init_infeasible``, ``init_infeasible=``): the
  RBF centres whose decoded posture would end an episode (obstacle, joint limits,
  constraint, variance: :func:`infeasible_centres`, one decode of the ``M``
  centres per learner) start at ``R0`` instead of the optimistic value. No episode
  passes through them, so TD(0) changes them only through the features they share
  with visited states, and near an obstacle the look-ahead blends them in: with
  optimistic weights there the greedy runs cut corners into it.
- Decaying learning rate (``Task.alpha_tau``, ``alpha_tau=``): in episode ``e`` of
  an agent the step size is ``alpha / (1 + e / alpha_tau)``, which satisfies the
  usual stochastic-approximation conditions (sum of the rates infinite, of their
  squares finite). With a constant rate the learnt value maximum near the target
  wanders: the reward ``exp(-0.35 d^2)`` of the arms task changes by 0.5 % within
  0.12 m of the target, so the value there differs from its maximum by only about
  0.3 of 100, less than the TD updates' fluctuation. Measured (box rule, 10 x 3000,
  seed 0): the greedy timeouts end at the learnt maximum, which lay 0.10-0.13 m
  from the target (beyond the 0.1 m success radius) in the five trials with 5-48 %
  success and 0.05-0.09 m in the five with 65-91 %; with ``alpha_tau = 500`` it
  lay 0.01-0.09 m away in all ten trials and only 23 of 1000 runs timed out.
- Measured on ``bimanual_arms`` (10 trials x 3000 episodes, alpha 0.4, seed 0, the
  default GPLVM, greedy success from 100 held-out starts per trial; end counts of
  the 1000 greedy runs): none of the rules 52.8 % (3-89 % per trial; 305 timeouts,
  141 obstacle); box rule 48.2 % (5-91 %; 363 timeouts, 135 obstacle, no boundary);
  box rule and infeasible weights 74.7 % (nine trials 72-88 %, one 5 %; 232
  timeouts, 11 obstacle); ``alpha_tau = 500`` alone 81.2 % (63-87 %; 23 timeouts,
  110 obstacle, 49 constraint, 6 boundary); all three 81.5 % (nine trials 82-87 %,
  one 63 %; 160 timeouts, 15 obstacle, 10 constraint, no boundary). The timeouts
  left with all three mostly start beyond the wall, where the reward (about 0.04 at
  3 m) and so the learnt value is small and flat (0-7): the greedy runs stall there
  instead of finding the corridor (only 1.9 % of the runs came within twice the
  success radius without reaching it). Seed 1 (other held-out starts too) gave
  66.3 % (eight trials 77-83 %, two at 21 and 4 %, whose learnt maxima lay 0.13
  and 0.16 m from the target against 0.03-0.09 m in the other eight): the decay
  makes a maximum off the target rarer, it does not rule it out. Shifting the grid
  (widened by up to one spacing) so that a centre lies on the target's latent
  point made it worse: 16.9 % at seed 1 (one trial 84 %, the others 0-62 %; 783
  timeouts, 38.5 % within twice the radius) and 43.8 % in a 25 x 5000 run (ten
  trials 0-1 %), so it was dropped. Also at seed 1 (lead, session 10):
  ``alpha_tau = 200`` with the other two rules 62.7 % (two trials at 3 %, 331
  timeouts), and the box rule with the decay but without the infeasible weights
  73.8 % (every trial 59-81 %; 53 timeouts, 102 obstacle, 107 constraint): the
  infeasible weights remove the obstacle ends but leave some trials with a maximum
  off the target. The default
  25 x 5000 run with all three: 78.4 % (22 trials 82-88 %, three at 17, 19 and
  63 %; of 2500 greedy runs 481 timed out, 34 hit the obstacle, 25 broke the
  constraint, none left the box; 84.4 % came within twice the success radius)
  against 70.6 % without; hands within 2.8 mm of 0.1 m apart on every successful
  path; PCA 0 % as before (2434 of its 2500 runs end on the constraint). Training
  took 1361 + 1081 CPU s (GPLVM + PCA, shared machine) against 1002 + 244 before:
  fewer episodes end early, PCA's least. ``bimanual_hands`` and ``lwr_plane``
  keep none of them (their default runs, 85 % and 87.6 %, were measured without).
- Reward curve: the mean over trials of the accumulated episode reward (penalty
  included), averaged in blocks of ``block`` episodes (default ``episodes // 50``,
  at least 1); the per-trial block means give the ``+-`` s.d. band.
- Greedy evaluation: the arg-max look-ahead action from ``eval_starts`` held-out
  starts (:meth:`Task.heldout_starts`) for ``eval_steps`` steps (default: the
  task's steps); an episode succeeds when the task-space distance to the target
  falls below ``task.success_radius`` before it is terminated.

"""

from dataclasses import dataclass, field
import time

from latent_control.rl.environment import LatentEnv, REASONS
from latent_control.rl.features import RBFGrid
from latent_control.rl.policy import axis_actions, box_lookahead, sample_actions
from latent_control.rl.td0 import td_error, ValueFunction
import numpy as np

__all__ = ['TrainResult', 'make_learner', 'train_td0', 'evaluate_greedy', 'block_means']


@dataclass
class TrainResult:
    """
    Outcome of :func:`train_td0`.

    Attributes
    ----------
    value_functions : list of ValueFunction
        One per trial.
    episode_rewards : numpy.ndarray, shape (trials, episodes)
        Accumulated reward of every training episode.
    reward_curve, reward_curve_std : numpy.ndarray, shape (episodes // block,)
        Block means over trials (mean and s.d. across trials).
    block : int
    success_rate : float
        Greedy success rate, over trials and held-out starts.
    evaluation : dict
        See :func:`evaluate_greedy`.
    agent_steps : int
        Training transitions executed (all agents).
    seconds : float
        Training wall-clock time.
    env : LatentEnv
    actions : numpy.ndarray, shape (A, Q)
    snapshots : list of numpy.ndarray
        Task-space trajectories of trial 0 at regular episodes (Fig. 5.8 a, b).
    cpu_seconds : float
        Training CPU time of this process (the honest figure on a shared machine).

    """

    value_functions: list
    episode_rewards: np.ndarray
    reward_curve: np.ndarray
    reward_curve_std: np.ndarray
    block: int
    success_rate: float
    evaluation: dict
    agent_steps: int
    seconds: float
    env: LatentEnv = None
    actions: np.ndarray = None
    snapshots: list = field(default_factory=list)
    cpu_seconds: float = None

    @property
    def steps_per_second(self):
        """Training agent-steps per second."""
        return self.agent_steps / max(self.seconds, 1e-9)

    def summary(self):
        """Return a JSON-serialisable summary."""
        ev = {k: v for k, v in self.evaluation.items()
              if k not in ('paths_x', 'paths_z') and not isinstance(v, np.ndarray)}
        return {'success_rate': float(self.success_rate),
                'reward_curve': self.reward_curve.tolist(),
                'reward_curve_std': self.reward_curve_std.tolist(),
                'block': int(self.block),
                'final_reward': float(self.reward_curve[-1]) if self.reward_curve.size else None,
                'agent_steps': int(self.agent_steps), 'train_seconds': float(self.seconds),
                'train_cpu_seconds': (None if self.cpu_seconds is None
                                      else float(self.cpu_seconds)),
                'agent_steps_per_second': float(self.steps_per_second),
                'evaluation': ev}


def block_means(R, block):
    """
    Average episode rewards in blocks of episodes.

    Parameters
    ----------
    R : numpy.ndarray, shape (trials, episodes)
        Episode rewards.
    block : int
        Episodes per block.

    Returns
    -------
    mean, std : numpy.ndarray, shape (episodes // block,)
        Mean over trials of the per-trial block means, and their s.d. across trials.

    """
    n = R.shape[1] // block
    per_trial = R[:, :n * block].reshape(R.shape[0], n, block).mean(axis=2)
    return per_trial.mean(axis=0), per_trial.std(axis=0)


def make_learner(task, model, *, grid_n=None, width=0.6, **env_kw):
    """
    Build the environment, the RBF grid and the action set of one learner.

    Parameters
    ----------
    task : Task
        The task.
    model : state model (GPLVM, PCA or IdentityModel)
        State model (decode / encode).
    grid_n : int, optional
        Centres per dimension (default ``task.latent_grid``, or ``task.full_grid``
        for the identity model).
    width : float
        RBF width in grid spacings.
    **env_kw
        :class:`LatentEnv` options.

    Returns
    -------
    env : LatentEnv
    grid : RBFGrid
    actions : numpy.ndarray, shape (A, Q)

    """
    env = LatentEnv(task, model, **env_kw)
    if grid_n is None:
        grid_n = task.full_grid if env.is_full else task.latent_grid
    grid = RBFGrid(env.lower, env.upper, grid_n, width=width)
    mag = task.action_magnitude
    if not env.is_full and task.latent_action_magnitude is not None:
        mag = task.latent_action_magnitude
    actions = axis_actions(env.dim, mag, task.diagonals)
    return env, grid, actions


class _Values:
    """
    Look-ahead values, current values and TD(0) updates for a batch of agents.

    Uses the separable stencil of :meth:`RBFGrid.stencil` when the action set only
    moves each dimension by ``-delta_k, 0`` or ``+delta_k`` (axis and diagonal
    actions, less than one grid spacing per step): then one gathered block of
    weights per agent gives the values of every neighbour and of the point itself,
    and the same indices take the update. Otherwise it falls back to evaluating the
    truncated features of every candidate (:meth:`RBFGrid.active`).
    """

    def __init__(self, grid, actions, dt):
        self.grid = grid
        self.steps = dt * actions
        self.q = grid.dim
        delta = np.abs(self.steps).max(axis=0)
        on_stencil = np.all(np.isclose(np.abs(self.steps), 0.0)
                            | np.isclose(np.abs(self.steps), delta), axis=None)
        self.stencil = bool(on_stencil and np.all(delta > 0)
                            and grid.stencil_supported(delta))
        self.delta = delta
        signs = np.rint(np.sign(self.steps)).astype(np.int64) + 1
        self.combos = (signs * 3 ** np.arange(self.q)[::-1]).sum(axis=1)
        self.centre = int((3 ** np.arange(self.q)).sum())

    def lookahead(self, Wf, rowoff, S):
        """Return (values of the candidates (B, A), value of S (B,), state for update)."""
        if self.stencil:
            idx, G = self.grid.stencil(S, self.delta)
            idx += rowoff[:, None]
            B, Q, _, L = G.shape
            T = Wf[idx]
            C, R = 1, L ** (Q - 1)
            for k in range(Q - 1, -1, -1):
                T = (T.reshape(B, C * R, L) @ G[:, k].transpose(0, 2, 1)).reshape(B, C, R, 3)
                T = T.transpose(0, 3, 1, 2)
                C, R = 3 * C, R // L
            T = T.reshape(B, -1)
            return T[:, self.combos], T[:, self.centre], (idx, G)
        b, q = S.shape
        a = self.steps.shape[0]
        cand = (S[:, None, :] + self.steps[None, :, :]).reshape(-1, q)
        cidx, cval = self.grid.active(cand, check=False)
        k = cidx.shape[1]
        cidx = cidx.reshape(b, a, k) + rowoff[:, None, None]
        qv = np.einsum('bak,bak->ba', Wf[cidx], cval.reshape(b, a, k))
        idx, val = self.grid.active(S, check=False)
        idx += rowoff[:, None]
        return qv, np.einsum('bk,bk->b', Wf[idx], val), (idx, val)

    def value(self, Wf, rowoff, S):
        """Return V(S) (B,) of each agent's own weights."""
        idx, val = self.grid.active(S, check=False)
        return np.einsum('bk,bk->b', Wf[idx + rowoff[:, None]], val)

    def update(self, Wf, state, step, rowoff=None, S=None):
        """
        Apply ``w += step b(z)`` (step (B,) = alpha delta, 0 for idle agents).

        With the stencil in more than 2 dimensions the extended block is much larger
        than the point's own window, so the own window's features are evaluated
        again (``rowoff`` and ``S`` needed) instead of scattering zeros.
        """
        idx, G = state
        if self.stencil and self.q > 2:
            idx, val = self.grid.active(S, check=False)
            idx += rowoff[:, None]
        elif self.stencil and self.q == 1:
            val = G[:, 0, 1, :]
        elif self.stencil:
            val = (G[:, 0, 1, :, None] * G[:, 1, 1, None, :]).reshape(G.shape[0], -1)
        else:
            val = G
        Wf[idx] += step[:, None] * val


def infeasible_centres(env, grid):
    """
    Return which RBF centres decode to a state that would end an episode.

    Parameters
    ----------
    env : LatentEnv
        The learner's environment (decode and termination rules).
    grid : RBFGrid
        The value function's basis functions.

    Returns
    -------
    numpy.ndarray of bool, shape (M,)
        True where :meth:`LatentEnv.evaluate` of the centre's decoded posture gives
        a termination reason (obstacle, joint limits, constraint, variance).

    """
    C = grid.centres()
    y, var = env.decode(C)
    return env.evaluate(C, y, var)[1] > 0


def _terminal_codes(spec):
    """Return the reason codes (int array) a ``terminal_update`` setting names."""
    if spec is True or spec is False:
        return np.array([c for c in REASONS if c > 0 and spec], dtype=np.int64)
    if isinstance(spec, str):
        spec = (spec,)
    names = {v: k for k, v in REASONS.items() if k > 0}
    try:
        codes = [names[n] for n in spec]
    except (KeyError, TypeError):
        raise ValueError(f'terminal_update must be a bool or reason names from '
                         f'{sorted(names)}, got {spec!r}') from None
    return np.array(codes, dtype=np.int64)


def train_td0(latent_model, task, *, episodes=None, steps=None, trials=1, seed=0,
              **settings):
    """
    Learn value functions with TD(0) and a soft-max look-ahead policy.

    Parameters
    ----------
    latent_model : object
        ``decode``/``encode`` model (GPLVM, PCAModel, or ``IdentityModel`` for the
        full-space learner).
    task : Task
        The task.
    episodes, steps : int, optional
        Default: the task's.
    trials : int
        Independent learners (agents), run as one batch.
    seed : int
        Seed of the random generator.
    **settings
        ``alpha, gamma, beta, dt`` (override the task's), ``grid_n``, ``width``,
        ``init_scale`` (``1 / (1 - gamma)``) and ``init_spread`` (default
        ``task.init_spread``; weights uniform in ``init_scale [1, 1 + init_spread)``),
        ``block``, ``eval_starts`` (100), ``eval_steps``,
        ``eval_seed``, ``snapshots`` (number of trial-0 trajectories kept, 0),
        ``tracking``, ``tau``, ``noise_std``, ``encode_method``, ``margin``,
        ``learner`` (a name stored in the value functions' meta),
        ``terminal_update`` (default ``task.terminal_update``; True for every
        termination reason, False for none, or a sequence of reason names of
        :data:`~latent_control.rl.environment.REASONS`: see the module docstring).

    Returns
    -------
    TrainResult

    """
    episodes = int(task.episodes if episodes is None else episodes)
    steps = int(task.steps if steps is None else steps)
    trials = int(trials)
    if episodes < 1 or steps < 1 or trials < 1:
        raise ValueError(f'episodes, steps and trials must be >= 1, got {episodes}, {steps}, '
                         f'{trials}')
    s = dict(settings)
    alpha = float(s.pop('alpha', task.alpha))
    gamma = float(s.pop('gamma', task.gamma))
    beta = float(s.pop('beta', task.beta))
    dt = float(s.pop('dt', task.dt))
    init_scale = float(s.pop('init_scale', 1.0 / (1.0 - gamma)))
    init_spread = float(s.pop('init_spread', task.init_spread))
    if not init_spread >= 0.0:
        raise ValueError(f'init_spread must be >= 0, got {init_spread!r}')
    block = int(s.pop('block', max(1, episodes // 50)))
    eval_starts = int(s.pop('eval_starts', 100))
    eval_steps = int(s.pop('eval_steps', steps))
    eval_seed = int(s.pop('eval_seed', seed + 1))
    n_snap = int(s.pop('snapshots', 0))
    update_codes = _terminal_codes(s.pop('terminal_update', task.terminal_update))
    box_rule = bool(s.pop('lookahead_box', task.lookahead_box))
    init_infeasible = bool(s.pop('init_infeasible', task.init_infeasible))
    alpha_tau = s.pop('alpha_tau', task.alpha_tau)
    if alpha_tau is not None and not float(alpha_tau) > 0:
        raise ValueError(f'alpha_tau must be positive or None, got {alpha_tau!r}')
    learner = s.pop('learner', type(latent_model).__name__)
    env_kw = {k: s.pop(k) for k in ('tracking', 'tau', 'noise_std', 'encode_method', 'margin')
              if k in s}
    grid_kw = {k: s.pop(k) for k in ('grid_n', 'width') if k in s}
    if s:
        raise ValueError(f'unknown settings: {sorted(s)}')
    task = task.with_settings(dt=dt)
    env, grid, actions = make_learner(task, latent_model, **grid_kw, **env_kw)
    rng = np.random.default_rng(seed)
    W = init_scale * (1.0 + init_spread * rng.random((trials, grid.size)))
    if init_infeasible:
        W[:, infeasible_centres(env, grid)] = task.penalty

    t0 = time.perf_counter()
    c0 = time.process_time()
    vals = _Values(grid, actions, dt)
    Wf = W.reshape(-1)
    rowoff = np.arange(trials, dtype=np.int64) * grid.size
    steps_a = vals.steps
    S, y = env.sample_starts(trials, rng)
    rewards = np.zeros((trials, episodes))
    ep = np.zeros(trials, dtype=np.int64)
    t_ep = np.zeros(trials, dtype=np.int64)
    acc = np.zeros(trials)
    active = np.ones(trials, dtype=bool)
    agent_steps = 0
    snap_every = max(1, episodes // n_snap) if n_snap else 0
    snapshots, current = [], []
    perfect = env.tracking == 'perfect'
    n_active = trials
    while True:
        qv, v, state = vals.lookahead(Wf, rowoff, S)
        if box_rule:
            box_lookahead(qv, S, steps_a, grid.lower, grid.upper, task.penalty)
        a = sample_actions(qv, beta, rng)
        S_cmd = S + steps_a[a]
        S_new, y, r, reason, x, _ = env.step(S_cmd, y, rng)
        v_new = qv[np.arange(trials), a] if perfect else vals.value(Wf, rowoff, S_new)
        terminal = reason > 0
        delta = td_error(r, v, v_new, gamma, terminal)
        alpha_t = alpha if alpha_tau is None else alpha / (1.0 + ep / float(alpha_tau))
        step = alpha_t * delta
        if n_active < trials:
            step *= active
        vals.update(Wf, state, step, rowoff, S)
        if update_codes.size and terminal.any():
            t = np.flatnonzero(terminal & active & np.isin(reason, update_codes))
            if t.size:
                ti, tv = grid.active(S_cmd[t], check=False)
                ti += rowoff[t, None]
                vt = np.einsum('bk,bk->b', Wf[ti], tv)
                at = alpha_t if np.ndim(alpha_t) == 0 else alpha_t[t]
                Wf[ti] += (at * (r[t] - vt))[:, None] * tv
        agent_steps += n_active
        acc += r
        t_ep += 1
        if snap_every and active[0] and ep[0] % snap_every == 0:
            current.append(x[0].copy())
        S = S_new
        ended = terminal | (t_ep >= steps)
        ended &= active
        if ended.any():
            e = np.flatnonzero(ended)
            rewards[e, ep[e]] = acc[e]
            if snap_every and ended[0] and ep[0] % snap_every == 0:
                snapshots.append(np.array(current))
            if ended[0]:
                current = []
            ep[e] += 1
            acc[e] = 0.0
            t_ep[e] = 0
            active &= ep < episodes
            n_active = int(active.sum())
            if not n_active:
                break
            e = e[ep[e] < episodes]
            if e.size:
                S0, y0 = env.sample_starts(e.size, rng)
                S = S.copy()
                y = np.array(y, copy=True)
                S[e], y[e] = S0, y0
    seconds = time.perf_counter() - t0
    cpu_seconds = time.process_time() - c0

    curve, curve_std = block_means(rewards, block)
    meta = {'learner': learner, 'task': task.name, 'alpha': alpha, 'gamma': gamma,
            'beta': beta, 'dt': dt, 'episodes': episodes, 'steps': steps,
            'mean': env.mean.tolist(), 'scale': env.scale.tolist(),
            'actions': actions.tolist(), 'tracking': env.tracking,
            'box_penalty': float(task.penalty) if box_rule else None}
    vfs = [ValueFunction(grid, W[i].copy(), dict(meta, trial=i, seed=seed))
           for i in range(trials)]
    evaluation = evaluate_greedy(W, grid, env, actions, task, n_starts=eval_starts,
                                 steps=eval_steps, seed=eval_seed,
                                 box_penalty=task.penalty if box_rule else None)
    return TrainResult(vfs, rewards, curve, curve_std, block, evaluation['success_rate'],
                       evaluation, agent_steps, seconds, env, actions, snapshots, cpu_seconds)


def evaluate_greedy(W, grid, env, actions, task, *, n_starts=100, steps=None, seed=1,
                    starts=None, keep_paths=10, box_penalty='task'):
    """
    Run the greedy policies of all trials from the same held-out starts.

    Parameters
    ----------
    W : numpy.ndarray, shape (trials, M)
        Weights (or a single (M,) vector).
    grid : RBFGrid
        Basis functions of the value functions.
    env : LatentEnv
        The learner's environment.
    actions : numpy.ndarray, shape (A, Q)
        Discrete action set.
    task : Task
        The task.
    n_starts : int
        Number of held-out starts.
    steps : int, optional
        Steps per episode.
    seed : int
        Seed of the held-out starts.
    starts : numpy.ndarray, shape (n, D), optional
        Start postures instead of :meth:`Task.heldout_starts`.
    keep_paths : int
        Trial-0 paths kept (task and learner coordinates) for figures.
    box_penalty : 'task', float or None
        The look-ahead value of candidates outside the learner's box
        (:func:`~latent_control.rl.policy.box_lookahead`; the value functions' rule
        ``meta['box_penalty']``); ``'task'``: ``task.penalty`` when
        ``task.lookahead_box``, else None; None: the value function alone.

    Returns
    -------
    dict
        ``success_rate`` (over trials x starts), ``success_rate_per_trial`` (list),
        ``success_rate_std`` (across trials), ``mean_path_length`` (m, task space,
        of the (left) end-effector, successful episodes), ``max_constraint_error``
        (m, over successful paths), ``violation_fraction`` (fraction of steps of
        all episodes with constraint error above the task's tolerance),
        ``reasons`` (count of every end), ``n_starts``, ``success_by_radius``
        (success rates had the radius been 1, 2, 3, 5 times ``success_radius``:
        the closest approach before termination), ``median_min_distance`` (m),
        plus ``paths_x`` and
        ``paths_z`` (lists of arrays) for figures.

    """
    W = np.atleast_2d(W)
    if isinstance(box_penalty, str):
        if box_penalty != 'task':
            raise ValueError(f"box_penalty must be 'task', a float or None, got {box_penalty!r}")
        box_penalty = task.penalty if task.lookahead_box else None
    steps = int(task.steps if steps is None else steps)
    if starts is None:
        starts = task.heldout_starts(n_starts, seed)
    n = starts.shape[0]
    trials = W.shape[0]
    S0, y0 = env.starts_from_postures(starts)
    S = np.tile(S0, (trials, 1))
    y = np.tile(y0, (trials, 1))
    rows = np.repeat(np.arange(trials), n)
    B = S.shape[0]
    rng = np.random.default_rng(seed + 7)
    # the start itself may already be infeasible (e.g. PCA cannot represent it)
    y_dec, var = env.decode(S)
    y_start = y_dec if env.tracking == 'perfect' else y
    _, reason0, x, cerr = env.evaluate(S, y_start, var)
    alive = reason0 == 0
    success = alive & (task.distance(x) < task.success_radius)
    running = alive & ~success
    end_reason = np.where(alive, 0, reason0)
    eff0 = task.effectors(y_start)[:, 0, :]
    min_dist = np.where(alive, task.distance(x), np.inf)
    length = np.zeros(B)
    max_cerr = cerr.copy()
    viol_steps = (cerr > (task.constraint_tol or np.inf)).astype(float)
    n_steps = np.ones(B)
    keep = min(keep_paths, n)
    paths_x = [[x[i].copy()] for i in range(keep)]
    paths_z = [[S[i].copy()] for i in range(keep)]
    vals = _Values(grid, actions, env.task.dt)
    Wf = np.ascontiguousarray(W).reshape(-1)
    for _ in range(steps):
        if not running.any():
            break
        k = np.flatnonzero(running)
        qv, _, _ = vals.lookahead(Wf, rows[k] * grid.size, S[k])
        if box_penalty is not None:
            box_lookahead(qv, S[k], vals.steps, grid.lower, grid.upper, box_penalty)
        a = np.argmax(qv, axis=1)
        S_new, y_new, _, reason, x, cerr = env.step(S[k] + vals.steps[a], y[k], rng)
        eff = task.effectors(y_new)[:, 0, :]
        length[k] += np.linalg.norm(eff - eff0[k], axis=1)
        eff0[k] = eff
        max_cerr[k] = np.maximum(max_cerr[k], cerr)
        viol_steps[k] += cerr > (task.constraint_tol or np.inf)
        n_steps[k] += 1
        S[k], y[k] = S_new, y_new
        for j, i in enumerate(k):
            if i < keep:
                paths_x[i].append(x[j].copy())
                paths_z[i].append(S_new[j].copy())
            else:
                break
        term = reason > 0
        end_reason[k[term]] = reason[term]
        dist = task.distance(x)
        min_dist[k[~term]] = np.minimum(min_dist[k[~term]], dist[~term])
        reach = ~term & (dist < task.success_radius)
        success[k[reach]] = True
        running[k[term | reach]] = False
    end_reason[running] = -1            # ran out of steps
    per_trial = success.reshape(trials, n).mean(axis=1)
    names = {-1: 'timeout', 0: 'reached', 1: 'obstacle', 2: 'boundary', 3: 'constraint',
             4: 'variance'}
    reasons = {names[c]: int((end_reason == c).sum()) for c in names}
    return {
        'success_rate': float(success.mean()),
        'success_rate_per_trial': per_trial.tolist(),
        'success_rate_std': float(per_trial.std()),
        'mean_path_length': float(length[success].mean()) if success.any() else None,
        'max_constraint_error': float(max_cerr[success].max()) if success.any() else None,
        'violation_fraction': float(viol_steps.sum() / n_steps.sum()),
        'reasons': reasons, 'n_starts': int(n), 'trials': int(trials),
        'success_radius': float(task.success_radius),
        'success_by_radius': {f'{m:g}': float(np.mean(min_dist < m * task.success_radius))
                              for m in (1, 2, 3, 5)},
        'median_min_distance': float(np.median(min_dist)),
        'paths_x': [np.array(p) for p in paths_x],
        'paths_z': [np.array(p) for p in paths_z],
    }
