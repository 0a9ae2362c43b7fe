"""The RL experiment subcommands: CLI wiring, JSON contract, value-file round trip."""

import json

from latent_control.experiments import cli
from latent_control.experiments.rl import constraint_kept, fit_models
from latent_control.rl import make_task, train_td0, ValueFunction
import numpy as np
import pytest


@pytest.mark.parametrize('command,learners', [
    ('rl-bimanual-hands', ['gplvm', 'full']),
    ('rl-bimanual-arms', ['gplvm', 'pca']),
    ('rl-lwr-plane', ['gplvm', 'pca']),
])
def test_subcommand_json_contract(tmp_path, capsys, command, learners):
    out = tmp_path / 'r.json'
    rc = cli.main([command, '--quick', '--trials', '2', '--episodes', '3', '--steps', '20',
                   '--eval-starts', '4', '--gplvm-iters', '5', '--jobs', '1',
                   '--json', str(out)])
    assert rc == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert sorted(result['results']) == sorted(learners)
    for name in learners:
        r = result['results'][name]
        assert 0.0 <= r['success_rate'] <= 1.0
        assert len(r['reward_curve']) == 3          # block 1 for 3 episodes
        assert np.all(np.isfinite(r['reward_curve']))
        assert r['evaluation']['n_starts'] == 4
    assert result['seconds'] > 0
    assert result['settings']['episodes'] == 5000       # the thesis default, reported


def test_constraint_kept_gplvm_beats_pca_on_arms():
    """Table 5.3 direction: the GPLVM latent space keeps the hands together far more."""
    task = make_task('bimanual_arms')
    models = fit_models(task, ['gplvm', 'pca'], seed=0, gplvm_iters=60)
    g = constraint_kept(task, models['gplvm'], n=400)
    p = constraint_kept(task, models['pca'], n=400)
    assert g > p + 0.2
    assert p < 0.2


def test_value_function_with_gplvm_model_file(tmp_path):
    from latent_control.gplvm import GPLVM
    from latent_control.rl.value_file import load_with_model
    task = make_task('bimanual_hands')
    model = GPLVM(2, seed=0).fit(task.Y[:50], max_iter=10)
    mpath = tmp_path / 'model.npz'
    model.save(mpath)
    res = train_td0(model, task, episodes=2, steps=10, trials=1, eval_starts=2, eval_steps=2)
    vf = res.value_functions[0]
    vpath = tmp_path / 'vf.npz'
    vf.save(vpath, model_path=mpath)
    back, model2 = load_with_model(vpath)
    S = np.random.default_rng(0).normal(size=(5, 2))
    np.testing.assert_allclose(back.value(S), vf.value(S))
    np.testing.assert_allclose(model2.decode(S)[0], model.decode(S)[0])
    assert back.meta['learner'] == 'GPLVM' and back.meta['task'] == 'bimanual_hands'
    assert isinstance(back, ValueFunction)
