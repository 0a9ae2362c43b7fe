"""
Reinforcement learning in latent space: TD(0) with RBF value functions (thesis 5.4-5.5).

No rclpy here. Modules: :mod:`.features` (normalised Gaussian RBFs on a grid),
:mod:`.td0` (TD(0) V-learning, :class:`ValueFunction`), :mod:`.policy` (soft-max
look-ahead), :mod:`.environment` (the step of Fig. 5.6 with terminations),
:mod:`.tasks` (the three thesis tasks), :mod:`.training` (vectorised training and
greedy evaluation), :mod:`.models` (identity model of the full-space learner),
:mod:`.value_file` (pickle-free files).

Public API (used by the policy node)
------------------------------------
``make_task(name, **overrides) -> Task``
    ``name`` in ``bimanual_hands`` (5.5.1), ``bimanual_arms`` (5.5.2), ``lwr_plane``
    (5.5.3); overrides replace any :class:`~latent_control.rl.tasks.Task` field
    (``episodes``, ``steps``, ``alpha``, ``Y`` ...), plus ``demo_seed``, ``n_demos``.
``train_td0(latent_model, task, *, episodes, steps, trials=1, seed=0, **settings)``
    ``latent_model`` has ``decode(Z) -> (mean (M, D), var (M,))`` and
    ``encode(Y, method) -> (M, Q)`` (:class:`latent_control.gplvm.GPLVM`,
    :class:`latent_control.pca.PCAModel`, or :class:`IdentityModel` for the full
    space). Returns a :class:`~latent_control.rl.training.TrainResult` with
    ``.value_functions`` (one :class:`ValueFunction` per trial), ``.reward_curve``
    (block means of the episode reward over trials), ``.success_rate`` (greedy,
    held-out starts), ``.evaluation``, ``.env``, ``.actions``.
``ValueFunction``
    ``.value(Z)`` -> (N,) for Z (N, Q) in the learner's coordinates; ``.save(path,
    model_path=None)``; ``ValueFunction.load(path)``. ``.meta`` holds the task
    settings and the latent standardisation ``mean``/``scale``: learner
    coordinates are ``s = (z - mean) / scale`` (z = model latent coordinates);
    ``meta['actions']`` (A, Q) and ``meta['dt']`` are the action set and step.
``softmax_step(value_fn, z, actions, dt, beta, rng=None, greedy=False, box='auto')``
    -> ``(z_next (Q,), action index)``: one soft-max (or greedy) look-ahead step.
    With ``box='auto'`` a value function whose ``meta['box_penalty']`` is set (trained
    with ``Task.lookahead_box``) gives candidates outside its grid's box that value,
    the rule it was trained and evaluated with.

Quick use::

    from latent_control.rl import make_task, train_td0, softmax_step
    task = make_task('bimanual_arms', episodes=500)
    result = train_td0(gplvm, task, trials=4, seed=0)
    vf = result.value_functions[0]
    s = (gplvm.encode(y[None])[0] - vf.meta['mean']) / vf.meta['scale']
    s, i = softmax_step(vf, s, vf.meta['actions'], vf.meta['dt'], 20.0, greedy=True)
    y_next = gplvm.decode(s * vf.meta['scale'] + vf.meta['mean'])[0][0]

"""

from latent_control.rl.features import RBFGrid
from latent_control.rl.models import IdentityModel
from latent_control.rl.policy import axis_actions, softmax_probabilities, softmax_step
from latent_control.rl.tasks import make_task, Task, TASK_NAMES
from latent_control.rl.td0 import ValueFunction
from latent_control.rl.training import evaluate_greedy, train_td0, TrainResult

__all__ = ['RBFGrid', 'IdentityModel', 'axis_actions', 'softmax_probabilities',
           'softmax_step', 'make_task', 'Task', 'TASK_NAMES', 'ValueFunction',
           'evaluate_greedy', 'train_td0', 'TrainResult']
