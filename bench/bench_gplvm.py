"""
Benchmark latent_control.gplvm.GPLVM against GPy 1.15 GPLVM in the same run.

Both sides are single-threaded (``OMP_NUM_THREADS=1``) unless stated. Measured:

1. Likelihood agreement: the same normalised data, the same initial latent points
   (PCA) and hyperparameters, no latent prior; GPy's kernel RBF + Bias + White with
   its Gaussian noise fixed at 1e-6 (GPy adds 1e-8 jitter, so our white noise is
   the sum of the three). Relative difference of the log-likelihoods (target 1e-6).
2. Fit: 500 objective evaluations of L-BFGS-B from that start (GPy
   ``optimize('lbfgsb', max_iters=500)``, ours ``fit(max_iter=500, max_fun=500)``)
   on the 123 ``bimanual_arms`` postures (D = 4) and synthetic GPLVM data (N = 100,
   D = 65, l = 1.41, thesis 3.3.1): wall time and final log-likelihood.
3. Decoding (ours ``decode`` vs GPy ``predict``): one point and a batch of 1,000.
4. Encoding (ours ``gp`` and ``ml`` vs GPy ``infer_newX``) on one fitted bimanual
   model (the same latent points and hyperparameters given to GPy): one posture,
   a batch of 100, and the ``ml`` accuracy on 500 decoded latent samples near the
   data (training latent points + 0.1 latent std of Gaussian noise): latent
   nMSE = mean_q (z_hat - z)^2 / var(Z_q), its maximum and the fraction above 1e-3.
5. Cost of one objective + gradient evaluation against N (100 ... 2,000).
6. Threads: the bimanual fit in subprocesses with default BLAS threading and with
   one thread.

Times are the best of interleaved repeats (the machine is shared). Prints a table
(ratios are GPy / latent_control: > 1 means we are faster) and
``--json PATH`` writes every figure. GPy is a benchmark-only dependency
(``pip install GPy==1.15.0``); without it only latent_control is measured.
``--quick`` runs a reduced version (fewer repeats, N up to 500).
"""

import argparse
import json
import os
import subprocess
import sys
import time
import timeit
import warnings

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

from latent_control.gplvm import GPLVM  # noqa: E402
from latent_control.initialisations import initialise  # noqa: E402
from latent_control.kernels import kernel_matrix, KernelParams  # noqa: E402
import numpy as np  # noqa: E402

try:  # noqa: E402
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        import GPy
    GPy_VERSION = GPy.__version__
except ImportError:  # pragma: no cover - benchmark-only dependency
    GPy = None
    GPy_VERSION = None

GPY_LIK_VAR = 1e-6      # GPy Gaussian noise variance, fixed
GPY_JITTER = 1e-8       # GPy's ExactGaussianInference adds this to the diagonal
KERNEL0 = {'variance': 1.0, 'lengthscale': 1.0, 'bias': 0.135, 'white': 0.01}


def bimanual_data():
    """Return the 123 normalised bimanual_arms postures (N, 4)."""
    from latent_control.demonstrations import make_demonstrations
    Y = make_demonstrations('bimanual_arms').Y
    return (Y - Y.mean(0)) / Y.std(0)


def synthetic_data(N=100, D=65, lengthscale=1.41, noise=1e-7, seed=0):
    """GPLVM data of thesis 3.3.1: Z ~ N(0, I) (N, 2), D GP draws; normalised."""
    rng = np.random.default_rng(seed)
    Z = rng.standard_normal((N, 2))
    K = kernel_matrix(Z, KernelParams(1.0, lengthscale, 1e-12, noise))
    Y = np.linalg.cholesky(K) @ rng.standard_normal((N, D))
    return (Y - Y.mean(0)) / Y.std(0), Z


def ours(Z0, kernel=KERNEL0, **kw):
    """Our GPLVM configured like GPy's (no prior, no normalisation, same noise floor)."""
    noise = kernel['white'] + GPY_LIK_VAR + GPY_JITTER
    return GPLVM(Z0.shape[1], init=Z0, latent_prior=False, normalise=False,
                 kernel=KernelParams(kernel['variance'], kernel['lengthscale'],
                                     kernel['bias'], noise),
                 min_noise=GPY_LIK_VAR + GPY_JITTER, **kw)


