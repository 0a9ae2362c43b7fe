"""
Thesis Table 3.1 / Fig. 3.9: GPLVM-MDS against PCA on synthetic GPLVM data.

Set-up (thesis 3.3.1, L617-621): one draw of N = 100 true latent points
``Z ~ N(0, I)`` in 2-D; for every lengthscale ``l`` the SE covariance ``K`` of Z
(variance 1, plus the true noise variance 1e-7 of 3.4.2 on the diagonal); every
one of the D data columns is an independent draw ``y_:,d ~ N(0, K)``; 12 data
sets per (l, D). Both initialisations see the raw data (the thesis did not
normalise its synthetic data, 3.5.2). GPLVM-MDS uses the true ``l`` and R random
Stress starts; the error is the Procrustes nSSE against the true Z
(:mod:`latent_control.procrustes`).

Sub-result "better optima" (issue 3): on N = 100, D = 65, l = 1.41 data the
GPLVM is fitted from the PCA, GPLVM-MDS and Isomap initialisations and from the
true latent points (SE + bias + white kernel started at l = 1, variance 1,
bias 0.135, noise 0.01, all optimised; latent N(0, I) prior; no normalisation),
and the data log-likelihood (eq. 3.8, no priors) and Procrustes error are
reported before and after fitting, for the plain joint fit and for a two-stage
fit (latent points first with the hyperparameters fixed, as thesis 3.4.2), and
for ``best`` (per data set the initialisation with the highest likelihood).

Subcommand: ``latent-control-experiment table31 [--quick] [--all] [--seed S]
[--json PATH] [--figures DIR]``.
"""

import time

from latent_control.experiments.task_runs import add_standard_options, seed_and_quick
from latent_control.initialisations import initialise
from latent_control.procrustes import procrustes_error
import numpy as np

#: Thesis Table 3.1 (GPLVM-MDS mean Procrustes nSSE), rows by lengthscale.
THESIS_DIMS = (3, 5, 8, 14, 23, 39, 65, 108, 180, 300)
THESIS_TABLE31 = {
    10.0: (0.377, 0.129, 0.056, 0.036, 0.045, 0.036, 0.009, 0.005, 0.003, 0.002),
    1.97: (0.639, 0.461, 0.283, 0.171, 0.110, 0.048, 0.038, 0.020, 0.011, 0.007),
    1.41: (0.568, 0.596, 0.372, 0.252, 0.211, 0.216, 0.096, 0.080, 0.042, 0.030),
    1.15: (0.736, 0.640, 0.511, 0.339, 0.343, 0.238, 0.130, 0.138, 0.083, 0.088),
    1.0: (0.729, 0.695, 0.634, 0.457, 0.417, 0.318, 0.217, 0.184, 0.129, 0.130),
}
DEFAULT_LENGTHSCALES = (10.0, 1.41, 1.0)
DEFAULT_DIMS = (3, 14, 65, 300)


def synthetic_gplvm_data(Z, n_dims, lengthscale, rng, *, noise_variance=1e-7):
    """
    Draw data from the GPLVM: columns ``y_:,d ~ N(0, K + noise_variance I)``.

    Parameters
    ----------
    Z : ndarray, shape (N, Q)
        True latent points.
    n_dims : int
        D, number of independent output columns.
    lengthscale : float
        SE lengthscale l (variance 1).
    rng : numpy.random.Generator
        Random source.
    noise_variance : float
        White noise on the diagonal of K (thesis: 1e-7).

    Returns
    -------
    Y : ndarray, shape (N, D)
        Sampled with a symmetric square root of the covariance (eigh), which stays
        exact when K is numerically singular (large l) where Cholesky would fail.

    """
    Z = np.asarray(Z, dtype=float)
    d2 = np.sum((Z[:, None, :] - Z[None, :, :]) ** 2, axis=-1)
    K = np.exp(-d2 / (2.0 * lengthscale ** 2)) + noise_variance * np.eye(len(Z))
    evals, evecs = np.linalg.eigh(K)
    root = evecs * np.sqrt(np.maximum(evals, 0.0))
    return root @ rng.standard_normal((len(Z), int(n_dims)))


