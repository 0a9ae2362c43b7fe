"""Tests of the RL environment (Fig. 5.6 step), terminations, tasks and training."""

from latent_control.rl import IdentityModel, make_task, train_td0
from latent_control.rl.environment import fast_decoder, LatentEnv, REASONS
from latent_control.rl.training import evaluate_greedy, infeasible_centres, make_learner
import numpy as np
import pytest


class HandsLatent:
    """A perfect 2-D latent model of the hands task: z -> (z, z + (0.1, 0))."""

    def __init__(self, var_scale=0.0):
        rng = np.random.default_rng(0)
        self.latent_ = rng.uniform([-0.5, -0.5], [1.4, 1.5], (200, 2))
        self.var_scale = var_scale
        self.encoded = 0

    def decode(self, Z):
        Z = np.asarray(Z, float)
        var = self.var_scale * ((Z - 0.5) ** 2).sum(axis=1)
        return np.concatenate([Z, Z + [0.1, 0.0]], axis=1), var

    def encode(self, Y, method='gp'):
        self.encoded += 1
        return np.asarray(Y, float)[:, :2]


@pytest.fixture(scope='module')
def hands():
    return make_task('bimanual_hands')


def _env_at(env, y):
    """Learner coordinates of postures y (B, 4)."""
    return env.encode(np.atleast_2d(y))


def test_reasons_table():
    assert REASONS == {0: 'none', 1: 'obstacle', 2: 'boundary', 3: 'constraint',
                       4: 'variance'}


def test_free_step_no_termination_and_reward(hands):
    env = LatentEnv(hands, HandsLatent())
    y0 = np.array([[1.0, 1.0, 1.1, 1.0]])
    S = _env_at(env, y0)
    S_new, y, r, reason, x, cerr = env.step(S + 0.01, y0)
    assert reason[0] == 0
    np.testing.assert_allclose(S_new, S + 0.01)            # perfect tracking: z = z'
    np.testing.assert_allclose(r, np.exp(-0.75 * ((x - hands.target) ** 2).sum(1)))
    assert cerr[0] < 1e-12


def test_obstacle_terminates_with_penalty(hands):
    env = LatentEnv(hands, HandsLatent())
    y = np.array([[0.5, 0.5, 0.6, 0.5], [0.2, 0.5, 0.3, 0.5], [0.1, 0.5, 0.2, 0.5]])
    # left hand inside / ball (midpoint 0.25) on the edge / all outside
    _, _, r, reason, _, _ = env.step(_env_at(env, y), y)
    assert reason.tolist() == [1, 1, 0]
    assert r[0] == -1.0 and r[1] == -1.0 and r[2] > 0


def test_boundary_terminates(hands):
    env = LatentEnv(hands, HandsLatent())
    y = np.array([[1.0, 1.0, 1.1, 1.0]])
    S = _env_at(env, y)
    S_out = S.copy()
    S_out[0, 0] = env.upper[0] + 1e-6
    assert env.step(S_out, y)[3][0] == 2
    # the full learner: the posture leaves the state box
    full = LatentEnv(hands, IdentityModel(4, hands.robot.lower, hands.robot.upper))
    y_out = np.array([[1.45, 1.0, 1.55, 1.0]])
    assert full.step(y_out, y_out)[3][0] == 2


def test_constraint_terminates_full_learner(hands):
    full = LatentEnv(hands, IdentityModel(4, hands.robot.lower, hands.robot.upper))
    y = np.array([[1.0, 1.0, 1.1, 1.0], [1.0, 1.0, 1.14, 1.0], [1.0, 1.0, 1.16, 1.0]])
    _, _, r, reason, _, cerr = full.step(y, y)
    np.testing.assert_allclose(cerr, [0.0, 0.04, 0.06], atol=1e-12)
    assert reason.tolist() == [0, 0, 3]
    assert r[2] == -1.0


