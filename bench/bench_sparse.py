"""
Benchmark latent_control.sparse_gplvm.SparseGPLVM: scale, accuracy and GPy 1.15.

Every measurement runs in its own subprocess (this script with ``--worker``) so its
peak resident set size (``resource.getrusage(RUSAGE_SELF).ru_maxrss``, which
includes the Python interpreter, numpy and scipy: about 60-100 MB) is its own.
Everything is single-threaded (``OMP_NUM_THREADS=1``).

Sections:

1. ``gpy``: against GPy's ``SparseGPLVM`` (RBF + Bias kernel, Gaussian noise) on
   synthetic data (D = 20, 2-D latent) at N = 300, 1,000, 3,000 with 50 inducing
   points: the same normalised data, initial latent points (PCA), inducing inputs
   (k-means) and hyperparameters, no latent prior, K_uu jitter 1e-8 (GPy's VarDTC
   value), and 200 objective evaluations (GPy ``optimize('lbfgsb', max_iters=200)``
   is L-BFGS-B with ``maxiter = maxfun = 200``). Ours is run with GPy's optimiser
   settings (softplus transform, ``maxcor`` 10, ``ftol`` 1e7 eps, ``gtol`` 1e-5)
   and without the warm-up phase (``warmup=0``) so both follow the same path and
   the bounds are comparable. Reported: bound at
   the start (must agree to 1e-6), wall time of ``m.optimize()`` (GPy) and of the
   whole ``fit()`` (ours), final bounds, peak RSS, ratio GPy / ours.
2. ``large``: 12,000 postures of a 19-joint recording (two minutes at 100 Hz) fitted
   with 100 inducing points, ``init='pca'``, 500 iterations: time, peak RSS, bound
   per point, reconstruction RMSE. The project's robots have 4 and 7 joints, so
   the recording is synthetic: a smooth 2-D latent path (six demonstrations of
   20 s) mapped to 19 joint angles by a random smooth map (random Fourier features
   of an SE kernel, lengthscale 1) plus 0.005 rad noise.
3. ``scaling``: time per objective evaluation and peak RSS against N (1,000 ...
   50,000; M = 100, D = 19) for a fixed 30-evaluation fit; the log-log slope of
   time against N (1 = linear).
4. ``accuracy``: N ~ 1,000, sparse (M = 100) against the full GPLVM on synthetic
   GPLVM data (SE lengthscale 1.41, D = 20, noise 0.01; 1,000 training + 200
   held-out points of one draw), the ``lwr_alpha`` sequences (36 x 28 = 1,008
   postures, D = 7) with the thesis's 0.01 x joint-std noise (Fig. 2.6; held out:
   200 postures with a fresh noise draw) and without noise, and the ``lwr_position``
   sequences (36 start positions x 28, the same noise). Both models start from
   the same PCA point and hyperparameters. Protocols: ``equal_iterations`` (500
   each), ``defaults`` (each model's own ``fit(Y)``: 500 for the GPLVM,
   ``default_max_iter(N)`` for the sparse model) and, with ``--long-iters K``, K
   each. Per model: per-point log-likelihood (data term; the bound for the sparse
   model) and with priors, reconstruction RMSE of the training postures, to the
   noise-free postures and held out (``ml`` encode, decode, against the noise-free
   held-out postures; mean and median), CPU seconds; per protocol the signed
   differences and pass/FAIL against the issue's 2 % (sparse at most 2 % worse).
   Also the bound at the full model's latent points and hyperparameters.
   ``--seeds 0,1`` repeats the noisy sets with other data draws / initialisations.
5. ``constraint``: Table 5.3 fractions of 1,000 uniform latent samples whose decoded
   posture keeps the constraint (``lwr_plane`` 3 mm, N = 100; ``bimanual_arms``
   5 mm, N = 123), 5 demonstration samples, full vs sparse (M = 100 and 50) under
   the same protocols, and the sparse predictor at the full model's latent points
   and hyperparameters (``fixed``: the approximation alone); pass/FAIL against
   5 points. Also ``lwr_plane`` with N = 1,000 postures and M = 100 (3 samples).

Full-model fits of sections 4 and 5 are cached in ``out/bench/cache`` (keyed by
data, settings and the source of the modules they depend on;
``LC_BENCH_NO_CACHE=1`` refits).

``--json PATH`` writes every figure; ``--quick`` runs small sizes; ``--sections``
selects sections. GPy is a benchmark-only dependency (``pip install GPy==1.15.0``);
without it section 1 is skipped.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import warnings

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import numpy as np  # noqa: E402

KERNEL0 = {'variance': 1.0, 'lengthscale': 1.0, 'bias': 0.135, 'noise': 0.01}
GPY_SETTINGS = {'optimizer_options': {'gtol': 1e-5, 'maxcor': 10},
                'tol': 1e7 * np.finfo(float).eps, 'hyper_transform': 'softplus',
                'min_noise': 1e-12}
SECTIONS = ('gpy', 'large', 'scaling', 'accuracy', 'constraint')


# ---------------------------------------------------------------------- data
def synthetic(N, D=20, seed=0):
    """Return normalised data (N, D) from a noisy random smooth map of a 2-D latent set."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 2.0 * np.pi, N)
    Z = np.c_[np.cos(t), np.sin(2.0 * t)] + 0.3 * rng.standard_normal((N, 2))
    Y = np.sin(Z @ rng.standard_normal((2, D))) + 0.1 * rng.standard_normal((N, D))
    return (Y - Y.mean(0)) / Y.std(0)