def reconstruction_errors(*, lengthscales=DEFAULT_LENGTHSCALES, dims=DEFAULT_DIMS,
                          repetitions=12, n_points=100, n_starts=20, seed=0):
    """
    Procrustes errors of GPLVM-MDS and PCA against the true latent points.

    Parameters
    ----------
    lengthscales : sequence of float
        SE lengthscales l of the data sets.
    dims : sequence of int
        Output dimensionalities D.
    repetitions : int
        Data sets per (l, D), all from one draw of Z.
    n_points : int
        N.
    n_starts : int
        R, Stress starts per GPLVM-MDS run.
    seed : int
        Seed of the data sets and of every random choice in the run.

    Returns
    -------
    dict
        ``rows``: one entry per (l, D) with mean and std of both errors and the
        mean fraction of missing distances; ``mds`` / ``pca``: {l: [mean per D]}.

    """
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((n_points, 2))
    rows = []
    table = {'mds': {}, 'pca': {}}
    for ell in lengthscales:
        table['mds'][str(ell)] = []
        table['pca'][str(ell)] = []
        for dim in dims:
            err_mds, err_pca, missing = [], [], []
            for rep in range(repetitions):
                data_rng = np.random.default_rng([seed, int(dim), rep, int(1000 * ell)])
                Y = synthetic_gplvm_data(Z, dim, ell, data_rng)
                Zm, info = initialise('mds', Y, 2, rng=data_rng, lengthscale=ell,
                                      n_starts=n_starts, return_info=True)
                err_mds.append(procrustes_error(Z, Zm))
                err_pca.append(procrustes_error(Z, initialise('pca', Y, 2)))
                missing.append(info['missing_fraction'])
            row = {
                'lengthscale': ell, 'D': int(dim),
                'mds_mean': float(np.mean(err_mds)), 'mds_std': float(np.std(err_mds)),
                'pca_mean': float(np.mean(err_pca)), 'pca_std': float(np.std(err_pca)),
                'missing_fraction': float(np.mean(missing)),
                'mds_below_pca': float(np.mean(np.array(err_mds) < np.array(err_pca))),
            }
            thesis = THESIS_TABLE31.get(ell)
            if thesis is not None and dim in THESIS_DIMS:
                row['thesis_mds'] = thesis[THESIS_DIMS.index(dim)]
            rows.append(row)
            table['mds'][str(ell)].append(row['mds_mean'])
            table['pca'][str(ell)].append(row['pca_mean'])
    return {'rows': rows, 'lengthscales': list(lengthscales), 'dims': [int(d) for d in dims],
            'repetitions': int(repetitions), 'n_starts': int(n_starts), **table}


def _fit(Y, init, seed, max_iter, protocol, warmup, normalise):
    """Fit a GPLVM from an (N, Q) start with one of the protocols (``normalise`` as given)."""
    from latent_control.gplvm import GPLVM
    if protocol == 'two-stage' and max_iter > warmup:
        first = GPLVM(2, init=init, seed=seed, normalise=normalise, fixed=True)
        first.fit(Y, max_iter=warmup)
        init, max_iter = first.latent_, max_iter - warmup
    return GPLVM(2, init=init, seed=seed, normalise=normalise).fit(Y, max_iter=max_iter)


