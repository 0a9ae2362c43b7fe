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
   so both follow the same path and the bounds are comparable. Reported: bound at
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
4. ``accuracy``: N = 1,000, sparse (M = 100) against the full GPLVM, both from PCA
   and 500 iterations, on synthetic GPLVM data (SE lengthscale 1.41, D = 20, noise
   0.01) and on the ``lwr_alpha`` sequences (36 x 28 = 1,008 postures, D = 7) with
   the thesis's 0.01 x joint-std noise (Fig. 2.6) and without noise (the worst case:
   the exact model's noise falls to its 1e-6 floor, which the bound's trace term
   does not allow with M < N): per-point log-likelihood (data term; the bound for
   the sparse model), reconstruction RMSE of the training postures (decode at the
   fitted latent points) and to the noise-free postures, the same for the sparse model
   with three times the iterations (still several times faster than the full fit),
   and the bound at the full model's latent points and hyperparameters.
5. ``constraint``: Table 5.3 ``lwr_plane`` fraction of latent samples (uniform over
   the latent box) whose decoded posture keeps the flange within 3 mm of the plane,
   full vs sparse (M = 100 = N and M = 50), 5 demonstration samples.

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
                  normalise=False, **GPY_SETTINGS)
    initial = SparseGPLVM(2, **common).fit(Yn, max_iter=0).log_likelihood()
    model = SparseGPLVM(2, **common)
    t0 = time.perf_counter()
    model.fit(Yn, max_iter=n_eval, max_fun=n_eval)
    seconds = time.perf_counter() - t0
    return {'seconds': seconds, 'initial_bound': initial,
            'final_bound': model.log_likelihood(), 'n_fev': model.n_fev_,
            'peak_rss_mb': peak_rss_mb()}


def work_large(N, D, M, max_iter, seed):
    """Fit the 19-joint recording; time, memory, bound, reconstruction."""
    from latent_control.sparse_gplvm import SparseGPLVM
    Y, seq = recording(N, D, seed=seed)
    base = peak_rss_mb()
    t0 = time.perf_counter()
    model = SparseGPLVM(2, n_inducing=M, init='pca', seed=seed).fit(Y, seq, max_iter=max_iter)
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


def work_accuracy(data, M, max_iter, seed):
    """
    Full GPLVM vs sparse model on one data set (N ~ 1,000).

    Two comparisons: independent fits from PCA (per-point data log-likelihood, the
    bound for the sparse model, and training reconstruction RMSE), and the bound at
    the full model's own latent points and hyperparameters with only the M inducing
    inputs optimised (the approximation gap without optimisation luck).
    """
    from scipy.optimize import minimize
    from latent_control.gplvm import GPLVM
    from latent_control.sparse_gplvm import (
        BoundWorkspace, kmeans_inducing, sparse_bound, SparseGPLVM)
    if data == 'synthetic':
        (Y, clean), seq = gplvm_samples(1000, 20, seed=seed), None
    else:
        from latent_control.demonstrations import make_demonstrations
        noise = 0.0 if data.endswith('clean') else 0.01
        demo = make_demonstrations('lwr_alpha', samples=28, noise=noise)
        Y, seq = demo.Y, demo.sequences
        clean = demo.info.get('Y_clean', Y)
    N = len(Y)
    out = {'data': data, 'N': int(N), 'D': int(Y.shape[1]), 'M': M, 'max_iter': max_iter}
    models = {}
    runs = (('full', GPLVM, {}, max_iter), ('sparse', SparseGPLVM, {'n_inducing': M}, max_iter),
            ('sparse_3x', SparseGPLVM, {'n_inducing': M}, 3 * max_iter))
    for name, cls, kw, iters in runs:
        t0 = time.perf_counter()
        model = cls(2, init='pca', seed=seed, **kw).fit(Y, seq, max_iter=iters)
        mean, _ = model.decode(model.latent_)
        models[name] = model
        out[name] = {'seconds': time.perf_counter() - t0,
                     'loglik_per_point': model.log_likelihood(include_priors=False) / N,
                     'reconstruction_rmse': rmse(mean, Y), 'rmse_to_clean': rmse(mean, clean),
                     'noise': model.kernel_.noise,
                     'n_fev': model.n_fev_}
    f, s = out['full'], out['sparse']
    out['loglik_rel_diff'] = abs(s['loglik_per_point'] - f['loglik_per_point']) / abs(
        f['loglik_per_point'])
    out['rmse_rel_diff'] = (s['reconstruction_rmse'] - f['reconstruction_rmse']) / max(
        f['reconstruction_rmse'], 1e-300)
    out['rmse_clean_rel_diff'] = (s['rmse_to_clean'] - f['rmse_to_clean']) / max(
        f['rmse_to_clean'], 1e-300)
    s3 = out['sparse_3x']
    out['sparse_3x_loglik_rel_diff'] = (s3['loglik_per_point'] - f['loglik_per_point']) / abs(
        f['loglik_per_point'])
    out['sparse_3x_rmse_clean_rel_diff'] = (s3['rmse_to_clean'] - f['rmse_to_clean']) / max(
        f['rmse_to_clean'], 1e-300)
    full = models['full']
    Z, p = full.latent_, full.kernel_
    ws = BoundWorkspace(full._Yn, M, 2)

    def fun(u):
        F, _, dU, _ = sparse_bound(None, Z, u.reshape(-1, 2), p, workspace=ws)
        return -F, -dU.ravel()
    res = minimize(fun, kmeans_inducing(Z, M, rng=seed).ravel(), jac=True, method='L-BFGS-B',
                   options={'maxiter': 300})
    out['same_points_bound_per_point'] = -float(res.fun) / N
    out['same_points_rel_gap'] = (f['loglik_per_point'] - out['same_points_bound_per_point']) \
        / abs(f['loglik_per_point'])
    return out


