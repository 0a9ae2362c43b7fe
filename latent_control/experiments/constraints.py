"""
Thesis Table 5.3: how many postures generated from the latent space keep the constraint.

Set-up (thesis 5.5.2-5.5.3, Table 5.3): for each of ``trials`` demonstration sets
(``make_demonstrations(task, seed=trial)``: 123 ``bimanual_arms`` postures with
the hands 0.1 m apart, or 100 ``lwr_plane`` postures with the flange on a plane)
a 2-D GPLVM and a 2-D PCA model are learnt on the joint angles; ``n_samples``
latent points are drawn uniformly over the bounding box of the training latent
points, decoded (predictive mean) and counted as keeping the constraint when
``constraint_error(task, q)`` is within the tolerance (5 mm for the hands'
offset, 3 mm for the plane). Reported: mean and s.d. over trials of the
percentage kept (thesis: bimanual joint space GPLVM 61.0 +- 6.2 % vs PCA
4.9 +- 0.8 %; KUKA plane 68.2 +- 9.0 % vs 0.9 +- 0.4 %).

Also (Table 5.3 top) the reconstruction RMSE x 100 (joint units, rad) of 1000
fresh constraint-keeping postures (``make_demonstrations(task, seed=10**6,
n=1000)``): encode (GPLVM: the ``ml`` and the ``gp`` encoders, keys
``gplvm[ml]``, ``gplvm[gp]``; PCA: projection, ``pca[linear]``), decode,
compare (thesis: JS PCA 3.25, GPLVM 0.80; KUKA PCA 5.74, GPLVM 0.14), with the
median per-posture RMSE next to it (a few test postures lie outside the
demonstrated region and dominate the mean).

GPLVM settings: ch. 5 used the SE + white kernel with PCA initialisation; the
model here is ``GPLVM(2, init='pca')`` with its defaults (SE + bias + white,
N(0, I) latent prior, 500 L-BFGS-B iterations). ``--variants`` adds the same
model without the latent prior (``gplvm_no_prior``), which shapes the latent
layout and so the fraction of the bounding box that decodes well.

Subcommand: ``latent-control-experiment constraint-fraction [--quick] [--tasks T,..]
[--trials N] [--seed S] [--json PATH] [--figures DIR]``.
"""

import time

from latent_control.experiments.task_runs import (add_standard_options, parse_tasks,
                                                  seed_and_quick, task_report)
import numpy as np

TOLERANCES = {'bimanual_arms': 0.005, 'lwr_plane': 0.003}
THESIS = {
    'bimanual_arms': {'gplvm': (61.03, 6.16), 'pca': (4.92, 0.81),
                      'rmse_x100': {'pca': 3.25, 'gplvm': 0.80}},
    'lwr_plane': {'gplvm': (68.16, 9.01), 'pca': (0.94, 0.42),
                  'rmse_x100': {'pca': 5.74, 'gplvm': 0.14}},
}
MODELS = {'gplvm': {}}
VARIANTS = {'gplvm_no_prior': {'latent_prior': False}}
#: Encoders used for the reconstruction RMSE (the thesis does not say which).
RMSE_ENCODERS = ('ml', 'gp')


def constraint_fraction(model, task, rng, *, n_samples=1000, tolerance=None):
    """
    Fraction of uniformly sampled latent points whose decoded posture keeps the constraint.

    Parameters
    ----------
    model : GPLVM or PCAModel
        Fitted model with ``latent_`` and ``decode``.
    task : str
        ``bimanual_arms`` or ``lwr_plane`` (any task of
        :func:`latent_control.demonstrations.constraint_error`).
    rng : numpy.random.Generator
        Random source.
    n_samples : int
        Number of latent samples.
    tolerance : float, optional
        Metres; default ``TOLERANCES[task]``.

    Returns
    -------
    fraction : float
        In [0, 1].
    samples : ndarray (n_samples, Q)
    ok : ndarray of bool (n_samples,)

    """
    from latent_control.demonstrations import constraint_error
    tol = TOLERANCES[task] if tolerance is None else float(tolerance)
    Z = model.latent_
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    samples = rng.uniform(lo, hi, size=(int(n_samples), Z.shape[1]))
    q, _ = model.decode(samples)
    ok = constraint_error(task, q) <= tol
    return float(np.mean(ok)), samples, ok