def better_optima(*, seeds=(0, 1, 2), max_iter=8000, n_points=100, n_dims=65,
                  lengthscale=1.41, inits=('pca', 'mds', 'isomap', 'true'),
                  protocols=('joint', 'two-stage'), warmup=300, ratio_tol=0.02,
                  procrustes_tol=0.02, normalise=False):
    """
    Fit the GPLVM from several initialisations on synthetic data (issue 3).

    Protocols: ``'joint'`` optimises latent points and hyperparameters together
    for ``max_iter`` iterations from the start (the GPLVM's ``fit``);
    ``'two-stage'`` first optimises the latent points alone for ``warmup``
    iterations with the hyperparameters fixed at their initial values (as thesis
    3.4.2 did), then everything for the rest of the budget. ``'best'`` in the
    summary is, per data set, the fit with the highest likelihood among the
    non-true initialisations (what ``GPLVM(init='best')`` does).

    The default budget is 8,000 iterations because these fits converge slowly
    (the noise variance heads for 1e-7, K's condition number up): at 2,000 even
    the true start has not levelled off and starts that end at the true-start
    likelihood by 8,000 were still 2-4 % below it (e.g. MDS on the first draw,
    normalised: 0.974 at 2,000, 1.002 at 6,000).

    Parameters
    ----------
    seeds : sequence of int
        One data set (and one draw of Z) per seed.
    max_iter : int
        L-BFGS-B iterations per fit (both stages together).
    n_points, n_dims : int
        N and D of the data.
    lengthscale : float
        True SE lengthscale.
    inits : sequence of str
        Initialisations; ``'true'`` starts at the true latent points.
    protocols : sequence of str
        Among ``'joint'``, ``'two-stage'``.
    warmup : int
        Fixed-hyperparameter iterations of the two-stage protocol.
    ratio_tol, procrustes_tol : float
        A fit *reaches the optimum* when its log-likelihood is within
        ``ratio_tol`` (relative) of the true start's and its Procrustes error is
        below ``procrustes_tol`` (the issue's 2 % and 0.02).
    normalise : bool
        False (default): the raw draws, as the thesis's synthetic experiments;
        True: the GPLVM's default centring and scaling (the MDS start is then
        decentred, :func:`latent_control.initialisations.mds`).

    Returns
    -------
    dict
        ``runs``: per seed, protocol and init, the data log-likelihood (eq. 3.8,
        no priors) and Procrustes error before and after fitting, the ratio of
        the final log-likelihood to the true start's (same protocol), fitted
        lengthscale, seconds; ``summary[protocol][init]``: worst ratio, worst
        Procrustes error, number of data sets on which the optimum was reached.

    """
    from latent_control.gplvm import GPLVM
    for protocol in protocols:
        if protocol not in ('joint', 'two-stage'):
            raise ValueError(f"protocols must be among 'joint', 'two-stage', got {protocol!r}")
    runs = []
    for seed in seeds:
        rng = np.random.default_rng([seed, 65])
        Z = rng.standard_normal((n_points, 2))
        Y = synthetic_gplvm_data(Z, n_dims, lengthscale, rng)
        starts = {}
        for name in inits:
            start = time.perf_counter()
            before = GPLVM(2, init=Z if name == 'true' else name, seed=seed,
                           normalise=normalise).fit(Y, max_iter=0)
            starts[name] = (before, time.perf_counter() - start)
        for protocol in protocols:
            results = {}
            for name in inits:
                before, init_seconds = starts[name]
                start = time.perf_counter()
                model = _fit(Y, before.latent_, seed, max_iter, protocol, warmup, normalise)
                results[name] = {
                    'seed': int(seed), 'protocol': protocol, 'init': name,
                    'loglik_before': before.log_likelihood(include_priors=False),
                    'procrustes_before': procrustes_error(Z, before.latent_),
                    'loglik': model.log_likelihood(include_priors=False),
                    'procrustes': procrustes_error(Z, model.latent_),
                    'lengthscale': float(model.kernel_.lengthscale),
                    'iterations': int(model.n_iter_),
                    'init_seconds': round(init_seconds, 3),
                    'seconds': round(time.perf_counter() - start, 3),
                }
            candidates = [n for n in results if n != 'true']
            if candidates:
                best = max(candidates, key=lambda n: results[n]['loglik'])
                results['best'] = dict(results[best], init='best', chosen=best)
            ref = results['true']['loglik'] if 'true' in results else None
            for res in results.values():
                res['ratio_to_true'] = res['loglik'] / ref if ref else None
                res['reached'] = bool(ref and res['loglik'] >= (1.0 - ratio_tol) * ref
                                      and res['procrustes'] < procrustes_tol)
            runs.extend(results.values())
    summary = {}
    for protocol in protocols:
        summary[protocol] = {}
        for name in list(inits) + (['best'] if any(n != 'true' for n in inits) else []):
            mine = [r for r in runs if r['init'] == name and r['protocol'] == protocol]
            ratios = [r['ratio_to_true'] for r in mine if r['ratio_to_true'] is not None]
            summary[protocol][name] = {
                'loglik_mean': float(np.mean([r['loglik'] for r in mine])),
                'loglik_before_mean': float(np.mean([r['loglik_before'] for r in mine])),
                'min_ratio_to_true': float(min(ratios)) if ratios else None,
                'max_procrustes': float(max(r['procrustes'] for r in mine)),
                'median_procrustes': float(np.median([r['procrustes'] for r in mine])),
                'max_procrustes_before': float(max(r['procrustes_before'] for r in mine)),
                'reached': int(sum(r['reached'] for r in mine)), 'data_sets': len(mine),
            }
    return {'runs': runs, 'summary': summary, 'max_iter': int(max_iter),
            'warmup': int(warmup), 'N': int(n_points), 'D': int(n_dims),
            'lengthscale': lengthscale, 'ratio_tol': ratio_tol, 'normalise': bool(normalise),
            'procrustes_tol': procrustes_tol}