def gpy_model(Yn, Z0, kernel=KERNEL0):
    """Build the GPy GPLVM: RBF + Bias + White, Gaussian noise fixed at 1e-6."""
    Q = Z0.shape[1]
    k = (GPy.kern.RBF(Q, kernel['variance'], kernel['lengthscale'])
         + GPy.kern.Bias(Q, kernel['bias']) + GPy.kern.White(Q, kernel['white']))
    m = GPy.models.GPLVM(Yn, Q, X=Z0.copy(), kernel=k)
    m.likelihood.variance = GPY_LIK_VAR
    m.likelihood.variance.fix()
    return m


def gpy_from_ours(model):
    """Build a GPy GPLVM holding our fitted latent points and hyperparameters."""
    p = model.kernel_
    white = max(p.noise - GPY_LIK_VAR - GPY_JITTER, 1e-12)
    return gpy_model(model._Yn, model.latent_, {'variance': p.variance,
                                                'lengthscale': p.lengthscale,
                                                'bias': p.bias, 'white': white})


def best_time(fn, number, repeat=5):
    """Return the best per-call time of ``fn`` in seconds."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def wall(fn):
    """Return (result, seconds) of one call."""
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def quiet(fn):
    """Call fn with warnings silenced (GPy is noisy)."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return fn()


def bench_agreement_and_fit(name, Yn, repeats):
    """Sections 1 and 2 for one data set."""
    Z0 = initialise('pca', Yn, 2)
    res = {'N': int(Yn.shape[0]), 'D': int(Yn.shape[1])}
    m0 = ours(Z0).fit(Yn, max_iter=0)
    res['ours_ll_init'] = m0.log_likelihood(include_priors=False)
    if GPy is not None:
        g = quiet(lambda: gpy_model(Yn, Z0))
        res['gpy_ll_init'] = float(g.log_likelihood())
        res['ll_rel_diff'] = abs(res['gpy_ll_init'] - res['ours_ll_init']) / abs(
            res['gpy_ll_init'])
    # interleaved repeats, best time of each (the machine is shared)
    times, gtimes = [], []
    for _ in range(repeats):
        m, t = wall(lambda: ours(Z0).fit(Yn, max_iter=500, max_fun=500))
        times.append(t)
        if GPy is not None:
            g = quiet(lambda: gpy_model(Yn, Z0))
            _, t = wall(lambda: quiet(lambda: g.optimize('lbfgsb', max_iters=500)))
            gtimes.append(t)
    res['ours_fit_s'] = float(np.min(times))
    res['ours_ll_final'] = m.log_likelihood(include_priors=False)
    res['ours_n_fev'] = m.n_fev_
    if GPy is not None:
        res['gpy_fit_s'] = float(np.min(gtimes))
        res['gpy_ll_final'] = float(g.log_likelihood())
        res['fit_speedup'] = res['gpy_fit_s'] / res['ours_fit_s']
        res['final_ll_ours_minus_gpy'] = res['ours_ll_final'] - res['gpy_ll_final']
        res.update(time_to_likelihood(Yn, Z0, res['gpy_ll_final'], res['gpy_fit_s'], repeats))
    return res


def evaluations_to_reach(Yn, Z0, target, max_fun=500):
    """
    Count our objective evaluations until the log-likelihood first reaches ``target``.

    Without a latent prior the objective is minus the data log-likelihood (eq. 3.8,
    profiled over the SE variance: the value at the best variance, itself a model's
    likelihood), so the trace of ``-f`` is the likelihood after each evaluation.
    Returns None when ``max_fun`` evaluations do not reach it.
    """
    trace = []
    model = ours(Z0)
    fun = model._fun

    def traced(x):
        f, g = fun(x)
        trace.append(f)
        return f, g
    model._fun = traced
    model.fit(Yn, max_iter=max_fun, max_fun=max_fun)
    reached = np.flatnonzero(-np.asarray(trace) >= target)
    return int(reached[0]) + 1 if reached.size else None


def time_to_likelihood(Yn, Z0, target, gpy_seconds, repeats):
    """
    Time a complete fit that stops as soon as it reaches GPy's final likelihood.

    The fit is an ordinary ``fit(max_iter=500, max_fun=k)`` with ``k`` from
    :func:`evaluations_to_reach` (L-BFGS-B checks ``max_fun`` at the end of an
    iteration, so it may run a few more); its final data log-likelihood is checked
    against ``target``, so the figure is the time to a model at least as good as
    GPy's after its whole 500-evaluation budget.
    """
    k = evaluations_to_reach(Yn, Z0, target)
    if k is None:
        return {'to_gpy_ll_n_fev': None}
    times = []
    for _ in range(repeats):
        m, t = wall(lambda: ours(Z0).fit(Yn, max_iter=500, max_fun=k))
        times.append(t)
    ll = m.log_likelihood(include_priors=False)
    best = float(np.min(times))
    return {'to_gpy_ll_n_fev': int(m.n_fev_), 'to_gpy_ll_s': best, 'to_gpy_ll_final': ll,
            'to_gpy_ll_reached': bool(ll >= target),
            'to_gpy_ll_speedup': gpy_seconds / best if ll >= target else None}