def gplvm_samples(N=1000, D=20, lengthscale=1.41, noise=0.01, seed=0):
    """Return a GPLVM draw (thesis 3.3.1) Y = F + noise and its noise-free F, (N, D) each."""
    from latent_control.kernels import kernel_matrix, KernelParams
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((N, 2))
    K = kernel_matrix(Z, KernelParams(1.0, lengthscale, 1e-6, 1e-6))
    F = np.linalg.cholesky(K) @ rng.standard_normal((N, D))
    return F + noise * rng.standard_normal((N, D)), F


def recording(N=12000, D=19, rate=100.0, n_demos=6, seed=0):
    """
    Return a synthetic 19-joint kinaesthetic recording and its demonstration ids.

    A 2-D latent path, one smooth closed curve per demonstration with its own phase
    and amplitude, mapped to D joint angles (rad) by random Fourier features of an
    SE kernel (lengthscale 1, 200 features), plus 0.005 rad Gaussian noise.

    Returns
    -------
    Y : array (N, D)
        Joint angles (rad).
    sequences : array (N,) int

    """
    rng = np.random.default_rng(seed)
    t = np.arange(N) / rate
    seq = np.minimum((t / (t[-1] + 1.0 / rate) * n_demos).astype(int), n_demos - 1)
    phase = rng.uniform(0, 2 * np.pi, n_demos)[seq]
    amp = rng.uniform(0.8, 1.3, n_demos)[seq]
    w = 2 * np.pi / 20.0
    Z = np.c_[amp * np.sin(w * t + phase), 0.8 * amp * np.sin(2 * w * t + 0.5 * phase)]
    R = 200
    Wf = rng.standard_normal((2, R))
    bf = rng.uniform(0, 2 * np.pi, R)
    A = rng.standard_normal((R, D)) * np.sqrt(2.0 / R)
    Y = np.cos(Z @ Wf + bf) @ A * rng.uniform(0.2, 0.8, D) + rng.uniform(-1, 1, D)
    return Y + 0.005 * rng.standard_normal((N, D)), seq


def start(Yn, M, seed=0):
    """Return the shared start: PCA latent points and k-means inducing inputs."""
    from latent_control.initialisations import initialise
    from latent_control.sparse_gplvm import kmeans_inducing
    Z0 = initialise('pca', Yn, 2)
    return Z0, kmeans_inducing(Z0, M, rng=seed)


def peak_rss_mb():
    """Return this process's peak resident set size in MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rmse(a, b):
    """Root mean squared error over all elements."""
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


# ---------------------------------------------------------------------- workers
def work_gpy(N, M, D, n_eval, seed):
    """Fit GPy's SparseGPLVM from the shared start; time m.optimize()."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        import GPy
    Yn = synthetic(N, D, seed)
    Z0, U0 = start(Yn, M, seed)
    k = GPy.kern.RBF(2, variance=KERNEL0['variance'], lengthscale=KERNEL0['lengthscale']) \
        + GPy.kern.Bias(2, variance=KERNEL0['bias'])
    m = GPy.models.SparseGPLVM(Yn, 2, X=Z0.copy(), kernel=k, num_inducing=M)
    m.Z[:] = U0
    m.likelihood.variance = KERNEL0['noise']
    initial = float(np.ravel(m.log_likelihood())[0])
    t0 = time.perf_counter()
    m.optimize('lbfgsb', max_iters=n_eval)
    seconds = time.perf_counter() - t0
    run = m.optimization_runs[-1]
    return {'seconds': seconds, 'initial_bound': initial,
            'final_bound': float(np.ravel(m.log_likelihood())[0]),
            'n_fev': int(run.funct_eval), 'peak_rss_mb': peak_rss_mb()}


def work_ours_vs_gpy(N, M, D, n_eval, seed):
    """Fit our SparseGPLVM from the shared start with GPy's optimiser settings."""
    from latent_control.sparse_gplvm import SparseGPLVM
    Yn = synthetic(N, D, seed)
    Z0, U0 = start(Yn, M, seed)
    common = dict(init=Z0, inducing=U0, kernel=KERNEL0, latent_prior=False, jitter=1e-8,
                  normalise=False, warmup=0, **GPY_SETTINGS)
    initial = SparseGPLVM(2, **common).fit(Yn, max_iter=0).log_likelihood()
    model = SparseGPLVM(2, **common)
    t0 = time.perf_counter()
    model.fit(Yn, max_iter=n_eval, max_fun=n_eval)
    seconds = time.perf_counter() - t0
    return {'seconds': seconds, 'initial_bound': initial,
            'final_bound': model.log_likelihood(), 'n_fev': model.n_fev_,
            'peak_rss_mb': peak_rss_mb()}