def test_variance_threshold_terminates(hands):
    # stub variance |z - 0.5|^2: 0.1 and 0.18 on either side of the threshold 0.15
    y = np.array([[0.8, 0.6, 0.9, 0.6], [0.8, 0.8, 0.9, 0.8]])
    task = hands.with_settings(variance_threshold=0.15, obstacles=[])
    env = LatentEnv(task, HandsLatent(var_scale=1.0))
    _, _, r, reason, _, _ = env.step(_env_at(env, y), y)
    assert reason.tolist() == [0, 4]
    assert r[1] == -1.0
    # without a threshold the same state continues
    env = LatentEnv(hands.with_settings(obstacles=[]), HandsLatent(var_scale=1.0))
    assert env.step(_env_at(env, y), y)[3].tolist() == [0, 0]


def test_first_order_tracking_and_encode(hands):
    model = HandsLatent()
    env = LatentEnv(hands, model, tracking='first_order', tau=0.1, noise_std=0.0)
    y_prev = np.array([[1.0, 1.0, 1.1, 1.0]])
    S_cmd = _env_at(env, y_prev + 0.02)
    rng = np.random.default_rng(0)
    S_new, y, _, reason, _, _ = env.step(S_cmd, y_prev, rng)
    k = np.exp(-hands.dt / 0.1)
    np.testing.assert_allclose(y, (y_prev + 0.02) + (y_prev - (y_prev + 0.02)) * k)
    assert model.encoded >= 1
    np.testing.assert_allclose(S_new, env.encode(y))
    with pytest.raises(ValueError, match='rng'):
        env.step(S_cmd, y_prev)
    with pytest.raises(ValueError, match='tracking'):
        LatentEnv(hands, model, tracking='pd')


def test_starts(hands):
    env = LatentEnv(hands, HandsLatent())
    rng = np.random.default_rng(1)
    S, y = env.sample_starts(200, rng)
    assert S.shape == (200, 2) and y.shape == (200, 4)
    left = y[:, :2]
    assert abs(left.mean(0) - 1.0).max() < 0.03 and abs(left.std(0) - 0.1).max() < 0.02
    assert not hands.in_obstacle(hands.effectors(y)).any()
    # uniform latent starts are rejected until feasible
    env2 = LatentEnv(hands.with_settings(start='latent_uniform'), HandsLatent())
    S2, y2 = env2.sample_starts(300, rng)
    _, reason, _, _ = env2.evaluate(S2, y2, np.zeros(300))
    assert np.all(reason == 0)
    assert S2.min(0).min() < -1.3 and S2.max(0).max() > 1.3     # spread over the box


def test_fast_decoder_matches_gplvm(hands):
    from latent_control.gplvm import GPLVM
    model = GPLVM(2, seed=0).fit(hands.Y[:60], max_iter=20)
    f = fast_decoder(model)
    assert f is not None
    Z = np.random.default_rng(0).normal(size=(30, 2))
    m0, v0 = model.decode(Z)
    m1, v1 = f(Z)
    np.testing.assert_allclose(m1, m0, atol=1e-9)
    np.testing.assert_allclose(v1, v0, atol=1e-6)
    assert fast_decoder(HandsLatent()) is None