def reconstruction_rmse(model, Y_test, method='ml'):
    """
    RMSE (units of Y) of encoding then decoding test postures, and the median per posture.

    Parameters
    ----------
    model : GPLVM or PCAModel
        Fitted model.
    Y_test : ndarray (M, D)
        Test postures in the units of the training data.
    method : str
        Encoder of the GPLVM (ignored by PCA).

    Returns
    -------
    rmse : float
        Over all postures and joints.
    median : float
        Median over postures of the per-posture RMSE (robust to the few test
        postures outside the demonstrated region).

    """
    Z = model.encode(Y_test, method=method)
    Y_hat, _ = model.decode(Z)
    err = (Y_hat - Y_test) ** 2
    return float(np.sqrt(np.mean(err))), float(np.median(np.sqrt(np.mean(err, axis=1))))


def run_task(task, *, trials=20, seed=0, n_samples=1000, max_iter=500, n_test=1000,
             models=None, keep_examples=False):
    """
    Run the Table 5.3 evaluation on one task.

    Parameters
    ----------
    task : str
        ``bimanual_arms`` or ``lwr_plane``.
    trials : int
        Demonstration sets ``make_demonstrations(task, seed=seed + trial)``.
    seed : int
        Seed of the data sets and of every random choice in the run.
    n_samples : int
        Latent samples per trial.
    max_iter : int
        GPLVM iterations.
    n_test : int
        Fresh postures for the reconstruction RMSE (0 skips it).
    models : dict, optional
        Name -> GPLVM keyword settings (default ``MODELS``).
    keep_examples : bool
        Keep the first trial's models and samples (for figures) under ``'_examples'``.

    Returns
    -------
    dict
        Percentages per trial, mean and s.d. per model, RMSE x 100, thesis values.

    """
    from latent_control.demonstrations import make_demonstrations
    from latent_control.gplvm import GPLVM
    from latent_control.pca import PCAModel
    models = MODELS if models is None else models
    names = ['pca'] + list(models)
    percent = {name: [] for name in names}
    rmse = {}
    seconds = {name: 0.0 for name in names}
    Y_test = None
    if n_test:
        Y_test = make_demonstrations(task, seed=10 ** 6, n=int(n_test)).Y
    examples = {}
    for trial in range(int(trials)):
        demo = make_demonstrations(task, seed=seed + trial)
        for name in names:
            start = time.perf_counter()
            if name == 'pca':
                model = PCAModel(2).fit(demo.Y)
            else:
                model = GPLVM(2, init='pca', seed=seed + trial, **models[name])
                model.fit(demo.Y, max_iter=max_iter)
            rng = np.random.default_rng([seed, trial, 53])
            frac, samples, ok = constraint_fraction(model, task, rng, n_samples=n_samples)
            percent[name].append(100.0 * frac)
            if Y_test is not None:
                for method in (('linear',) if name == 'pca' else RMSE_ENCODERS):
                    value, median = reconstruction_rmse(model, Y_test, method=method)
                    rmse.setdefault((name, method), []).append((100.0 * value, 100.0 * median))
            seconds[name] += time.perf_counter() - start
            if keep_examples and trial == 0:
                examples[name] = {'model': model, 'samples': samples, 'ok': ok,
                                  'Y': demo.Y}
    result = {'task': task, 'tolerance_m': TOLERANCES[task], 'trials': int(trials),
              'n_samples': int(n_samples), 'max_iter': int(max_iter), 'thesis': THESIS[task],
              'percent_kept': {}, 'rmse_x100': {}, 'per_trial': percent,
              'settings': {k: dict(v) for k, v in models.items()},
              'seconds': {k: round(v, 3) for k, v in seconds.items()}}
    for name in names:
        vals = np.array(percent[name])
        result['percent_kept'][name] = {'mean': float(vals.mean()), 'std': float(vals.std()),
                                        'min': float(vals.min()), 'max': float(vals.max())}
    for (name, method), values in rmse.items():
        r = np.array(values)
        result['rmse_x100'][f'{name}[{method}]'] = {
            'mean': float(r[:, 0].mean()), 'std': float(r[:, 0].std()),
            'median_posture': float(np.median(r[:, 1]))}
    if keep_examples:
        result['_examples'] = examples
    return result