def work_large(N, D, M, max_iter, seed, sparse_settings=None):
    """Fit the 19-joint recording; time, memory, bound, reconstruction."""
    from latent_control.sparse_gplvm import SparseGPLVM
    Y, seq = recording(N, D, seed=seed)
    base = peak_rss_mb()
    t0 = time.perf_counter()
    model = SparseGPLVM(2, n_inducing=M, init='pca', seed=seed, **(sparse_settings or {}))
    model.fit(Y, seq, max_iter=max_iter)
    seconds = time.perf_counter() - t0
    mean, _ = model.decode(model.latent_)
    return {'N': N, 'D': D, 'M': M, 'seconds': seconds, 'n_iter': model.n_iter_,
            'n_fev': model.n_fev_, 'message': model.message_,
            'bound_per_point': model.log_likelihood(include_priors=False) / N,
            'reconstruction_rmse_rad': rmse(mean, Y),
            'joint_std_rad': float(np.mean(Y.std(0))),
            'rss_before_mb': base, 'peak_rss_mb': peak_rss_mb()}


def work_scaling(N, D, M, n_eval, seed):
    """Fixed-budget fit at size N; then the cost of one bound + gradient evaluation."""
    from latent_control.sparse_gplvm import BoundWorkspace, sparse_bound, SparseGPLVM
    Y, seq = recording(N, D, seed=seed)
    t0 = time.perf_counter()
    model = SparseGPLVM(2, n_inducing=M, init='pca', seed=seed)
    model.fit(Y, max_iter=n_eval, max_fun=n_eval)
    seconds = time.perf_counter() - t0
    ws = BoundWorkspace(model._Yn, M, 2)
    reps = max(3, int(2e5 // N))
    t0 = time.perf_counter()
    for _ in range(reps):
        sparse_bound(None, model.latent_, model.inducing_, model.kernel_, workspace=ws)
    per_eval = (time.perf_counter() - t0) / reps
    return {'N': N, 'fit_seconds': seconds, 'n_fev': model.n_fev_,
            'ms_per_eval': 1e3 * per_eval, 'peak_rss_mb': peak_rss_mb()}


#: Issue 7 targets: sparse (M = 100) per-point log-likelihood and reconstruction error
#: within 2 % of the full model's, Table 5.3 constraint fractions within 5 points.
TARGET_REL = 0.02
TARGET_POINTS = 5.0
#: Fits of the full GPLVM are cached here (they dominate the sections' run time);
#: the key includes the source of every module the fit depends on.
CACHE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'out', 'bench',
                         'cache')
CACHE_SOURCES = ('gplvm.py', 'kernels.py', 'initialisations.py', 'demonstrations.py',
                 'encoders.py')


def accuracy_data(data, seed=0, n_test=200):
    """
    Return the training set and held-out postures of one accuracy data set.

    ``synthetic``: a GPLVM draw (2-D latent, SE lengthscale 1.41, D = 20, noise 0.01)
    of 1,000 + ``n_test`` points, split into 1,000 training and ``n_test`` held-out
    postures. ``lwr_alpha``: the 36 x 28 = 1,008 postures with 0.01 x joint-std
    noise (thesis Fig. 2.6); held out: ``n_test`` of the same postures with a fresh
    noise draw; ``lwr_position`` the same for the 36 start positions of the DLR
    position set. ``lwr_alpha_clean``: noise-free (no held-out set).

    Returns
    -------
    dict
        ``Y`` (N, D), ``seq`` (N,) or None, ``clean`` (N, D), ``Y_test`` and
        ``clean_test`` (n_test, D) or None.

    """
    if data == 'synthetic':
        Y, F = gplvm_samples(1000 + n_test, 20, seed=seed)
        return {'Y': Y[:1000], 'seq': None, 'clean': F[:1000], 'Y_test': Y[1000:],
                'clean_test': F[1000:]}
    from latent_control.demonstrations import make_demonstrations
    if data == 'lwr_alpha_clean':
        demo = make_demonstrations('lwr_alpha', samples=28)
        return {'Y': demo.Y, 'seq': demo.sequences, 'clean': demo.Y, 'Y_test': None,
                'clean_test': None}
    demo = make_demonstrations(data, samples=28, noise=0.01, seed=seed)
    other = make_demonstrations(data, samples=28, noise=0.01, seed=seed + 1)
    idx = np.sort(np.random.default_rng(seed).choice(len(other.Y), n_test, replace=False))
    return {'Y': demo.Y, 'seq': demo.sequences, 'clean': demo.info['Y_clean'],
            'Y_test': other.Y[idx], 'clean_test': other.info['Y_clean'][idx]}


def _cache_key(*parts):
    import hashlib
    h = hashlib.sha1(json.dumps(parts, sort_keys=True).encode())
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'latent_control')
    for name in CACHE_SOURCES:
        with open(os.path.join(src, name), 'rb') as f:
            h.update(f.read())
    return h.hexdigest()[:16]