def bench_decode(model, g, rng):
    """Section 3."""
    z = model.latent_[0] + 0.01
    Zb = model.latent_[rng.integers(len(model.latent_), size=1000)] \
        + 0.05 * rng.standard_normal((1000, 2))
    res = {'ours_one_us': best_time(lambda: model.decode(z), 2000) * 1e6,
           'ours_batch1000_us_per_point': best_time(lambda: model.decode(Zb), 20) * 1e6 / 1000,
           'ours_with_grad_us': best_time(lambda: model.decode_with_grad(z), 2000) * 1e6}
    if g is not None:
        z1 = z[None, :]
        res['gpy_one_us'] = best_time(lambda: g.predict(z1), 200) * 1e6
        res['gpy_batch1000_us_per_point'] = best_time(lambda: g.predict(Zb), 5) * 1e6 / 1000
        res['one_speedup'] = res['gpy_one_us'] / res['ours_one_us']
        res['batch_speedup'] = res['gpy_batch1000_us_per_point'] / \
            res['ours_batch1000_us_per_point']
    return res


def latent_nmse(Ze, Zt, Z):
    """Per point mean_q (ze - zt)^2 / var(Z_q)."""
    return np.mean((Ze - Zt) ** 2 / np.var(Z, axis=0), axis=1)


def bench_encode(model, g, rng, quick):
    """Section 4."""
    Z = model.latent_
    n_acc = 200 if quick else 500
    Zs = Z[rng.integers(len(Z), size=n_acc)] + 0.1 * Z.std(0) * rng.standard_normal((n_acc, 2))
    Ys, _ = model.decode(Zs)
    res = {}
    model.encode(Ys[:2], 'gp')
    model.encode(Ys[:2], 'ml')
    Y1 = Ys[:1]
    Yb = Ys[:100]
    res['gp_one_us'] = best_time(lambda: model.encode(Y1, 'gp'), 1000) * 1e6
    res['gp_batch100_us_per_posture'] = best_time(lambda: model.encode(Yb, 'gp'), 100) * 1e4
    res['ml_one_ms'] = best_time(lambda: model.encode(Y1, 'ml'), 20) * 1e3
    res['ml_batch100_ms_per_posture'] = best_time(lambda: model.encode(Yb, 'ml'), 3) * 10
    t0 = time.perf_counter()
    Ze = model.encode(Ys, 'ml')
    res['ml_batch_all_ms_per_posture'] = (time.perf_counter() - t0) * 1e3 / n_acc
    err = latent_nmse(Ze, Zs, Z)
    res['ml_nmse_max'] = float(err.max())
    res['ml_frac_above_1e-3'] = float(np.mean(err > 1e-3))
    err_gp = latent_nmse(model.encode(Ys, 'gp'), Zs, Z)
    res['gp_nmse_median'] = float(np.median(err_gp))
    res['gp_frac_above_1e-3'] = float(np.mean(err_gp > 1e-3))
    res['n_test'] = n_acc
    if g is not None:
        Yn = model._normalise_new(Ys)
        _, t1 = wall(lambda: quiet(lambda: g.infer_newX(Yn[:1])))
        t1s = [t1]
        for i in range(1 if quick else 2):
            _, t = wall(lambda: quiet(lambda: g.infer_newX(Yn[i + 1:i + 2])))
            t1s.append(t)
        res['gpy_infer_one_ms'] = float(np.median(t1s)) * 1e3
        nb = 20 if quick else 100
        out, tb = wall(lambda: quiet(lambda: g.infer_newX(Yn[:nb])))
        res['gpy_infer_batch_ms_per_posture'] = tb * 1e3 / nb
        Xg = np.asarray(out[0])
        err_g = latent_nmse(Xg, Zs[:nb], Z)
        res['gpy_nmse_max'] = float(err_g.max())
        res['gpy_frac_above_1e-3'] = float(np.mean(err_g > 1e-3))
        res['gpy_n_test'] = nb
        res['gp_one_speedup'] = res['gpy_infer_one_ms'] * 1e3 / res['gp_one_us']
        res['ml_one_speedup'] = res['gpy_infer_one_ms'] / res['ml_one_ms']
        res['ml_batch_speedup'] = res['gpy_infer_batch_ms_per_posture'] / \
            res['ml_batch100_ms_per_posture']
    return res