@pytest.mark.parametrize('name', ['bimanual_hands', 'bimanual_arms', 'lwr_plane'])
def test_tasks_settings(name):
    task = make_task(name)
    assert task.Y.shape[0] == {'bimanual_hands': 200, 'bimanual_arms': 123,
                               'lwr_plane': 100}[name]
    if name == 'bimanual_hands':
        assert (task.alpha, task.gamma, task.beta, task.dt, task.theta) == \
            (0.9, 0.95, 10.0, 0.1, 0.75)
        assert (task.episodes, task.steps, task.diagonals) == (5000, 500, False)
    else:
        # alpha 0.4 on the arms task: measured (see latent_control.rl.tasks)
        assert (task.alpha, task.gamma, task.beta, task.dt) == \
            (0.4 if name == 'bimanual_arms' else 0.8, 0.99, 20.0, 0.05)
        assert task.theta == (0.35 if name == 'bimanual_arms' else 4.0)
        assert (task.episodes, task.steps, task.diagonals) == (5000, 1000, True)
    # the terminal-point update (measured, latent_control.rl.tasks): every reason on the
    # hands task, none on the others
    expected = {'bimanual_hands': ('obstacle', 'boundary', 'constraint', 'variance')}.get(
        name, ())
    assert task.terminal_update == expected
    assert task.settings()['terminal_update'] == list(task.terminal_update)
    # the box look-ahead rule, infeasible initial weights and the decaying learning rate
    # (measured, latent_control.rl.tasks): on the arms task only
    arms = name == 'bimanual_arms'
    assert (task.lookahead_box, task.init_infeasible) == (arms, arms)
    assert task.alpha_tau == (500.0 if arms else None)
    assert task.settings()['alpha_tau'] == task.alpha_tau
    # the latent action and the initial weights' spread (measured, latent_control.rl.tasks)
    assert task.latent_action_magnitude == {'bimanual_hands': 0.3, 'bimanual_arms': 0.3}.get(name)
    assert task.init_spread == (1e-3 if arms else 0.1)
    assert task.settings()['init_spread'] == task.init_spread
    # the demonstrations keep the constraint and the target is one of them
    assert task.constraint_error(task.Y).max() < 1e-9
    assert task.rewards(task.target[None])[0] == pytest.approx(1.0)
    # the target posture is free of the obstacle
    if 'target_posture' in task.info:
        q = np.array(task.info['target_posture'])[None]
        assert not task.in_obstacle(task.effectors(q)).any()
    starts = task.heldout_starts(20, seed=3)
    assert starts.shape == (20, task.Y.shape[1])
    assert not task.in_obstacle(task.effectors(starts)).any()


def test_full_learner_4d_grid_and_actions(hands):
    env, grid, actions = make_learner(hands, IdentityModel(4, hands.robot.lower,
                                                           hands.robot.upper))
    assert grid.size == 20 ** 4 and actions.shape == (8, 4)
    env, grid, actions = make_learner(hands, HandsLatent())
    assert grid.size == 400 and actions.shape == (4, 2)


def test_training_learns_to_reach(hands):
    """TD(0) in a perfect latent space learns to reach the target (small, fast set-up)."""
    task = hands.with_settings(obstacles=[], action_magnitude=1.0, latent_action_magnitude=None,
                               steps=100)
    res = train_td0(HandsLatent(), task, episodes=150, trials=2, seed=0, eval_starts=20,
                    block=30)
    assert res.episode_rewards.shape == (2, 150)
    assert len(res.value_functions) == 2
    # learning: later episodes collect more reward than the first ones
    assert res.reward_curve[-1] > res.reward_curve[0] + 5
    assert res.success_rate >= 0.8
    ev = res.evaluation
    assert ev['max_constraint_error'] < 1e-9
    assert sum(ev['reasons'].values()) == 40
    # an untrained (random-weight) value function does much worse from the same starts
    res0 = train_td0(HandsLatent(), task, episodes=1, steps=1, trials=2, seed=0,
                     eval_starts=20, alpha=0.0, eval_steps=100)
    assert res0.success_rate < res.success_rate - 0.3


def test_training_with_first_order_tracking_runs(hands):
    """The driver-dynamics variant trains and evaluates (encoder called every step)."""
    model = HandsLatent()
    res = train_td0(model, hands, episodes=3, steps=30, trials=2, seed=1, eval_starts=3,
                    tracking='first_order', tau=0.05, noise_std=1e-3)
    assert res.env.tracking == 'first_order'
    assert model.encoded >= 90
    assert np.all(np.isfinite(res.episode_rewards))
    with pytest.raises(ValueError, match='unknown settings'):
        train_td0(model, hands, episodes=1, steps=1, bogus=1)


