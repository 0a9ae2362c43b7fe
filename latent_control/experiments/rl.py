"""
Thesis 5.5.1-5.5.3: TD(0) reaching in GPLVM, PCA and full state spaces.

Subcommands of ``latent-control-experiment``:

``rl-bimanual-hands`` (Fig. 5.7/5.8)
    learners ``gplvm`` (2-D latent, 20 x 20 RBFs, 4 actions) and ``full`` (4-D
    hand space, 20^4 RBFs, 8 actions); 25 trials x 5000 episodes x 500 steps.
``rl-bimanual-arms`` (Fig. 5.10)
    learners ``gplvm`` and ``pca`` (2-D latent spaces of the joint-space
    demonstrations, diagonal actions); 25 x 5000 x 1000.
``rl-lwr-plane`` (Fig. 5.12)
    learners ``gplvm`` and ``pca`` on the LWR plane task; 25 x 5000 x 1000.

Settings are the thesis's except where :mod:`latent_control.rl.tasks` documents a
measured deviation (``bimanual_arms`` alpha 0.4, the hands' latent action size, the
per-task terminal-point update of :mod:`latent_control.rl.training`, and on
``bimanual_arms`` the look-ahead box rule, the infeasible initial weights, the
decaying learning rate, the latent action 0.3 and the initial weights' spread 1e-3).

Options: ``--trials --episodes --steps --seed --json --quick --figures DIR --jobs N
--eval-starts N --tracking {perfect,first_order} --gplvm-iters N``. ``--quick`` runs
a small version (4 trials, 300 episodes, 30 held-out starts, 100 GPLVM iterations)
in well under a minute. Learners run in parallel processes (``--jobs``, default 2:
the two cores).

JSON: ``results.<learner>.success_rate`` (greedy, over trials x held-out starts),
``results.<learner>.reward_curve`` (block means of the episode reward over trials,
``block`` episodes per value), ``reward_curve_std``, ``evaluation`` (per-trial
success, path length, maximal constraint error on successful paths, violation
fraction, end reasons), ``agent_steps_per_second``; ``constraint_kept`` (fraction
of uniform latent samples decoding to postures within the constraint tolerance,
Table 5.3 style); ``crossover_episode`` and ``converged_episode`` for the hands
experiment; ``seconds``.
"""

from concurrent.futures import ProcessPoolExecutor
import functools
import multiprocessing
import time

from latent_control.rl.models import IdentityModel
from latent_control.rl.tasks import make_task
from latent_control.rl.training import make_learner, train_td0
import numpy as np

COMMANDS = {
    'rl-bimanual-hands': ('bimanual_hands', 'thesis 5.5.1 / Fig. 5.7: 2-D latent vs 4-D TD(0)'),
    'rl-bimanual-arms': ('bimanual_arms', 'thesis 5.5.2 / Fig. 5.10: GPLVM vs PCA, corridor'),
    'rl-lwr-plane': ('lwr_plane', 'thesis 5.5.3 / Fig. 5.12: LWR reaching on a plane'),
}


def add_commands(subparsers):
    """
    Register the three RL subcommands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From the experiment CLI.

    """
    for command, (task, help_text) in COMMANDS.items():
        p = subparsers.add_parser(command, help=help_text)
        p.add_argument('--trials', type=int, default=None, help='independent learners (25)')
        p.add_argument('--episodes', type=int, default=None, help='episodes per trial')
        p.add_argument('--steps', type=int, default=None, help='steps per episode')
        p.add_argument('--seed', type=int, default=0)
        p.add_argument('--json', default=None, help='write the result here')
        p.add_argument('--quick', action='store_true', help='small, fast version')
        p.add_argument('--figures', default=None, help='directory for PNG figures')
        p.add_argument('--jobs', type=int, default=2, help='parallel learner processes')
        p.add_argument('--eval-starts', type=int, default=None, help='held-out starts')
        p.add_argument('--tracking', default='perfect', choices=('perfect', 'first_order'))
        p.add_argument('--gplvm-iters', type=int, default=None)
        p.add_argument('--learners', default=None,
                       help="comma-separated subset of the experiment's learners")
        p.set_defaults(func=functools.partial(run, task))


def fit_models(task, learners, *, seed=0, gplvm_iters=300):
    """
    Fit the state models of the learners on the task's demonstrations.

    Parameters
    ----------
    task : latent_control.rl.tasks.Task
        The task (``task.Y`` are the demonstrations).
    learners : sequence of str
        ``gplvm``, ``pca``, ``full``.
    seed : int
        GPLVM seed.
    gplvm_iters : int
        GPLVM optimiser iterations.

    Returns
    -------
    dict
        learner -> model.

    """
    models = {}
    for name in learners:
        if name == 'gplvm':
            from latent_control.gplvm import GPLVM
            models[name] = GPLVM(2, init='pca', seed=seed).fit(task.Y, max_iter=gplvm_iters)
        elif name == 'pca':
            from latent_control.pca import PCAModel
            models[name] = PCAModel(2).fit(task.Y)
        elif name == 'full':
            models[name] = IdentityModel(task.Y.shape[1], task.robot.lower, task.robot.upper)
        else:
            raise ValueError(f'learner must be gplvm, pca or full, got {name!r}')
    return models