def fit_model(kind, Y, seq, max_iter, seed, settings, cache_tag=None):
    """
    Fit the full (``kind='full'``) or sparse GPLVM from PCA; return (model, cpu seconds).

    ``max_iter=None`` uses the class's default. Full fits with a ``cache_tag`` are
    read from / written to :data:`CACHE_DIR` (set ``LC_BENCH_NO_CACHE=1`` to refit).
    """
    from latent_control.gplvm import GPLVM, load_model
    from latent_control.sparse_gplvm import SparseGPLVM
    import inspect
    path = None
    if kind == 'full' and max_iter is None:      # one cache entry for 500 and the default
        max_iter = inspect.signature(GPLVM.fit).parameters['max_iter'].default
    if kind == 'full' and cache_tag is not None and not os.environ.get('LC_BENCH_NO_CACHE'):
        key = _cache_key(cache_tag, max_iter, seed, settings)
        path = os.path.join(CACHE_DIR, f'full_{key}.npz')
        if os.path.exists(path):
            model = load_model(path)
            return model, float(model.metadata_['cpu_seconds'])
    cls = GPLVM if kind == 'full' else SparseGPLVM
    model = cls(2, init='pca', seed=seed, **settings)
    t0 = time.process_time()
    if max_iter is None:
        model.fit(Y, seq)
    else:
        model.fit(Y, seq, max_iter=max_iter)
    cpu = time.process_time() - t0
    if path is not None:
        os.makedirs(CACHE_DIR, exist_ok=True)
        model.save(path, metadata={'cpu_seconds': cpu})
    return model, cpu