def work_constraint(Ms, trials, n_samples, max_iter):
    """Table 5.3 lwr_plane constraint fraction, full vs sparse with each M in Ms."""
    from latent_control.demonstrations import constraint_error, make_demonstrations
    from latent_control.gplvm import GPLVM
    from latent_control.sparse_gplvm import SparseGPLVM
    models = [('full', GPLVM, {})] + [(f'sparse_M{M}', SparseGPLVM, {'n_inducing': M})
                                      for M in Ms]
    res = {name: [] for name, _, _ in models}
    for trial in range(trials):
        demo = make_demonstrations('lwr_plane', seed=trial)
        for name, cls, kw in models:
            rng = np.random.default_rng(100 + trial)
            model = cls(2, init='pca', seed=trial, **kw).fit(demo.Y, max_iter=max_iter)
            lo, hi = model.latent_.min(0), model.latent_.max(0)
            Zs = rng.uniform(lo, hi, size=(n_samples, 2))
            q, _ = model.decode(Zs)
            res[name].append(float(np.mean(constraint_error('lwr_plane', q) < 0.003)))
    out = {'Ms': list(Ms), 'N': 100, 'trials': trials}
    for name, v in res.items():
        out[name] = {'mean_pct': 100 * float(np.mean(v)), 'std_pct': 100 * float(np.std(v)),
                     'per_trial': v}
        if name != 'full':
            out[name]['diff_points'] = out[name]['mean_pct'] - out['full']['mean_pct']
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


def section_large(quick):
    """12,000 x 19 fit with 100 inducing points."""
    N = 3000 if quick else 12000
    return run_worker('large', N=N, D=19, M=100, max_iter=100 if quick else 500, seed=0)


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


def section_accuracy(quick):
    """Sparse vs full at N ~ 1,000."""
    it = 60 if quick else 500
    sets = ('synthetic', 'lwr_alpha') if quick else ('synthetic', 'lwr_alpha',
                                                     'lwr_alpha_clean')
    return {'rows': [run_worker('accuracy', data=d, M=100, max_iter=it, seed=0)
                     for d in sets]}


def section_constraint(quick):
    """Table 5.3 lwr_plane constraint fractions, full vs sparse."""
    return run_worker('constraint', Ms=[100, 50], trials=2 if quick else 5,
                      n_samples=1000, max_iter=100 if quick else 300)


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
        print('\n4. sparse (M = 100) vs full GPLVM, N ~ 1,000, both from PCA; "same Z" = bound '
              "at the full model's latent points and hyperparameters")
        print(f'{"data":>15} {"full ll/N":>10} {"sparse ll/N":>12} {"rel":>7} {"same Z":>8} '
              f'{"full rmse":>10} {"sparse rmse":>12} {"rel":>8} {"to clean":>9} {"rel":>8} '
              f'{"full s":>7} {"sparse s":>8}')
        for r in res['accuracy']['rows']:
            f, s = r['full'], r['sparse']
            print(f'{r["data"]:>15} {f["loglik_per_point"]:10.4f} {s["loglik_per_point"]:12.4f} '
                  f'{100 * r["loglik_rel_diff"]:6.2f}% {100 * r["same_points_rel_gap"]:7.2f}% '
                  f'{f["reconstruction_rmse"]:10.5f} {s["reconstruction_rmse"]:12.5f} '
                  f'{100 * r["rmse_rel_diff"]:+7.2f}% {s["rmse_to_clean"]:9.5f} '
                  f'{100 * r["rmse_clean_rel_diff"]:+7.2f}% {f["seconds"]:7.1f} '
                  f'{s["seconds"]:8.1f}')
        print('   rmse: to the fitted postures; "to clean": sparse model to the noise-free '
              "postures, rel = against the full model's")
        for r in res['accuracy']['rows']:
            s3 = r['sparse_3x']
            print(f'   {r["data"]}: sparse with 3x the iterations ({s3["seconds"]:.1f} s): '
                  f'll/N {s3["loglik_per_point"]:.4f} ({100 * r["sparse_3x_loglik_rel_diff"]:+.2f}'
                  f' % vs full), rmse to clean {s3["rmse_to_clean"]:.5f} '
                  f'({100 * r["sparse_3x_rmse_clean_rel_diff"]:+.2f} %)')
    if 'constraint' in res:
        c = res['constraint']
        print(f'\n5. lwr_plane within 3 mm (Table 5.3), N = 100, {c["trials"]} trials: full '
              f'{c["full"]["mean_pct"]:.1f} +- {c["full"]["std_pct"]:.1f} %')
        for M in c['Ms']:
            r = c[f'sparse_M{M}']
            print(f'   sparse M = {M}: {r["mean_pct"]:.1f} +- {r["std_pct"]:.1f} % '
                  f'({r["diff_points"]:+.1f} points)')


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
    args = parser.parse_args(argv)
    wanted = [s for s in args.sections.split(',') if s]
    for s in wanted:
        if s not in SECTIONS:
            parser.error(f'unknown section {s!r}')
    funcs = {'gpy': lambda: section_gpy(args.quick, args.repeats),
             'large': lambda: section_large(args.quick),
             'scaling': lambda: section_scaling(args.quick),
             'accuracy': lambda: section_accuracy(args.quick),
             'constraint': lambda: section_constraint(args.quick)}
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
