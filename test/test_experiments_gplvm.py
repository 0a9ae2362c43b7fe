"""Quick runs of the INIT experiments (table31, constraint-fraction, encoders)."""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys

from latent_control.experiments import constraints, encoders_eval, table31
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _args(**kwargs):
    base = {'quick': True, 'seed': 0, 'json': None, 'figures': None}
    base.update(kwargs)
    return argparse.Namespace(**base)


@pytest.fixture(scope='module')
def table31_quick():
    return table31.run(_args(no_optima=False))


def test_table31_quick_mds_beats_pca_and_improves_with_D(table31_quick):
    rows = {(r['lengthscale'], r['D']): r for r in table31_quick['table31']['rows']}
    low, high = rows[(1.41, 3)], rows[(1.41, 65)]
    # GPLVM-MDS error falls with D and beats PCA on high-dimensional nonlinear data
    assert high['mds_mean'] < 0.5 * low['mds_mean']
    assert high['mds_mean'] < high['pca_mean']
    assert high['mds_mean'] < 0.15                   # thesis: 0.096 at D = 65, l = 1.41
    assert high['missing_fraction'] < low['missing_fraction']
    json.dumps(table31_quick)                         # JSON-serialisable


def test_table31_quick_better_optima(table31_quick):
    summary = table31_quick['better_optima']['summary']['joint']
    assert set(summary) == {'pca', 'mds', 'isomap', 'true', 'best'}
    assert set(table31_quick['better_optima']['summary']) == {'joint', 'two-stage'}
    # before fitting, MDS and Isomap are much closer to the truth than PCA
    assert summary['mds']['max_procrustes_before'] < summary['pca']['max_procrustes_before']
    assert summary['isomap']['max_procrustes_before'] < \
        summary['pca']['max_procrustes_before']
    # and a much higher likelihood at the start (thesis Fig. 3.12)
    assert summary['mds']['loglik_before_mean'] > summary['pca']['loglik_before_mean'] + 1000
    assert summary['isomap']['loglik_before_mean'] > summary['pca']['loglik_before_mean']
    assert summary['true']['min_ratio_to_true'] == 1.0
    # 'best' keeps the highest likelihood of the non-true starts
    assert summary['best']['loglik_mean'] >= \
        max(summary[m]['loglik_mean'] for m in ('pca', 'mds', 'isomap')) - 1e-6


def test_better_optima_rejects_unknown_protocol():
    with pytest.raises(ValueError, match='protocols'):
        table31.better_optima(seeds=(0,), protocols=('annealed',))


def test_synthetic_data_has_gplvm_covariance():
    rng = np.random.default_rng(0)
    Z = rng.standard_normal((20, 2))
    Y = table31.synthetic_gplvm_data(Z, 4000, 1.41, rng)
    d2 = np.sum((Z[:, None] - Z[None]) ** 2, -1)
    K = np.exp(-d2 / (2 * 1.41 ** 2))
    # Y Y^T / D estimates K with std about sqrt(2 / D) (thesis eq. 3.18)
    assert np.max(np.abs(Y @ Y.T / 4000 - K)) < 0.12


@pytest.mark.slow
def test_constraint_fraction_quick():
    out = constraints.run(_args(tasks='bimanual_arms,lwr_plane'))
    for task in ('bimanual_arms', 'lwr_plane'):
        kept = out['tasks'][task]['percent_kept']
        assert kept['pca']['mean'] <= 10.0            # thesis: 4.9 % and 0.9 %
        assert kept['gplvm']['mean'] >= 55.0          # thesis: 61.0 % and 68.2 %
        rmse = out['tasks'][task]['rmse_x100']
        # typical postures are reconstructed far better through the GPLVM (ml encoder)
        assert rmse['gplvm[ml]']['median_posture'] < 0.5 * rmse['pca[linear]']['median_posture']
        assert set(rmse) == {'pca[linear]', 'gplvm[ml]', 'gplvm[gp]'}
    json.dumps(out)


def test_constraint_fraction_rejects_unknown_task():
    with pytest.raises(ValueError, match='tasks'):
        constraints.run(_args(tasks='bimanual_hands'))


@pytest.mark.slow
def test_encoders_quick_ml_most_accurate_gp_continuous():
    out = encoders_eval.run(_args(tasks='bimanual_arms,lwr_plane'))
    for task, res in out['tasks'].items():
        enc = res['encoders']
        fractions = {m: r['fraction_above'] for m, r in enc.items()}
        assert fractions['ml'] <= min(fractions.values()), task
        # gp: no jump along lines in data space beyond a few median steps
        assert enc['gp']['max_over_median'] < 5.0, task
        assert enc['gp']['max_jump'] < 0.1, task
        # every encoder reports its largest jump (ml may jump, thesis 5.3.4)
        assert all(np.isfinite(r['max_jump']) for r in enc.values())
    json.dumps(out)


def test_latent_nmse_definition():
    Z = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]])   # var 1 per dim
    err = encoders_eval.latent_nmse(Z + [0.1, 0.0], Z, Z)
    np.testing.assert_allclose(err, 0.005)


def test_console_script_table31(tmp_path):
    exe = ROOT / '.venv' / 'bin' / 'latent-control-experiment'
    if not exe.exists():
        pytest.skip('console script not installed')
    env = dict(os.environ, OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1',
               MKL_NUM_THREADS='1')
    out = tmp_path / 'table31.json'
    proc = subprocess.run([str(exe), 'table31', '--quick', '--no-optima', '--json', str(out)],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout)
    written = json.loads(out.read_text())
    assert printed['experiment'] == written['experiment'] == 'table31'
    assert 'better_optima' not in written
    assert len(written['table31']['rows']) == 2


def test_figures_written(tmp_path):
    pytest.importorskip('matplotlib')
    res = table31.run(_args(no_optima=True, figures=str(tmp_path)))
    assert res['figures'] and all(Path(p).exists() for p in res['figures'])


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