def model_figures(model, cpu, d):
    """Per-point log-likelihood, reconstruction errors and cost of one fitted model."""
    N = len(d['Y'])
    mean, _ = model.decode(model.latent_)
    out = {'cpu_seconds': cpu, 'n_iter': int(model.n_iter_), 'n_fev': int(model.n_fev_),
           'converged': bool(model.converged_),
           'loglik_per_point': model.log_likelihood(include_priors=False) / N,
           'objective_per_point': model.log_likelihood() / N,
           'reconstruction_rmse': rmse(mean, d['Y']), 'rmse_to_clean': rmse(mean, d['clean']),
           'noise': float(model.kernel_.noise)}
    if d['Y_test'] is not None:
        Zt = model.encode(d['Y_test'], method='ml')
        q, _ = model.decode(Zt)
        out['heldout_rmse_to_clean'] = rmse(q, d['clean_test'])
        per = np.sqrt(np.mean((q - d['clean_test']) ** 2, axis=1))
        out['heldout_median_rmse'] = float(np.median(per))
        # without the worst 1 %: one posture outside the training postures' support
        # (synthetic draw 4) can double the RMSE of 200; printed, not judged
        keep = np.sort(per)[:len(per) - max(1, len(per) // 100)]
        out['heldout_trimmed_rmse'] = float(np.sqrt(np.mean(keep ** 2)))
    return out


def compare(full, sparse):
    """
    Relative differences sparse vs full and pass/fail against the issue's 2 % target.

    Log-likelihood: ``(sparse - full) / |full|`` (positive: sparse better); errors:
    ``sparse / full - 1`` (negative: sparse better). A comparison passes when the
    sparse model is at most 2 % worse (being better is not a loss of accuracy).
    """
    out = {}
    for key in ('loglik_per_point', 'objective_per_point'):
        out[key] = (sparse[key] - full[key]) / abs(full[key])
    for key in ('reconstruction_rmse', 'rmse_to_clean', 'heldout_rmse_to_clean',
                'heldout_median_rmse', 'heldout_trimmed_rmse'):
        if key in full and key in sparse:
            out[key] = sparse[key] / max(full[key], 1e-300) - 1.0
    out['pass'] = {k: bool(v >= -TARGET_REL) if k.endswith('per_point') else bool(
        v <= TARGET_REL) for k, v in out.items()}
    out['cpu_ratio'] = full['cpu_seconds'] / max(sparse['cpu_seconds'], 1e-9)
    return out


def work_accuracy(data, M, protocols, seed, sparse_settings=None):
    """
    Full GPLVM vs sparse model on one data set (N ~ 1,000), under several protocols.

    ``protocols`` maps a name to ``[full max_iter, sparse max_iter]`` (None: the
    class default). Both models start from the same PCA latent points and the same
    initial hyperparameters. Also: the bound at the full model's latent points and
    hyperparameters with only the M inducing inputs optimised (the approximation
    gap without optimisation luck). ``sparse_settings``: extra SparseGPLVM settings
    (e.g. ``{'warmup': 0}`` for the fits before the warm-up phase).
    """
    from latent_control.sparse_gplvm import BoundWorkspace, kmeans_inducing
    d = accuracy_data(data, seed)
    N = len(d['Y'])
    out = {'data': data, 'seed': seed, 'N': int(N), 'D': int(d['Y'].shape[1]), 'M': M,
           'protocols': {}}
    full_models = {}
    for name, (it_full, it_sparse) in protocols.items():
        if it_full not in full_models:
            full_models[it_full] = fit_model('full', d['Y'], d['seq'], it_full, seed, {},
                                             cache_tag=data)
        fm, fcpu = full_models[it_full]
        sm, scpu = fit_model('sparse', d['Y'], d['seq'], it_sparse, seed,
                             {'n_inducing': M, **(sparse_settings or {})})
        f, s = model_figures(fm, fcpu, d), model_figures(sm, scpu, d)
        out['protocols'][name] = {'full': f, 'sparse': s, 'diff': compare(f, s)}
    fm = full_models[max(full_models, key=lambda k: -1 if k is None else k)][0]
    Z, p = fm.latent_, fm.kernel_
    ws = BoundWorkspace(fm._Yn, M, 2)

    res = _optimise_inducing(Z, p, ws, kmeans_inducing(Z, M, rng=seed))
    exact = fm.log_likelihood(include_priors=False) / N
    bound = None if res is None else -float(res.fun) / N
    out['same_points'] = {'exact_per_point': exact, 'bound_per_point': bound,
                          'rel_gap': None if res is None else (exact - bound) / abs(exact)}
    return out


def _optimise_inducing(Z, params, ws, U0):
    """Maximise the bound over the inducing inputs alone; None if it cannot be evaluated."""
    from numpy.linalg import LinAlgError
    from scipy.optimize import minimize
    from latent_control.sparse_gplvm import sparse_bound

    def fun(u):
        try:
            F, _, dU, _ = sparse_bound(None, Z, u.reshape(U0.shape), params, workspace=ws)
        except LinAlgError:                  # B not PD at the full model's tiny noise
            return 1e300, np.zeros_like(u)
        return -F, -dU.ravel()
    if fun(U0.ravel())[0] >= 1e300:
        return None
    return minimize(fun, U0.ravel(), jac=True, method='L-BFGS-B', options={'maxiter': 300})


# ---------------------------------------------------------------------- constraint
def fixed_point_sparse(full, Y, M, seed):
    """
    Sparse predictor at the full model's latent points and hyperparameters.

    Only the M inducing inputs are optimised (the bound, 300 L-BFGS-B iterations from
    k-means): what the approximation alone changes, without a different optimum.
    """
    from latent_control.sparse_gplvm import BoundWorkspace, kmeans_inducing, SparseGPLVM
    Z, p = full.latent_, full.kernel_
    M = min(M, len(Z))
    ws = BoundWorkspace(full._Yn, M, Z.shape[1])

    U0 = kmeans_inducing(Z, M, rng=seed)
    res = _optimise_inducing(Z, p, ws, U0)
    U = U0 if res is None else res.x.reshape(U0.shape)
    model = SparseGPLVM(Z.shape[1], init=Z, inducing=U, kernel=p, n_inducing=M,
                        optimise_inducing=False)
    try:
        return model.fit(Y, max_iter=0)
    except np.linalg.LinAlgError:            # not evaluable at the full model's noise
        return None


def _fraction_stats(values, full=None):
    v = 100.0 * np.asarray(values)            # NaN: a fixed-point predictor not evaluable
    out = {'mean_pct': float(np.nanmean(v)), 'std_pct': float(np.nanstd(v)),
           'per_trial': v.tolist(), 'n_failed': int(np.isnan(v).sum())}
    if full is not None:
        diff = v - 100.0 * np.asarray(full)
        out['diff_points'] = float(np.nanmean(diff))
        out['diff_std_points'] = float(np.nanstd(diff))
        out['within'] = bool(abs(out['diff_points']) <= TARGET_POINTS)
        out['no_worse'] = bool(out['diff_points'] >= -TARGET_POINTS)
    return out


def work_constraint(task, n, Ms, trials, n_samples, protocols, sparse_settings=None):
    """
    Table 5.3 constraint fractions, full vs sparse (each M in Ms), per protocol.

    Per trial ``make_demonstrations(task, seed=trial, n=n)``; every model of a trial
    samples its own latent box with the same seed (``100 + trial``); the fraction is
    :func:`latent_control.experiments.constraints.constraint_fraction` (thesis
    tolerances: 5 mm hands offset, 3 mm plane). ``protocols`` maps a name to
    ``[full max_iter, sparse max_iter]`` (None: the class default). ``fixed``: the
    sparse predictor at the full model's points of the first protocol.
    ``sparse_settings``: extra SparseGPLVM settings of the fitted sparse models.
    """
    from latent_control.demonstrations import make_demonstrations
    from latent_control.experiments.constraints import constraint_fraction
    res = {}
    first = next(iter(protocols))
    for trial in range(trials):
        demo = make_demonstrations(task, seed=trial, n=n)
        for pname, (it_full, it_sparse) in protocols.items():
            rows = res.setdefault(pname, {})
            full, _ = fit_model('full', demo.Y, None, it_full, trial, {},
                                cache_tag=f'{task}_{n}_{trial}')
            runs = [('full', full)]
            for M in Ms:
                model, _ = fit_model('sparse', demo.Y, None, it_sparse, trial,
                                     {'n_inducing': M, **(sparse_settings or {})})
                runs.append((f'sparse_M{M}', model))
                if pname == first:
                    runs.append((f'fixed_M{M}', fixed_point_sparse(full, demo.Y, M, trial)))
            for name, model in runs:
                row = rows.setdefault(name, {'fraction': [], 'loglik': []})
                if model is None:
                    row['fraction'].append(np.nan)
                    row['loglik'].append(np.nan)
                    continue
                frac, _, _ = constraint_fraction(model, task, np.random.default_rng(100 + trial),
                                                 n_samples=n_samples)
                row['fraction'].append(frac)
                row['loglik'].append(model.log_likelihood(include_priors=False))
    out = {'task': task, 'N': int(len(demo.Y)), 'Ms': list(Ms), 'trials': trials,
           'protocols': {}}
    for pname, rows in res.items():
        full = rows['full']['fraction']
        out['protocols'][pname] = {
            'max_iter': list(protocols[pname]),
            **{name: {**_fraction_stats(r['fraction'], None if name == 'full' else full),
                      'loglik_mean': float(np.nanmean(r['loglik']))}
               for name, r in rows.items()}}
    return out


WORKERS = {'gpy': work_gpy, 'ours_vs_gpy': work_ours_vs_gpy, 'large': work_large,
           'scaling': work_scaling, 'accuracy': work_accuracy, 'constraint': work_constraint}


def run_worker(name, **kwargs):
    """Run one worker in a fresh subprocess; return its JSON result."""
    cmd = [sys.executable, os.path.abspath(__file__), '--worker', name, json.dumps(kwargs)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f'worker {name} {kwargs} failed:\n{out.stderr[-3000:]}')
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- sections
def section_gpy(quick, repeats):
    """Compare with GPy: N = 300, 1000, 3000, M = 50, D = 20, 200 evaluations."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            import GPy  # noqa: F401
    except ImportError:
        return {'skipped': 'GPy not installed (pip install GPy==1.15.0)'}
    rows = []
    for N in ((300, 1000) if quick else (300, 1000, 3000)):
        kw = {'N': N, 'M': 50, 'D': 20, 'n_eval': 200, 'seed': 0}
        g_runs, o_runs = [], []
        for _ in range(repeats):                 # interleaved: both see the same load
            g_runs.append(run_worker('gpy', **kw))
            o_runs.append(run_worker('ours_vs_gpy', **kw))
        g = min(g_runs, key=lambda r: r['seconds'])
        o = min(o_runs, key=lambda r: r['seconds'])
        rows.append({
            'N': N, 'M': 50, 'D': 20, 'n_eval': 200,
            'gpy': g, 'ours': o,
            'gpy_seconds_all': [r['seconds'] for r in g_runs],
            'ours_seconds_all': [r['seconds'] for r in o_runs],
            'initial_rel_diff': abs(o['initial_bound'] - g['initial_bound']) / abs(
                g['initial_bound']),
            'final_bound_diff': o['final_bound'] - g['final_bound'],
            'speedup': g['seconds'] / o['seconds'],
        })
    return {'rows': rows}


def section_large(quick, sparse_settings=None):
    """12,000 x 19 fit with 100 inducing points."""
    N = 3000 if quick else 12000
    return run_worker('large', N=N, D=19, M=100, max_iter=100 if quick else 500, seed=0,
                      sparse_settings=sparse_settings)


def section_scaling(quick):
    """Time and memory against N."""
    sizes = (1000, 2000, 5000) if quick else (1000, 2000, 5000, 10000, 20000, 50000)
    rows = [run_worker('scaling', N=N, D=19, M=100, n_eval=30, seed=0) for N in sizes]
    n = np.log([r['N'] for r in rows])
    t = np.log([r['ms_per_eval'] for r in rows])
    mem = np.array([r['peak_rss_mb'] for r in rows])
    big = n >= np.log(5000)
    slope = float(np.polyfit(n[big], t[big], 1)[0]) if big.sum() >= 2 else float(
        np.polyfit(n, t, 1)[0])
    mem_slope = float(np.polyfit(np.exp(n), mem, 1)[0]) * 1000.0
    return {'rows': rows, 'time_loglog_slope_N_ge_5000': slope,
            'time_loglog_slope_all': float(np.polyfit(n, t, 1)[0]),
            'rss_mb_per_1000_points': mem_slope}


def section_accuracy(quick, long_iters=None, seeds=(0,), sparse_settings=None):
    """Sparse (M = 100) vs full at N ~ 1,000: equal iterations and each model's defaults."""
    if quick:
        protocols = {'equal_iterations': [60, 60], 'sparse_3x': [60, 180]}
        sets = ('synthetic', 'lwr_alpha')
    else:
        protocols = {'equal_iterations': [500, 500], 'defaults': [None, None]}
        sets = ('synthetic', 'lwr_alpha', 'lwr_position', 'lwr_alpha_clean')
    if long_iters:
        protocols['long'] = [long_iters, long_iters]
    return {'sparse_settings': sparse_settings or {},
            'rows': [run_worker('accuracy', data=d, M=100, protocols=protocols, seed=s,
                                sparse_settings=sparse_settings)
                     for s in seeds for d in sets if s == seeds[0] or d != 'lwr_alpha_clean']}


def section_constraint(quick, sparse_settings=None):
    """Table 5.3 constraint fractions (lwr_plane, bimanual_arms), full vs sparse."""
    if quick:
        return {'rows': [run_worker('constraint', task='lwr_plane', n=None, Ms=[50],
                                    trials=2, n_samples=1000,
                                    protocols={'equal_iterations': [100, 100]},
                                    sparse_settings=sparse_settings)]}
    protocols = {'equal_iterations': [500, 500], 'defaults': [None, None]}
    rows = [run_worker('constraint', task=t, n=None, Ms=[100, 50], trials=5, n_samples=1000,
                       protocols=protocols, sparse_settings=sparse_settings)
            for t in ('lwr_plane', 'bimanual_arms')]
    # the issue's size: N = 1,000 plane postures, where M = 100 is a real approximation
    rows.append(run_worker('constraint', task='lwr_plane', n=1000, Ms=[100], trials=3,
                           n_samples=1000, protocols=protocols,
                           sparse_settings=sparse_settings))
    return {'sparse_settings': sparse_settings or {}, 'rows': rows}


# ---------------------------------------------------------------------- output
def print_table(res):
    """Print the benchmark figures as plain-text tables."""
    g = res.get('gpy', {})
    if 'rows' in g:
        print('\n1. vs GPy SparseGPLVM (M = 50, D = 20, 200 evaluations, single-threaded)')
        print(f'{"N":>6} {"GPy s":>8} {"ours s":>8} {"speedup":>8} {"init rel":>9} '
              f'{"GPy bound":>12} {"our bound":>12} {"GPy MB":>7} {"our MB":>7}')
        for r in g['rows']:
            print(f'{r["N"]:6d} {r["gpy"]["seconds"]:8.3f} {r["ours"]["seconds"]:8.3f} '
                  f'{r["speedup"]:7.1f}x {r["initial_rel_diff"]:9.1e} '
                  f'{r["gpy"]["final_bound"]:12.2f} {r["ours"]["final_bound"]:12.2f} '
                  f'{r["gpy"]["peak_rss_mb"]:7.0f} {r["ours"]["peak_rss_mb"]:7.0f}')
    elif g:
        print('\n1. GPy:', g.get('skipped'))
    if 'large' in res:
        r = res['large']
        print(f'\n2. {r["N"]:,} x {r["D"]} recording, M = {r["M"]}: {r["seconds"]:.1f} s '
              f'({r["n_iter"]} iterations, {r["n_fev"]} evaluations), peak RSS '
              f'{r["peak_rss_mb"]:.0f} MB; bound/N {r["bound_per_point"]:.3f}, '
              f'reconstruction RMSE {r["reconstruction_rmse_rad"]:.4f} rad '
              f'(joint std {r["joint_std_rad"]:.3f})')
    if 'scaling' in res:
        s = res['scaling']
        print('\n3. scaling (M = 100, D = 19): one bound + gradient evaluation; 30-evaluation '
              'fit; peak RSS')
        print(f'{"N":>7} {"ms/eval":>9} {"us/eval/pt":>11} {"fit s":>7} {"peak MB":>8}')
        for r in s['rows']:
            print(f'{r["N"]:7d} {r["ms_per_eval"]:9.2f} {1e3 * r["ms_per_eval"] / r["N"]:11.3f} '
                  f'{r["fit_seconds"]:7.2f} {r["peak_rss_mb"]:8.0f}')
        print(f'   log-log slope of time vs N (N >= 5,000): '
              f'{s["time_loglog_slope_N_ge_5000"]:.2f}; all N: {s["time_loglog_slope_all"]:.2f};'
              f' memory {s["rss_mb_per_1000_points"]:.2f} MB per 1,000 points')
    if 'accuracy' in res:
        print_accuracy(res['accuracy'])
    if 'constraint' in res:
        print_constraint(res['constraint'])


def _flag(ok):
    return 'pass' if ok else 'FAIL'


def print_accuracy(acc):
    """Print section 4: sparse vs full per data set and protocol, with pass/fail."""
    print(f'\n4. sparse (M = 100) vs full GPLVM, N ~ 1,000, both from PCA; target: sparse at '
          f'most {100 * TARGET_REL:.0f} % worse (ll/N: data term; obj/N: with priors; rmse: '
          'training postures, to the noise-free ones, held-out encode-decode to noise-free)')
    print(f'{"data/seed":>17} {"protocol":>16} {"iters f/s":>10} {"cpu f/s":>12} '
          f'{"ll/N f":>8} {"ll/N s":>8} {"d ll":>7} {"d obj":>7} {"d rmse":>7} '
          f'{"d clean":>8} {"d held":>7} {"med":>7} {"trim":>7}  verdict (ll, clean, held)'
          '  clean f/s  held f/s')
    for r in acc['rows']:
        for pname, p in r['protocols'].items():
            f, s, d = p['full'], p['sparse'], p['diff']
            keys = [k for k in ('loglik_per_point', 'rmse_to_clean', 'heldout_rmse_to_clean')
                    if k in d]
            held_s = ' '.join(f'{100 * d[k]:+6.1f}%' if k in d else f'{"-":>7}' for k in (
                'heldout_rmse_to_clean', 'heldout_median_rmse', 'heldout_trimmed_rmse'))
            absolute = f'{f["rmse_to_clean"]:.5f}/{s["rmse_to_clean"]:.5f}'
            if 'heldout_rmse_to_clean' in f:
                absolute += (f' {f["heldout_rmse_to_clean"]:.5f}/'
                             f'{s["heldout_rmse_to_clean"]:.5f}')
            label = f'{r["data"]}/{r.get("seed", 0)}'
            print(f'{label:>17} {pname:>16} {f["n_iter"]:4d}/{s["n_iter"]:<5d} '
                  f'{f["cpu_seconds"]:5.1f}/{s["cpu_seconds"]:<6.1f} '
                  f'{f["loglik_per_point"]:8.3f} {s["loglik_per_point"]:8.3f} '
                  f'{100 * d["loglik_per_point"]:+6.2f}% {100 * d["objective_per_point"]:+6.2f}% '
                  f'{100 * d["reconstruction_rmse"]:+6.1f}% {100 * d["rmse_to_clean"]:+7.1f}% '
                  f'{held_s}  ' + ' '.join(_flag(d['pass'][k]) for k in keys)
                  + f'  {absolute}')
        sp = r['same_points']
        if sp['bound_per_point'] is None:
            print(f'{"":>17} {"same points":>16} bound at the full fit\'s Z and '
                  'hyperparameters: not evaluable (B not positive definite)')
            continue
        print(f'{"":>17} {"same points":>16} bound at the full fit\'s Z and hyperparameters: '
              f'{sp["bound_per_point"]:.3f} vs exact {sp["exact_per_point"]:.3f} '
              f'({-100 * sp["rel_gap"]:+.2f} %)')


def print_constraint(con):
    """Print section 5: Table 5.3 constraint fractions with pass/fail (5 points)."""
    for r in con['rows']:
        print(f'\n5. Table 5.3 {r["task"]} constraint fraction, N = {r["N"]}, {r["trials"]} '
              f'trials; target: within {TARGET_POINTS:.0f} points of the full model ("fixed": '
              "sparse predictor at the full fit's latent points and hyperparameters)")
        for pname, p in r['protocols'].items():
            f = p['full']
            print(f'   {pname} (max_iter full/sparse {p["max_iter"][0]}/{p["max_iter"][1]}): '
                  f'full {f["mean_pct"]:.1f} +- {f["std_pct"]:.1f} % (ll {f["loglik_mean"]:.0f})')
            for name, s in p.items():
                if name in ('full', 'max_iter'):
                    continue
                print(f'      {name:>12}: {s["mean_pct"]:5.1f} +- {s["std_pct"]:4.1f} % '
                      f'({s["diff_points"]:+5.1f} +- {s["diff_std_points"]:.1f} points, ll '
                      f'{s["loglik_mean"]:.0f}) within: {_flag(s["within"])}, '
                      f'no worse: {_flag(s["no_worse"])}')


def main(argv=None):
    """Run the selected sections, print the tables, optionally write JSON."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '--worker':
        result = WORKERS[argv[1]](**json.loads(argv[2]))
        print(json.dumps(result))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--json', help='write the figures to this JSON file')
    parser.add_argument('--quick', action='store_true', help='small sizes')
    parser.add_argument('--sections', default=','.join(SECTIONS),
                        help=f'comma-separated subset of {",".join(SECTIONS)}')
    parser.add_argument('--repeats', type=int, default=2,
                        help='interleaved repeats of each GPy comparison (best kept)')
    parser.add_argument('--long-iters', type=int, default=None,
                        help='accuracy: also compare both models at this many iterations')
    parser.add_argument('--seeds', default='0',
                        help='accuracy: comma-separated data/initialisation seeds (e.g. 0,1)')
    parser.add_argument('--sparse-settings', default='{}',
                        help='large, accuracy, constraint: JSON dict of extra SparseGPLVM '
                        'settings, '
                        'e.g. \'{"warmup": 0}\' (the fits before the warm-up phase)')
    args = parser.parse_args(argv)
    seeds = tuple(int(s) for s in args.seeds.split(',') if s)
    extra = json.loads(args.sparse_settings)
    wanted = [s for s in args.sections.split(',') if s]
    for s in wanted:
        if s not in SECTIONS:
            parser.error(f'unknown section {s!r}')
    funcs = {'gpy': lambda: section_gpy(args.quick, args.repeats),
             'large': lambda: section_large(args.quick, extra),
             'scaling': lambda: section_scaling(args.quick),
             'accuracy': lambda: section_accuracy(args.quick, args.long_iters, seeds, extra),
             'constraint': lambda: section_constraint(args.quick, extra)}
    res = {'quick': args.quick, 'load_average_start': os.getloadavg()[0]}
    for s in wanted:
        t0 = time.perf_counter()
        res[s] = funcs[s]()
        print(f'[{s}: {time.perf_counter() - t0:.0f} s]', file=sys.stderr, flush=True)
    res['load_average_end'] = os.getloadavg()[0]
    print_table(res)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