def constraint_kept(task, model, n=1000, seed=0):
    """
    Fraction of uniform samples of the learner's box that decode within tolerance.

    Parameters
    ----------
    task : latent_control.rl.tasks.Task
        The task.
    model : object
        State model.
    n : int
        Samples.
    seed : int
        Seed of the samples.

    Returns
    -------
    float or None
        None when the task has no constraint tolerance.

    """
    if task.constraint_tol is None:
        return None
    env, _, _ = make_learner(task, model)
    rng = np.random.default_rng(seed)
    S = env.lower + (env.upper - env.lower) * rng.random((n, env.dim))
    y, _ = env.decode(S)
    return float(np.mean(task.constraint_error(y) <= task.constraint_tol))


def _train_one(args):
    name, model, task, kw = args
    from latent_control.blas_threads import set_blas_threads
    set_blas_threads(1)
    res = train_td0(model, task, learner=name, **kw)
    out = res.summary()
    out['weights'] = np.stack([vf.weights for vf in res.value_functions])
    out['grid'] = res.value_functions[0].grid.settings()
    out['paths_x'] = res.evaluation['paths_x']
    out['paths_z'] = res.evaluation['paths_z']
    out['snapshots'] = res.snapshots
    out['episode_rewards'] = res.episode_rewards
    return name, out


def _episode_marks(curves, block):
    """Crossover (latent above full for good) and convergence episodes of Fig. 5.7."""
    g, f = np.asarray(curves['gplvm']), np.asarray(curves['full'])
    above = g > f
    cross = None
    for i in range(above.size):
        if above[i:].all():
            cross = int(i * block)
            break
    final = g[-max(1, g.size // 10):].mean()
    conv = None
    for i in range(g.size):
        if np.all(g[i:] >= 0.9 * final):
            conv = int(i * block)
            break
    return cross, conv


def run(task_name, args):
    """
    Run one RL experiment (the ``func`` of the subcommands).

    Parameters
    ----------
    task_name : str
        ``bimanual_hands``, ``bimanual_arms`` or ``lwr_plane``.
    args : argparse.Namespace
        Parsed options.

    Returns
    -------
    dict
        JSON-serialisable result (see the module docstring).

    """
    t0 = time.perf_counter()
    quick = bool(getattr(args, 'quick', False))
    task = make_task(task_name)
    learners = list(task.learners)
    if getattr(args, 'learners', None):
        learners = [s.strip() for s in args.learners.split(',') if s.strip()]
    trials = args.trials or (4 if quick else 25)
    episodes = args.episodes or (300 if quick else task.episodes)
    steps = args.steps or task.steps
    eval_starts = args.eval_starts or (30 if quick else 100)
    iters = args.gplvm_iters or (100 if quick else 300)
    models = fit_models(task, learners, seed=args.seed, gplvm_iters=iters)
    kw = {'episodes': episodes, 'steps': steps, 'trials': trials, 'seed': args.seed,
          'eval_starts': eval_starts, 'tracking': args.tracking,
          'snapshots': 10 if getattr(args, 'figures', None) else 0}
    jobs = [(name, models[name], task, kw) for name in learners]
    n_jobs = max(1, min(int(getattr(args, 'jobs', 2) or 1), len(jobs)))
    if n_jobs > 1:
        ctx = multiprocessing.get_context('fork')
        with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx) as pool:
            done = dict(pool.map(_train_one, jobs))
    else:
        done = dict(map(_train_one, jobs))
    results = {}
    for name in learners:
        d = done[name]
        results[name] = {k: v for k, v in d.items()
                         if k not in ('weights', 'grid', 'paths_x', 'paths_z', 'snapshots',
                                      'episode_rewards')}
        results[name]['constraint_kept'] = (None if name == 'full'
                                            else constraint_kept(task, models[name]))
    out = {'experiment': task_name, 'quick': quick, 'trials': trials, 'episodes': episodes,
           'steps': steps, 'eval_starts': eval_starts, 'tracking': args.tracking,
           'settings': task.settings(), 'results': results}
    if task_name == 'bimanual_hands' and {'gplvm', 'full'} <= set(learners):
        cross, conv = _episode_marks({k: results[k]['reward_curve'] for k in results},
                                     results['gplvm']['block'])
        out['crossover_episode'] = cross
        out['converged_episode'] = conv
    if getattr(args, 'figures', None):
        from latent_control.rl import plots
        out['figures'] = plots.make_figures(task, models, done, args.figures)
    out['seconds'] = round(time.perf_counter() - t0, 3)
    return out