def bench_scaling(sizes, gpy_max_n):
    """Section 5: one objective + gradient evaluation against N."""
    rows = []
    for N in sizes:
        rng = np.random.default_rng(N)
        Zt = rng.standard_normal((N, 2))
        Y = np.column_stack([np.sin(Zt @ rng.standard_normal(2)) for _ in range(10)])
        Y += 0.01 * rng.standard_normal(Y.shape)
        Yn = (Y - Y.mean(0)) / Y.std(0)
        m = ours(Zt).fit(Yn, max_iter=0)
        x = m._pack(m._latent_params, m.kernel_.to_log())
        number = max(1, int(200 / (N / 100) ** 3)) if N <= 500 else 1
        row = {'N': N, 'ours_ms': best_time(lambda: m._fun(x), number, 3) * 1e3}
        if GPy is not None and N <= gpy_max_n:
            g = quiet(lambda: gpy_model(Yn, Zt))
            xo = g.optimizer_array.copy()
            row['gpy_ms'] = best_time(lambda: g._objective_grads(xo), max(1, number // 4),
                                      3) * 1e3
            row['speedup'] = row['gpy_ms'] / row['ours_ms']
        rows.append(row)
    for a, b in zip(rows, rows[1:]):
        b['ours_exponent'] = float(np.log(b['ours_ms'] / a['ours_ms']) / np.log(b['N'] / a['N']))
    return rows


def child_fit():
    """Subprocess mode: time the bimanual fit under the inherited threading."""
    Yn = bimanual_data()
    Z0 = initialise('pca', Yn, 2)
    ours(Z0).fit(Yn, max_iter=20)
    _, t = wall(lambda: ours(Z0).fit(Yn, max_iter=500, max_fun=500))
    out = {'ours_fit_s': t}
    if GPy is not None:
        g = quiet(lambda: gpy_model(Yn, Z0))
        _, tg = wall(lambda: quiet(lambda: g.optimize('lbfgsb', max_iters=500)))
        out['gpy_fit_s'] = tg
    print(json.dumps(out))


def bench_threads():
    """Section 6: default BLAS threading vs one thread, in subprocesses."""
    res = {}
    for label in ('default', 'single'):
        env = dict(os.environ)
        for var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
            env.pop(var, None)
            if label == 'single':
                env[var] = '1'
        out = subprocess.run([sys.executable, os.path.abspath(__file__), '--child-fit'],
                             env=env, capture_output=True, text=True, timeout=600)
        try:
            res[label] = json.loads(out.stdout.strip().splitlines()[-1])
        except (ValueError, IndexError):
            res[label] = {'error': out.stderr[-500:]}
    res['cpu_count'] = os.cpu_count()
    return res


def print_table(r):
    """Print the readable summary."""
    def fmt(x, spec='.3g'):
        return '-' if x is None else format(x, spec)

    print(f"GPy {r['gpy_version']}, threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    print('\n== likelihood agreement and 500-evaluation fit (no latent prior)')
    print(f"{'data':<12}{'LL ours':>14}{'LL GPy':>14}{'rel diff':>10}{'fit ours s':>12}"
          f"{'fit GPy s':>11}{'speedup':>9}{'final ours':>12}{'final GPy':>12}")
    for name in ('bimanual', 'synthetic'):
        d = r['fit'][name]
        print(f"{name:<12}{fmt(d['ours_ll_init'], '.6f'):>14}"
              f"{fmt(d.get('gpy_ll_init'), '.6f'):>14}{fmt(d.get('ll_rel_diff'), '.1e'):>10}"
              f"{fmt(d['ours_fit_s']):>12}{fmt(d.get('gpy_fit_s')):>11}"
              f"{fmt(d.get('fit_speedup'), '.1f'):>9}{fmt(d['ours_ll_final'], '.1f'):>12}"
              f"{fmt(d.get('gpy_ll_final'), '.1f'):>12}")
    print("\n== time to GPy's final log-likelihood (a full fit stopped after k evaluations)")
    for name in ('bimanual', 'synthetic'):
        d = r['fit'][name]
        if d.get('to_gpy_ll_n_fev') is not None:
            print(f"{name:<12}k = {d['to_gpy_ll_n_fev']:>4} evaluations, "
                  f"{fmt(1e3 * d['to_gpy_ll_s'])} ms, LL {fmt(d['to_gpy_ll_final'], '.1f')} "
                  f">= {fmt(d['gpy_ll_final'], '.1f')}: {d['to_gpy_ll_reached']}; "
                  f"GPy {fmt(d['gpy_fit_s'])} s -> {fmt(d.get('to_gpy_ll_speedup'), '.1f')}x")
    d = r['decode']
    print('\n== decode (bimanual model)          ours        GPy   speedup')
    print(f"one point (us)              {fmt(d['ours_one_us']):>10} {fmt(d.get('gpy_one_us')):>10}"
          f" {fmt(d.get('one_speedup'), '.1f'):>9}")
    print(f"batch 1000 (us / point)     {fmt(d['ours_batch1000_us_per_point']):>10} "
          f"{fmt(d.get('gpy_batch1000_us_per_point')):>10} "
          f"{fmt(d.get('batch_speedup'), '.1f'):>9}")
    print(f"decode_with_grad (us)       {fmt(d['ours_with_grad_us']):>10}")
    e = r['encode']
    print('\n== encode (bimanual model)      ours gp    ours ml   GPy infer_newX')
    print(f"one posture                {fmt(e['gp_one_us']):>8} us {fmt(e['ml_one_ms']):>7} ms "
          f"{fmt(e.get('gpy_infer_one_ms')):>9} ms")
    print(f"batch (per posture)        {fmt(e['gp_batch100_us_per_posture']):>8} us "
          f"{fmt(e['ml_batch100_ms_per_posture']):>7} ms "
          f"{fmt(e.get('gpy_infer_batch_ms_per_posture')):>9} ms")
    print(f"latent nMSE max             {fmt(e.get('gp_nmse_median')):>8}*   "
          f"{fmt(e['ml_nmse_max']):>7}    {fmt(e.get('gpy_nmse_max')):>9}")
    print(f"fraction nMSE > 1e-3        {fmt(e['gp_frac_above_1e-3']):>8}    "
          f"{fmt(e['ml_frac_above_1e-3']):>7}    {fmt(e.get('gpy_frac_above_1e-3')):>9}")
    print('  (* gp: median; ml over', e['n_test'], 'samples, GPy over', e.get('gpy_n_test'), ')')
    print('\n== one objective + gradient evaluation vs N (ms)')
    for row in r['scaling']:
        print(f"N={row['N']:>5}  ours {fmt(row['ours_ms']):>8}  GPy {fmt(row.get('gpy_ms')):>8}"
              f"  speedup {fmt(row.get('speedup'), '.1f'):>6}"
              f"  exponent {fmt(row.get('ours_exponent'), '.2f'):>5}")
    t = r.get('threads')
    if t:
        print('\n== bimanual 500-evaluation fit (s), default threads vs single thread '
              f"({t['cpu_count']} CPUs)")
        for label in ('default', 'single'):
            x = t[label]
            print(f"{label:<8} ours {fmt(x.get('ours_fit_s')):>8}  "
                  f"GPy {fmt(x.get('gpy_fit_s')):>8}")


def main(argv=None):
    """Run the benchmark and print / write its figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--json', help='write the figures to this JSON file')
    ap.add_argument('--quick', action='store_true', help='reduced run')
    ap.add_argument('--no-threads', action='store_true', help='skip the threads section')
    ap.add_argument('--child-fit', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_fit:
        child_fit()
        return 0
    rng = np.random.default_rng(0)
    r = {'gpy_version': GPy_VERSION, 'quick': args.quick}
    repeats = 1 if args.quick else 3
    Yb = bimanual_data()
    Ys, _ = synthetic_data()
    r['fit'] = {'bimanual': bench_agreement_and_fit('bimanual', Yb, repeats),
                'synthetic': bench_agreement_and_fit('synthetic', Ys, repeats)}
    model = GPLVM(2, init='pca', seed=0).fit(make_bimanual_Y(), max_iter=500)
    g = quiet(lambda: gpy_from_ours(model)) if GPy is not None else None
    r['decode'] = bench_decode(model, g, rng)
    r['encode'] = bench_encode(model, g, rng, args.quick)
    sizes = (100, 200, 500) if args.quick else (100, 200, 500, 1000, 2000)
    r['scaling'] = bench_scaling(sizes, 500 if args.quick else 1000)
    if not args.no_threads:
        r['threads'] = bench_threads()
    print_table(r)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(r, f, indent=2)
    return 0


def make_bimanual_Y():
    """Return the raw 123 bimanual_arms postures (N, 4) rad."""
    from latent_control.demonstrations import make_demonstrations
    return make_demonstrations('bimanual_arms').Y


if __name__ == '__main__':
    sys.exit(main())