def _figure(plt, res, examples):
    """Draw latent samples and first end effector, kept vs broken, per model; (figure, name)."""
    from latent_control.robots import make_robot
    task = res['task']
    robot = make_robot('lwr' if task.startswith('lwr') else task)
    fig, axes = plt.subplots(2, len(examples), figsize=(4.2 * len(examples), 8),
                             squeeze=False)
    for k, (name, ex) in enumerate(examples.items()):
        ok = ex['ok']
        ax = axes[0, k]
        ax.scatter(*ex['samples'][ok].T, s=3, c='tab:blue', label='kept')
        ax.scatter(*ex['samples'][~ok].T, s=3, c='tab:red', label='broken')
        ax.plot(*ex['model'].latent_.T, 'ko', ms=3, mfc='none', label='data')
        ax.set_title(f'{name}: latent space ({100 * ok.mean():.1f} % kept)')
        q, _ = ex['model'].decode(ex['samples'])
        ee = robot.end_effectors(q)[:, 0]
        ee_data = robot.end_effectors(ex['Y'])[:, 0]
        axis = (0, 1) if task == 'bimanual_arms' else (1, 2)
        ax = axes[1, k]
        ax.scatter(ee[ok][:, axis[0]], ee[ok][:, axis[1]], s=3, c='tab:blue')
        ax.scatter(ee[~ok][:, axis[0]], ee[~ok][:, axis[1]], s=3, c='tab:red')
        ax.plot(ee_data[:, axis[0]], ee_data[:, axis[1]], 'ko', ms=3, mfc='none')
        ax.set_title('end-effector (first) ' + ('x-y' if axis == (0, 1) else 'y-z'))
        ax.set_aspect('equal', adjustable='datalim')
    axes[0, 0].legend(fontsize=7)
    return fig, f'table5_3_{task}'


def run(args):
    """Run the constraint-fraction experiment; return the JSON dict."""
    seed, quick = seed_and_quick(args)
    tasks = parse_tasks(getattr(args, 'tasks', None), sorted(TOLERANCES))
    trials = getattr(args, 'trials', None) or (2 if quick else 20)
    opts = {'trials': int(trials), 'seed': seed,
            'n_samples': 300 if quick else 1000,
            'max_iter': 150 if quick else 500,
            'n_test': 100 if quick else 1000,
            'keep_examples': bool(getattr(args, 'figures', None))}
    if getattr(args, 'variants', False):
        opts['models'] = {**MODELS, **VARIANTS}
    results = [run_task(task, **opts) for task in tasks]
    return task_report('constraint-fraction', results, args, _figure)


def add_commands(subparsers):
    """Register the ``constraint-fraction`` subcommand."""
    p = subparsers.add_parser(
        'constraint-fraction',
        help='Table 5.3: fraction of random latent points whose decoded posture keeps '
             'the task constraint, GPLVM vs PCA')
    add_standard_options(p, quick_help='2 trials, small samples (seconds)')
    p.add_argument('--tasks', default=None,
                   help='comma-separated: bimanual_arms,lwr_plane (default both)')
    p.add_argument('--trials', type=int, default=None, help='default 20 (quick: 2)')
    p.add_argument('--variants', action='store_true',
                   help='also fit the GPLVM without the latent prior')
    p.set_defaults(func=run)