def _figures(result, directory):
    from latent_control.experiments.figures import maybe_pyplot, save_figure
    plt = maybe_pyplot()
    if plt is None:
        return []
    table = result['table31']
    dims = table['dims']
    ells = sorted(table['lengthscales'])
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, ell in enumerate(ells):
        shade = 0.35 + 0.65 * i / max(len(ells) - 1, 1)
        ax.plot(dims, table['mds'][str(ell)], 'o-', color=(0.1, 0.6 * shade, 0.1, shade),
                label=f'GPLVM-MDS l={ell:g}')
        ax.plot(dims, table['pca'][str(ell)], 's--', color=(0.55 * shade, 0.3 * shade, 0.1,
                                                            shade),
                label=f'pPCA l={ell:g}')
    ax.set_xscale('log')
    ax.set_xlabel('number of output dimensions D')
    ax.set_ylabel('Procrustes nSSE to true latent points')
    ax.set_title('Fig. 3.9: mean reconstruction error')
    ax.legend(fontsize=7)
    paths = [save_figure(fig, directory, 'fig3_9_procrustes')]
    optima = result.get('better_optima')
    if optima:
        protocols = list(optima['summary'])
        names = list(optima['summary'][protocols[0]])
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for p, protocol in enumerate(protocols):
            for k, name in enumerate(names):
                vals = [r['ratio_to_true'] for r in optima['runs']
                        if r['init'] == name and r['protocol'] == protocol]
                ax.plot(np.full(len(vals), k + 0.15 * (2 * p - 1)), vals, 'o',
                        color=f'C{p}', label=protocol if k == 0 else None)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names)
        ax.set_ylabel('log-likelihood / true start')
        ax.set_title(f"N={optima['N']}, D={optima['D']}, l={optima['lengthscale']}")
        ax.legend(fontsize=8)
        paths.append(save_figure(fig, directory, 'better_optima'))
    return paths


def run(args):
    """Run the Table 3.1 reproduction and the better-optima fits; return the JSON dict."""
    seed, quick = seed_and_quick(args)
    if quick:
        grid = {'lengthscales': (1.41,), 'dims': (3, 65), 'repetitions': 2, 'n_starts': 5}
        optima = {'seeds': (seed,), 'max_iter': 150, 'warmup': 50}
    else:
        if getattr(args, 'all', False):
            grid = {'lengthscales': tuple(THESIS_TABLE31), 'dims': THESIS_DIMS}
        else:
            grid = {'lengthscales': DEFAULT_LENGTHSCALES, 'dims': DEFAULT_DIMS}
        grid.update(repetitions=12, n_starts=int(getattr(args, 'starts', None) or 20))
        n_sets = int(getattr(args, 'data_sets', None) or 6)
        optima = {'seeds': tuple(seed + s for s in range(n_sets)),
                  'max_iter': int(getattr(args, 'max_iter', None) or 8000),
                  'normalise': bool(getattr(args, 'normalise', False))}
    start = time.perf_counter()
    table = reconstruction_errors(seed=seed, **grid)
    table['seconds'] = round(time.perf_counter() - start, 3)
    result = {'experiment': 'table31', 'quick': quick, 'seed': seed, 'table31': table}
    if not getattr(args, 'no_optima', False):
        start = time.perf_counter()
        result['better_optima'] = better_optima(**optima)
        result['better_optima']['seconds'] = round(time.perf_counter() - start, 3)
    if getattr(args, 'figures', None):
        result['figures'] = _figures(result, args.figures)
    return result


def add_commands(subparsers):
    """Register the ``table31`` subcommand."""
    p = subparsers.add_parser(
        'table31', help='Table 3.1 / Fig. 3.9: GPLVM-MDS vs PCA Procrustes errors on '
                        'synthetic data, and GPLVM fits from each initialisation')
    add_standard_options(p, quick_help='small grid for tests (seconds)')
    p.add_argument('--all', action='store_true',
                   help="the thesis's full grid: 5 lengthscales x 10 dimensionalities")
    p.add_argument('--starts', type=int, default=None, help='Stress starts R (default 20)')
    p.add_argument('--max-iter', dest='max_iter', type=int, default=None,
                   help='GPLVM iterations of the better-optima fits (default 8000)')
    p.add_argument('--normalise', action='store_true',
                   help='better-optima fits on centred and scaled data (the GPLVM default) '
                        'instead of the raw draws')
    p.add_argument('--data-sets', dest='data_sets', type=int, default=None,
                   help='synthetic data sets of the better-optima fits (default 6)')
    p.add_argument('--no-optima', dest='no_optima', action='store_true',
                   help='skip the GPLVM fits')
    p.set_defaults(func=run)