def test_terminal_update_teaches_obstacle_values(hands):
    """The terminal-point update lowers the values the look-ahead sees inside the obstacle."""
    task = hands.with_settings(latent_action_magnitude=1.0, steps=60, start_std=0.05,
                               start_mean=np.array([0.5, 0.85, 0.6, 0.85]))
    inside = np.array([[0.5, 0.7, 0.6, 0.7], [0.4, 0.72, 0.5, 0.72], [0.6, 0.73, 0.7, 0.73]])
    v = {}
    for update in (True, False):
        res = train_td0(HandsLatent(), task, episodes=40, trials=1, seed=2, eval_starts=2,
                        eval_steps=2, terminal_update=update)
        v[update] = res.value_functions[0].value(res.env.encode(inside)).mean()
    assert v[True] < v[False] - 1.0


def test_terminal_update_by_reason(hands):
    """Only the named termination reasons get the terminal-point update."""
    task = hands.with_settings(latent_action_magnitude=1.0, steps=60, start_std=0.05,
                               start_mean=np.array([0.5, 0.85, 0.6, 0.85]))
    inside = np.array([[0.5, 0.7, 0.6, 0.7], [0.4, 0.72, 0.5, 0.72], [0.6, 0.73, 0.7, 0.73]])
    v, R = {}, {}
    for update in (True, ('obstacle',), ('boundary', 'constraint', 'variance'), ()):
        res = train_td0(HandsLatent(), task, episodes=40, trials=1, seed=2, eval_starts=2,
                        eval_steps=2, terminal_update=update)
        v[update] = res.value_functions[0].value(res.env.encode(inside)).mean()
        R[update] = res.episode_rewards[0, :8]
    # the first episodes here end in the obstacle: they learn the same with the update for
    # that reason alone as with all reasons, and the same with the other reasons as without
    np.testing.assert_array_equal(R[('obstacle',)], R[True])
    np.testing.assert_array_equal(R[('boundary', 'constraint', 'variance')], R[()])
    assert not np.array_equal(R[('obstacle',)], R[()])
    assert v[('obstacle',)] < v[()] - 0.5
    # the task's own default is used when the setting is not given
    res = train_td0(HandsLatent(), task.with_settings(terminal_update=()), episodes=40,
                    trials=1, seed=2, eval_starts=2, eval_steps=2)
    assert res.value_functions[0].value(res.env.encode(inside)).mean() == pytest.approx(v[()])
    with pytest.raises(ValueError, match='terminal_update'):
        train_td0(HandsLatent(), task, episodes=1, steps=1, terminal_update=('wall',))


def test_infeasible_centres_and_initial_weights(hands):
    """Centres decoding into the obstacle start at the penalty; the others stay optimistic."""
    env, grid, _ = make_learner(hands, HandsLatent())
    bad = infeasible_centres(env, grid)
    y = env.decode(grid.centres())[0]
    in_obst = hands.in_obstacle(hands.effectors(y))
    # the perfect latent model keeps the constraint: only the obstacle (and the joint
    # limits of the robot's box) can make a centre infeasible
    assert in_obst.any() and np.all(bad[in_obst])
    assert not bad.all() and (~bad).sum() > grid.size // 2
    res = {}
    for init in (True, False):
        res[init] = train_td0(HandsLatent(), hands, episodes=1, steps=1, trials=2, seed=0,
                              eval_starts=2, eval_steps=1, alpha=0.0, init_infeasible=init)
    W = np.stack([vf.weights for vf in res[True].value_functions])
    W0 = np.stack([vf.weights for vf in res[False].value_functions])
    np.testing.assert_array_equal(W[:, bad], hands.penalty)
    np.testing.assert_array_equal(W[:, ~bad], W0[:, ~bad])
    assert W0.min() >= 1.0 / (1.0 - hands.gamma)


