"""Unit tests of latent_control.rl: features, TD(0), soft-max policy, stencil values."""

from latent_control.rl.features import RBFGrid
from latent_control.rl.policy import axis_actions, box_lookahead, sample_actions, \
    softmax_probabilities, softmax_step
from latent_control.rl.td0 import td_error, td_update, ValueFunction
from latent_control.rl.training import _Values, block_means
import numpy as np
import pytest


# ---------------------------------------------------------------- features
@pytest.mark.parametrize('dim,n', [(1, 7), (2, 20), (3, 6), (4, 8)])
def test_features_normalised_and_match_dense(dim, n):
    rng = np.random.default_rng(dim)
    grid = RBFGrid(-np.ones(dim), 2 * np.ones(dim), n)
    X = rng.uniform(-1.2, 2.2, (50, dim))
    idx, val = grid.active(X)
    np.testing.assert_allclose(val.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(val >= 0)
    # rows have unique indices inside the grid
    assert idx.min() >= 0 and idx.max() < grid.size
    assert all(np.unique(r).size == r.size for r in idx)
    # exact (untruncated) features: window covering the grid equals the dense formula
    exact = RBFGrid(-np.ones(dim), 2 * np.ones(dim), n, window=n)
    Xin = np.clip(X, -1, 2)
    np.testing.assert_allclose(exact.to_sparse_dense(Xin), exact.dense(Xin), atol=1e-12)
    # truncated features are close to the exact ones
    assert np.abs(grid.to_sparse_dense(Xin) - exact.dense(Xin)).max() < 0.02


def test_features_dense_formula_by_hand():
    grid = RBFGrid([0.0], [1.0], 3, width=0.5, window=3)
    x = 0.3
    c = np.array([0.0, 0.5, 1.0])
    k = np.exp(-(x - c) ** 2 / (2 * 0.25 ** 2))
    np.testing.assert_allclose(grid.dense([[x]])[0], k / k.sum())


def test_features_separable_equals_product():
    grid = RBFGrid([0.0, 0.0], [1.0, 2.0], [5, 9], window=100)
    x = np.array([[0.37, 1.21]])
    g1 = RBFGrid([0.0], [1.0], 5, window=5).dense(x[:, :1])[0]
    g2 = RBFGrid([0.0], [2.0], 9, window=9).dense(x[:, 1:])[0]
    np.testing.assert_allclose(grid.dense(x)[0], np.outer(g1, g2).ravel(), atol=1e-12)


def test_features_bad_input():
    with pytest.raises(ValueError, match='lower and upper'):
        RBFGrid([0, 0], [1], 5)
    with pytest.raises(ValueError, match='n must be'):
        RBFGrid([0], [1], 1)
    grid = RBFGrid([0, 0], [1, 1], 5)
    with pytest.raises(ValueError, match=r'\(N, 2\)'):
        grid.active(np.zeros((3, 3)))


@pytest.mark.parametrize('dim,diag', [(1, False), (2, False), (2, True), (3, True), (4, False)])
def test_stencil_lookahead_equals_direct_evaluation(dim, diag):
    rng = np.random.default_rng(10 + dim)
    grid = RBFGrid(-np.ones(dim), np.ones(dim), 10)
    actions = axis_actions(dim, 0.1, diagonals=diag)
    vals = _Values(grid, actions, 0.5)
    assert vals.stencil
    B = 7
    W = rng.standard_normal((B, grid.size))
    Wf = W.reshape(-1)
    rowoff = np.arange(B) * grid.size
    S = rng.uniform(-1.05, 1.05, (B, dim))
    S[0] = -1.0                        # on the box corner
    qv, v, _ = vals.lookahead(Wf, rowoff, S)
    for b in range(B):
        vf = ValueFunction(grid, W[b])
        np.testing.assert_allclose(qv[b], vf.value(S[b] + 0.5 * actions), atol=1e-12)
        np.testing.assert_allclose(v[b], vf.value(S[b]), atol=1e-12)
    # the generic path gives the same
    vals.stencil = False
    qv2, v2, _ = vals.lookahead(Wf, rowoff, S)
    np.testing.assert_allclose(qv2, qv, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)


@pytest.mark.parametrize('dim', [1, 2, 4])
def test_stencil_update_equals_td_update(dim):
    rng = np.random.default_rng(dim)
    grid = RBFGrid(-np.ones(dim), np.ones(dim), 10)
    vals = _Values(grid, axis_actions(dim, 0.1), 0.5)
    B = 5
    W = rng.standard_normal((B, grid.size))
    W2 = W.copy()
    S = rng.uniform(-1, 1, (B, dim))
    step = rng.standard_normal(B)
    _, _, state = vals.lookahead(W.reshape(-1), np.arange(B) * grid.size, S)
    vals.update(W.reshape(-1), state, step, np.arange(B) * grid.size, S)
    idx, val = grid.active(S)
    td_update(W2, idx, val, step, 1.0)
    np.testing.assert_allclose(W, W2, atol=1e-12)


# -------------------------------------------------------------------- TD(0)
def test_td0_chain_converges_to_closed_form():
    """Deterministic 5-state chain with one-hot features: V = (I - gamma P)^-1 r."""
    n, gamma, alpha = 5, 0.9, 0.5
    # states 0..4; from s go to s+1; state 4 goes to the terminal state with reward 1
    r = np.array([0.1, 0.0, 0.2, 0.0, 1.0])
    W = np.zeros((1, n))
    for _ in range(400):
        for s in range(n):
            terminal = np.array([s == n - 1])
            v = W[:, s]
            v_next = W[:, s + 1] if s < n - 1 else np.zeros(1)
            delta = td_error(np.array([r[s]]), v, v_next, gamma, terminal)
            td_update(W, np.array([[s]]), np.array([[1.0]]), delta, alpha)
    P = np.eye(n, k=1)
    expected = np.linalg.solve(np.eye(n) - gamma * P, r)
    np.testing.assert_allclose(W[0], expected, atol=1e-10)


def test_td0_rbf_chain_converges_to_closed_form():
    """RBF features on a 1-D grid at the centres: TD fixed point A w = b (linear TD)."""
    grid = RBFGrid([0.0], [1.0], 6, width=0.6)
    X = np.linspace(0, 1, 6)[:, None]
    idx, val = grid.active(X)
    Phi = grid.to_sparse_dense(X)
    gamma, alpha = 0.8, 0.3
    r = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    W = np.zeros((1, grid.size))
    for _ in range(3000):
        for s in range(6):
            term = s == 5
            v = Phi[s] @ W[0]
            v_next = 0.0 if term else Phi[s + 1] @ W[0]
            delta = td_error(np.array([r[s]]), np.array([v]), np.array([v_next]), gamma,
                             np.array([term]))
            td_update(W, idx[s:s + 1], val[s:s + 1], delta, alpha)
    # fixed point of linear TD(0) for uniform state visits
    Pn = np.vstack([Phi[1:], np.zeros((1, 6))])
    A = Phi.T @ (Phi - gamma * Pn)
    w = np.linalg.solve(A, Phi.T @ r)
    np.testing.assert_allclose(W[0], w, atol=1e-6)


def test_td_update_mask_and_batch():
    W = np.zeros((3, 4))
    idx = np.array([[0, 1], [1, 2], [2, 3]])
    val = np.array([[0.5, 0.5], [0.25, 0.75], [1.0, 0.0]])
    td_update(W, idx, val, np.array([1.0, 2.0, 3.0]), 0.5, mask=np.array([True, False, True]))
    np.testing.assert_allclose(W, [[0.25, 0.25, 0, 0], [0, 0, 0, 0], [0, 0, 1.5, 0]])


def test_td_error_terminal_no_bootstrap():
    d = td_error(np.array([1.0, 1.0]), np.array([0.5, 0.5]), np.array([2.0, 2.0]), 0.9,
                 np.array([False, True]))
    np.testing.assert_allclose(d, [1.0 + 1.8 - 0.5, 0.5])


# ------------------------------------------------------------------- policy
def test_softmax_probabilities_match_formula():
    q = np.array([[0.1, 0.5, -0.2, 0.3]])
    beta = 10.0
    e = np.exp(beta * q[0])
    np.testing.assert_allclose(softmax_probabilities(q, beta)[0], e / e.sum(), rtol=1e-12)
    # huge values stay finite
    p = softmax_probabilities(np.array([[1000.0, 1001.0]]), 20.0)
    assert np.all(np.isfinite(p)) and abs(p.sum() - 1) < 1e-12


def test_sample_actions_frequencies():
    rng = np.random.default_rng(0)
    q = np.tile([[0.0, 0.1, 0.2]], (40000, 1))
    a = sample_actions(q, 10.0, rng)
    freq = np.bincount(a, minlength=3) / a.size
    np.testing.assert_allclose(freq, softmax_probabilities(q[:1], 10.0)[0], atol=0.01)
    assert np.all(sample_actions(q[:5], 10.0, rng, greedy=True) == 2)


def test_softmax_step_lookahead():
    grid = RBFGrid([-1.0, -1.0], [1.0, 1.0], 11)
    # value increasing with x: greedy must go +x
    vf = ValueFunction(grid, grid.centres()[:, 0].copy())
    acts = axis_actions(2, 0.1)
    z, i = softmax_step(vf, np.zeros(2), acts, 0.5, 20.0, greedy=True)
    np.testing.assert_allclose(z, [0.05, 0.0])
    assert i == 0
    rng = np.random.default_rng(1)
    counts = np.bincount([softmax_step(vf, np.zeros(2), acts, 0.5, 20.0, rng)[1]
                          for _ in range(2000)], minlength=4) / 2000
    q = vf.value(0.5 * acts)
    np.testing.assert_allclose(counts, softmax_probabilities(q[None], 20.0)[0], atol=0.04)
    with pytest.raises(ValueError, match='rng'):
        softmax_step(vf, np.zeros(2), acts, 0.5, 20.0)
    with pytest.raises(ValueError, match='actions'):
        softmax_step(vf, np.zeros(2), np.zeros((4, 3)), 0.5, 20.0, greedy=True)


def test_box_lookahead_penalises_only_candidates_outside():
    steps = 0.1 * axis_actions(2, 1.0, diagonals=True)
    lower, upper = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    z = np.array([[0.95, 0.0], [0.0, 0.0], [-0.95, -0.95]])
    q = np.arange(24, dtype=float).reshape(3, 8) + 10.0
    q0 = q.copy()
    out = box_lookahead(q, z, steps, lower, upper, -1.0)
    cand = z[:, None, :] + steps[None]
    expected = np.any((cand < lower) | (cand > upper), axis=2)
    np.testing.assert_array_equal(out, expected)
    # near +x edge: the three actions with +x leave; the centre point: none leaves;
    # the (-, -) corner: the five actions with a -x or -y component leave
    assert out.sum(axis=1).tolist() == [3, 0, 5]
    np.testing.assert_array_equal(q[out], -1.0)
    np.testing.assert_array_equal(q[~out], q0[~out])


def test_softmax_step_box_rule():
    grid = RBFGrid([-1.0, -1.0], [1.0, 1.0], 11)
    # value increasing with x, clamped at the box: +x looks best even at the edge
    vf = ValueFunction(grid, grid.centres()[:, 0].copy())
    acts = axis_actions(2, 0.1)
    edge = np.array([0.99, 0.2])
    _, i = softmax_step(vf, edge, acts, 0.5, 20.0, greedy=True)
    assert i == 0
    # the value function trained with the box rule carries it: +x is never chosen there
    vf_box = ValueFunction(grid, vf.weights, {'box_penalty': -1.0})
    z, i = softmax_step(vf_box, edge, acts, 0.5, 20.0, greedy=True)
    assert i != 0 and np.all(np.abs(z) <= 1.0)
    # ... nor away from the edge it changes anything
    assert softmax_step(vf_box, np.zeros(2), acts, 0.5, 20.0, greedy=True)[1] == 0
    # explicit box, and explicitly off
    assert softmax_step(vf, edge, acts, 0.5, 20.0, greedy=True,
                        box=([-1.0, -1.0], [1.0, 1.0]))[1] != 0
    assert softmax_step(vf_box, edge, acts, 0.5, 20.0, greedy=True, box=None)[1] == 0
    with pytest.raises(ValueError, match='box'):
        softmax_step(vf, edge, acts, 0.5, 20.0, greedy=True, box='on')


def test_axis_actions():
    a = axis_actions(2, 0.1)
    assert a.shape == (4, 2)
    d = axis_actions(2, 0.1, diagonals=True)
    assert d.shape == (8, 2)
    assert {tuple(r) for r in np.rint(d / 0.1).astype(int)} == {
        (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)}
    assert axis_actions(4, 0.1).shape == (8, 4)


def test_block_means():
    R = np.arange(12, dtype=float).reshape(2, 6)
    m, s = block_means(R, 3)
    np.testing.assert_allclose(m, [(1 + 7) / 2, (4 + 10) / 2])
    np.testing.assert_allclose(s, [3.0, 3.0])


def test_value_function_save_load(tmp_path):
    grid = RBFGrid([-1.0, -2.0], [1.0, 2.0], 7)
    rng = np.random.default_rng(3)
    vf = ValueFunction(grid, rng.standard_normal(grid.size), {'task': 'x'})
    model = tmp_path / 'model.npz'
    np.savez(model, a=np.arange(3))
    path = tmp_path / 'vf.npz'
    vf.save(path, model_path=model)
    back = ValueFunction.load(path)
    Z = rng.uniform(-1, 1, (20, 2))
    np.testing.assert_allclose(back.value(Z), vf.value(Z))
    assert back.meta['task'] == 'x' and back.meta['model_path'] == str(model)
    np.savez(model, a=np.arange(4))         # the model changed
    with pytest.raises(ValueError, match='SHA-256'):
        ValueFunction.load(path)
    assert ValueFunction.load(path, check_model=False).meta['task'] == 'x'
    with pytest.raises(ValueError, match='weights'):
        ValueFunction(grid, np.zeros(3))


def test_value_file_carries_the_box_rule(tmp_path):
    """A loaded value function applies the look-ahead rule it was trained with."""
    grid = RBFGrid([-1.0, -1.0], [1.0, 1.0], 11)
    vf = ValueFunction(grid, grid.centres()[:, 0].copy(), {'box_penalty': -1.0})
    path = tmp_path / 'vf.npz'
    vf.save(path)
    back = ValueFunction.load(path)
    assert back.meta['box_penalty'] == -1.0
    np.testing.assert_array_equal(back.grid.lower, grid.lower)
    acts = axis_actions(2, 0.1)
    assert softmax_step(back, np.array([0.99, 0.2]), acts, 0.5, 20.0, greedy=True)[1] != 0
