"""
Benchmark latent_control.dmp.DMP against movement_primitives 0.9.1 in the same run.

Both learn a smooth 2-D demonstration of 100 samples over 1 s with 40 basis
functions per dimension (a_v = 25, b_v = 25/4 in both). Measured: learning
(``fit`` / ``imitate``; latent_control caches the linear map from samples to
weights per sample-time grid, so the first fit on a new grid is reported too), an
open-loop rollout at the demonstration's sampling
(100 samples) and over 1,000 steps (``rollout`` / ``open_loop``), one closed-loop
``step``, and the reproduction RMSE on the demonstration (movement_primitives with
its default RK4 step and with Euler). Prints a table and the ratios
(movement_primitives / latent_control, > 1 means latent_control is faster);
``--json PATH`` writes the figures. movement_primitives is a benchmark-only
dependency (``pip install movement_primitives==0.9.1 pytransform3d``); without it
only latent_control is measured.
"""

import argparse
import json
import os
import sys
import timeit

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

from latent_control.dmp import _FIT_MAPS, _SEEN_GRIDS, DMP  # noqa: E402
import numpy as np  # noqa: E402


def curve(t):
    """Return the smooth 2-D benchmark curve at times t (M,) s: shape (M, 2)."""
    t = np.asarray(t, dtype=float)
    return np.c_[0.5 * np.sin(np.pi * t) + t, 0.3 * np.cos(1.5 * np.pi * t) - t ** 2]


def demo(n=100):
    """Return the benchmark demonstration: t (n,) s and Y (n, 2)."""
    t = np.linspace(0.0, 1.0, n)
    return t, curve(t)


def best_seconds(fn, number, repeat=7):
    """Return the best mean time of ``fn`` in seconds over ``repeat`` runs of ``number``."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def rmse(a, b):
    """Root mean squared error over all elements."""
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def bench_ours(t, Y):
    """Measure latent_control.dmp.DMP."""
    def cold_fit():
        _FIT_MAPS.clear()
        _SEEN_GRIDS.clear()
        return DMP(n_basis=40).fit(t, Y)

    res = {'fit_cold_ms': 1e3 * best_seconds(cold_fit, 20)}
    dmp = DMP(n_basis=40).fit(t, Y)
    res.update({
        'fit_ms': 1e3 * best_seconds(lambda: DMP(n_basis=40).fit(t, Y), 200),
        'rollout_100_ms': 1e3 * best_seconds(lambda: dmp.rollout(), 200),
        'rollout_1000_ms': 1e3 * best_seconds(lambda: dmp.rollout(n_steps=1001), 100),
        'rmse': rmse(dmp.rollout(), Y),
    })

    def run_steps():
        dmp.reset()
        for _ in range(1000):
            dmp.step(0.001)
    res['step_us'] = 1e6 * best_seconds(run_steps, 1) / 1000
    return res


def bench_mp(t, Y):
    """Measure movement_primitives.dmp.DMP, or return None if it is not installed."""
    try:
        import movement_primitives
        from movement_primitives.dmp import DMP as MpDMP
    except ImportError:
        return None

    def make(dt=t[1] - t[0]):
        dmp = MpDMP(n_dims=2, execution_time=1.0, dt=dt, n_weights_per_dim=40)
        dmp.imitate(t, Y)
        return dmp

    dmp = make()
    res = {
        'version': movement_primitives.__version__
        if hasattr(movement_primitives, '__version__') else '0.9.1',
        'fit_ms': 1e3 * best_seconds(lambda: make(), 50),
        'rollout_100_ms': 1e3 * best_seconds(lambda: dmp.open_loop(), 20),
    }
    fine = make(dt=0.001)
    res['rollout_1000_ms'] = 1e3 * best_seconds(lambda: fine.open_loop(), 5)
    for key, fn in (('rmse_rk4', 'rk4'), ('rmse_euler', 'euler'), ('rmse', 'rk4-cython')):
        times, out = dmp.open_loop(step_function=fn)  # compared at its own sample times
        keep = times <= 1.0 + 1e-9
        res[key] = rmse(out[keep], curve(times[keep]))

    def run_steps():
        fine.reset()
        y, yd = fine.start_y.copy(), np.zeros(2)
        for _ in range(1000):
            y, yd = fine.step(y, yd)
    res['step_us'] = 1e6 * best_seconds(run_steps, 1, repeat=5) / 1000
    return res


def main(argv=None):
    """Run the benchmark, print the table, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--json', help='write the figures to this JSON file')
    args = parser.parse_args(argv)
    t, Y = demo()
    ours = bench_ours(t, Y)
    theirs = bench_mp(t, Y)
    theirs_cold = None if theirs is None else dict(theirs, fit_cold_ms=theirs['fit_ms'])
    rows = [('fit / imitate [ms]', 'fit_ms'),
            ('first fit on a new grid [ms]', 'fit_cold_ms'),
            ('rollout 100 samples [ms]', 'rollout_100_ms'),
            ('rollout 1000 steps [ms]', 'rollout_1000_ms'),
            ('one step [us]', 'step_us'),
            ('reproduction RMSE', 'rmse')]
    result = {'latent_control': ours, 'movement_primitives': theirs, 'ratios': {}}
    print(f'{"measure":28s} {"latent_control":>15s} {"movement_prim.":>15s} {"ratio":>8s}')
    for label, key in rows:
        other = '' if theirs is None else f'{theirs_cold[key]:15.4g}'
        ratio = ''
        if theirs is not None:
            result['ratios'][key] = theirs_cold[key] / ours[key]
            ratio = f'{result["ratios"][key]:8.1f}'
        print(f'{label:28s} {ours[key]:15.4g} {other:>15s} {ratio:>8s}')
    if theirs is not None:
        print(f'movement_primitives RMSE with rk4: {theirs["rmse_rk4"]:.4g}, '
              f'euler: {theirs["rmse_euler"]:.4g}')
    targets = {'fit_ms': 1.0, 'fit_cold_ms': 1.0, 'rollout_1000_ms': 5.0, 'step_us': 10.0,
               'rmse': 0.002}
    result['targets_met'] = {k: ours[k] < v for k, v in targets.items()}
    met = ', '.join(f'{k} < {targets[k]}: {v}' for k, v in result['targets_met'].items())
    print('targets met: ' + met)
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(result, handle, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