def test_alpha_tau_decays_the_learning_rate(hands):
    """The rate alpha / (1 + episode / tau): with a tiny tau only the first episode learns."""
    task = hands.with_settings(obstacles=[], latent_action_magnitude=1.0, steps=20)
    W = {}
    for tau, episodes in ((1e-9, 1), (1e-9, 4), (None, 1), (None, 4)):
        res = train_td0(HandsLatent(), task, episodes=episodes, trials=1, seed=0,
                        eval_starts=2, eval_steps=1, alpha_tau=tau)
        W[tau, episodes] = res.value_functions[0].weights
    np.testing.assert_allclose(W[1e-9, 4], W[1e-9, 1], atol=1e-6)
    np.testing.assert_array_equal(W[1e-9, 1], W[None, 1])
    assert np.abs(W[None, 4] - W[None, 1]).max() > 1e-2
    with pytest.raises(ValueError, match='alpha_tau'):
        train_td0(HandsLatent(), task, episodes=1, steps=1, alpha_tau=0.0)


def test_init_spread_sets_the_random_part_of_the_initial_weights(hands):
    """Weights start uniform in [1, 1 + spread) / (1 - gamma); a negative spread is refused."""
    top = 1.0 / (1.0 - hands.gamma)
    for spread in (0.1, 1e-3, 0.0):
        res = train_td0(HandsLatent(), hands, episodes=1, steps=1, trials=3, seed=0,
                        eval_starts=2, eval_steps=1, alpha=0.0, init_spread=spread,
                        init_infeasible=False)
        W = np.stack([vf.weights for vf in res.value_functions])
        assert W.min() >= top and W.max() < top * (1.0 + spread) + 1e-12
        if spread:
            # random: the trials differ and the spread is used, not just bounded
            assert W.max() - W.min() > 0.5 * spread * top
            assert not np.allclose(W[0], W[1])
        else:
            np.testing.assert_array_equal(W, top)
    with pytest.raises(ValueError, match='init_spread'):
        train_td0(HandsLatent(), hands, episodes=1, steps=1, init_spread=-0.1)


def test_box_rule_keeps_greedy_runs_inside_the_box(hands):
    """A value rising towards the box edge leads the greedy policy out unless the rule is on."""
    task = hands.with_settings(obstacles=[], latent_action_magnitude=1.0, steps=60)
    model = HandsLatent()
    # a latent box well inside the joint limits: only the box can end these runs
    model.latent_ = np.random.default_rng(0).uniform(0.0, 1.0, (200, 2))
    env, grid, actions = make_learner(task, model)
    W = 10.0 * grid.centres()[:, 0] - grid.centres()[:, 1]
    starts = np.array([[0.9, 0.4, 1.0, 0.4], [0.8, 0.2, 0.9, 0.2]])
    ev = {}
    for pen in (None, task.penalty):
        ev[pen] = evaluate_greedy(W, grid, env, actions, task, starts=starts, steps=60,
                                  box_penalty=pen)['reasons']
    assert ev[None]['boundary'] == 2
    assert ev[task.penalty]['boundary'] == 0 and ev[task.penalty]['timeout'] == 2
    # by default the task's own setting decides
    for on in (True, False):
        r = evaluate_greedy(W, grid, env, actions, task.with_settings(lookahead_box=on),
                            starts=starts, steps=60)['reasons']
        assert r == ev[task.penalty if on else None]
    res = train_td0(HandsLatent(), task, episodes=2, steps=5, trials=1, seed=0, eval_starts=2,
                    eval_steps=1, lookahead_box=True)
    assert res.value_functions[0].meta['box_penalty'] == task.penalty
    res = train_td0(HandsLatent(), task, episodes=2, steps=5, trials=1, seed=0, eval_starts=2,
                    eval_steps=1)
    assert res.value_functions[0].meta['box_penalty'] is None
