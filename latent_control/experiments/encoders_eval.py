"""
Thesis Tables 5.1 / 5.2: accuracy and continuity of the out-of-sample encoders.

Procedure (thesis 5.3.2, Fig. 5.4): learn a 2-D GPLVM (PCA initialisation,
defaults) on a demonstration set; draw ``n_samples`` latent points near the
data (a training latent point plus Gaussian noise of ``spread`` times the latent
std per dimension); decode them (predictive mean); encode the decoded postures
with each encoder (``gp``, ``ml``, ``ll``, ``gp+ml``); compare with the samples.

Per point ``nMSE = mean_q (z_hat_q - z_q)^2 / mean_q var(Z_:,q)`` (the squared
latent error relative to the spread of the training latent points). Reported per
encoder: mean nMSE (Table 5.1), the fraction of points with nMSE > 0.001
(Table 5.2; thesis GPLVM on the planar arms: ml 0.000, lin 0.370, gp 0.168 and
DLR arm: ml 0.000, lin 0.978, gp 0.002), seconds per posture.

Continuity: ``n_lines`` straight lines in (normalised) data space between two
random training postures, sampled at ``line_points`` points, are encoded; the
largest latent step between neighbouring points, relative to the latent std,
is reported (``max_jump``), with the median step for scale. A continuous
encoder's largest step stays of the order of its median step (about
path length / line_points); a discontinuous one jumps by a sizeable fraction
of the latent spread.

Data sets: ``bimanual_arms`` (123 postures, the "planar arms" column) and
``lwr_plane`` (100 LWR postures on a plane; the thesis's fourth column was the
DLR "arm up" position set, ``lwr_position``, also accepted).

Subcommand: ``latent-control-experiment encoders [--quick] [--tasks T,..]
[--seed S] [--json PATH] [--figures DIR]``.
"""

import time

from latent_control.experiments.task_runs import (add_standard_options, parse_tasks,
                                                  seed_and_quick, task_report)
import numpy as np

ENCODERS = ('gp', 'ml', 'll', 'gp+ml')
TASKS = ('bimanual_arms', 'lwr_plane', 'lwr_position')
THESIS = {
    'bimanual_arms': {'nmse': {'ml': 0.000, 'll': 0.070, 'gp': 0.002},
                      'fraction_above': {'ml': 0.000, 'll': 0.370, 'gp': 0.168}},
    'lwr_position': {'nmse': {'ml': 0.000, 'll': 10.0, 'gp': 0.000},
                     'fraction_above': {'ml': 0.000, 'll': 0.978, 'gp': 0.002}},
}
THRESHOLD = 1e-3


def latent_nmse(Z_hat, Z_true, Z_train):
    """
    Per-point latent nMSE.

    Parameters
    ----------
    Z_hat, Z_true : ndarray (M, Q)
        Encoded and true latent points.
    Z_train : ndarray (N, Q)
        Training latent points (their mean per-dimension variance normalises).

    Returns
    -------
    ndarray (M,)

    """
    scale = max(float(np.mean(np.var(Z_train, axis=0))), 1e-300)
    return np.mean((np.asarray(Z_hat) - np.asarray(Z_true)) ** 2, axis=1) / scale


def near_data_samples(Z_train, n, rng, *, spread=0.2):
    """
    Latent samples near the data: training points plus N(0, (spread * std)^2) noise.

    Parameters
    ----------
    Z_train : ndarray (N, Q)
        Training latent points.
    n : int
        Number of samples.
    rng : numpy.random.Generator
        Random source.
    spread : float
        Noise std in units of the per-dimension latent std.

    Returns
    -------
    ndarray (n, Q)

    """
    idx = rng.integers(len(Z_train), size=int(n))
    noise = rng.standard_normal((int(n), Z_train.shape[1]))
    return Z_train[idx] + spread * Z_train.std(axis=0) * noise


def line_jumps(model, method, rng, *, n_lines=10, line_points=400):
    """
    Largest latent step of an encoder along straight lines between training postures.

    Parameters
    ----------
    model : GPLVM
        Fitted model (``_Yn`` training postures are used through ``encode``).
    method : str
        Encoder.
    rng : numpy.random.Generator
        Random source.
    n_lines : int
        Number of lines.
    line_points : int
        Points per line.

    Returns
    -------
    dict
        ``max_jump`` (largest step / latent std over all lines), ``median_step``
        (median step / latent std), ``max_over_median``.

    """
    Y = model.mean_ + model.scale_ * model._Yn      # training postures in data units
    std = float(np.sqrt(np.mean(np.var(model.latent_, axis=0))))
    t = np.linspace(0.0, 1.0, int(line_points))[:, None]
    steps = []
    for _ in range(int(n_lines)):
        a, b = rng.choice(len(Y), size=2, replace=False)
        path = (1.0 - t) * Y[a] + t * Y[b]
        Z = model.encode(path, method=method)
        steps.append(np.linalg.norm(np.diff(Z, axis=0), axis=1) / std)
    steps = np.concatenate(steps)
    med = float(np.median(steps))
    return {'max_jump': float(steps.max()), 'median_step': med,
            'max_over_median': float(steps.max() / med) if med > 0 else float('inf')}


def run_task(task, *, seed=0, n_samples=500, max_iter=500, spread=0.2, n_lines=10,
             line_points=400, encoders=ENCODERS, keep_examples=False):
    """
    Evaluate every encoder on one task.

    Parameters
    ----------
    task : str
        Demonstration task (one of ``TASKS``).
    seed : int
        Demonstration set, GPLVM and sampling seed.
    n_samples : int
        Number of latent samples.
    max_iter : int
        GPLVM iterations.
    spread : float
        See :func:`near_data_samples`.
    n_lines, line_points : int
        See :func:`line_jumps`.
    encoders : sequence of str
        Encoders to evaluate.
    keep_examples : bool
        Keep arrays for figures under ``'_examples'``.

    Returns
    -------
    dict

    """
    from latent_control.demonstrations import make_demonstrations
    from latent_control.gplvm import GPLVM
    demo = make_demonstrations(task, seed=seed)
    start = time.perf_counter()
    model = GPLVM(2, init='pca', seed=seed).fit(demo.Y, max_iter=max_iter)
    fit_seconds = time.perf_counter() - start
    rng = np.random.default_rng([seed, 51])
    Zs = near_data_samples(model.latent_, n_samples, rng, spread=spread)
    Y, _ = model.decode(Zs)
    result = {'task': task, 'N': int(demo.Y.shape[0]), 'D': int(demo.Y.shape[1]),
              'n_samples': int(n_samples), 'spread': spread, 'threshold': THRESHOLD,
              'fit_seconds': round(fit_seconds, 3), 'encoders': {}}
    if task in THESIS:
        result['thesis'] = THESIS[task]
    examples = {'samples': Zs, 'latent': model.latent_}
    for method in encoders:
        model.encoder(method)                    # build (and train) outside the timing
        start = time.perf_counter()
        Ze = model.encode(Y, method=method)
        seconds = time.perf_counter() - start
        err = latent_nmse(Ze, Zs, model.latent_)
        jumps = line_jumps(model, method, np.random.default_rng([seed, 52]),
                           n_lines=n_lines, line_points=line_points)
        result['encoders'][method] = {
            'nmse_mean': float(np.mean(err)), 'nmse_median': float(np.median(err)),
            'fraction_above': float(np.mean(err > THRESHOLD)),
            'ms_per_posture': 1e3 * seconds / len(Y), **jumps}
        examples[method] = Ze
    fractions = {m: r['fraction_above'] for m, r in result['encoders'].items()}
    result['smallest_fraction'] = min(fractions, key=fractions.get)
    jumps = {m: r['max_jump'] for m, r in result['encoders'].items()}
    result['smallest_max_jump'] = min(jumps, key=jumps.get)
    if keep_examples:
        result['_examples'] = examples
    return result


def _figure(plt, res, ex):
    """Draw encoded vs sampled latent points, coloured by nMSE, per encoder; (figure, name)."""
    methods = [m for m in ENCODERS if m in ex]
    fig, axes = plt.subplots(1, len(methods), figsize=(4 * len(methods), 4),
                             squeeze=False)
    err_all = {m: latent_nmse(ex[m], ex['samples'], ex['latent']) for m in methods}
    for ax, m in zip(axes[0], methods):
        err = err_all[m]
        colours = np.where(err <= 1e-4, 'tab:blue',
                           np.where(err <= THRESHOLD, 'tab:orange', 'tab:red'))
        ax.scatter(*ex['samples'].T, s=6, facecolors='none', edgecolors='0.6')
        ax.scatter(*ex[m].T, s=4, c=colours)
        ax.set_title(f'[{m}] {100 * np.mean(err > THRESHOLD):.1f} % > 1e-3')
        lo = ex['samples'].min(axis=0)
        hi = ex['samples'].max(axis=0)
        pad = 0.2 * (hi - lo)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    return fig, f"fig5_5_encoders_{res['task']}"


def run(args):
    """Run the encoder evaluation; return the JSON dict."""
    seed, quick = seed_and_quick(args)
    tasks = parse_tasks(getattr(args, 'tasks', None), TASKS)
    opts = {'seed': seed, 'n_samples': 100 if quick else 500,
            'max_iter': 150 if quick else 500, 'n_lines': 3 if quick else 10,
            'line_points': 150 if quick else 400,
            'keep_examples': bool(getattr(args, 'figures', None))}
    results = [run_task(task, **opts) for task in tasks]
    return task_report('encoders', results, args, _figure)


def add_commands(subparsers):
    """Register the ``encoders`` subcommand."""
    p = subparsers.add_parser(
        'encoders', help='Tables 5.1/5.2: nMSE and fraction of points with nMSE > 1e-3 of '
                         'the gp, ml, ll and gp+ml encoders, and their continuity')
    add_standard_options(p, quick_help='small sizes for tests (seconds)')
    p.add_argument('--tasks', default=None,
                   help='comma-separated among bimanual_arms,lwr_plane,lwr_position')
    p.set_defaults(func=run)
