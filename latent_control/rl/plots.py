"""
Figures of the RL experiments (Fig. 5.7, 5.8, 5.10, 5.12), drawn only with matplotlib.

Called by :mod:`latent_control.experiments.rl` with ``--figures DIR``; returns the
written paths, or an empty list when matplotlib is not installed
(:func:`latent_control.experiments.figures.maybe_pyplot`).
"""

from latent_control.rl.features import RBFGrid
from latent_control.rl.training import make_learner
import numpy as np

__all__ = ['make_figures']

_COLOURS = {'gplvm': 'k', 'full': 'tab:red', 'pca': 'tab:blue'}


def _reward_figure(plt, done, title, running=None):
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, d in done.items():
        if running:
            R = np.asarray(d['episode_rewards'])
            w = min(running, R.shape[1])
            kernel = np.ones(w) / w
            for i, r in enumerate(R):
                ax.plot(np.convolve(r, kernel, mode='valid'), color=_COLOURS.get(name, 'g'),
                        lw=0.6, alpha=0.5, label=name if i == 0 else None)
        else:
            m = np.asarray(d['reward_curve'])
            s = np.asarray(d['reward_curve_std'])
            x = (np.arange(m.size) + 0.5) * d['block']
            ax.plot(x, m, color=_COLOURS.get(name, 'g'), label=name)
            ax.fill_between(x, m - s, m + s, color=_COLOURS.get(name, 'g'), alpha=0.2)
    ax.set_xlabel('episode')
    ax.set_ylabel('accumulated reward per episode')
    ax.set_title(title)
    ax.legend()
    return fig


def _draw_obstacles(ax, task):
    for lo, hi in task.obstacles:
        corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        pts = task.plane_origin + corners @ task.plane_axes
        if pts.shape[1] == 3:       # LWR: show the plane's (y, z)
            pts = pts[:, 1:]
        ax.fill(pts[:, 0], pts[:, 1], color='0.5', alpha=0.6, zorder=0)


def _task_points(task, x):
    """Left-hand (or flange) plot coordinates of task-space states (T,) rows."""
    x = np.atleast_2d(x)
    if task.name == 'lwr_plane':
        return x[:, 1:3]
    return x[:, 0:2]


def _limits(ax, pts, margin=0.15):
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)


def _latent_figure(plt, task, model, name, d):
    env, _, _ = make_learner(task, model)
    g = d['grid']
    grid = RBFGrid(g['lower'], g['upper'], g['n'], width=g['width'], window=g['window'],
                   tol=g['tol'])
    n = 120
    a = np.linspace(env.lower[0], env.upper[0], n)
    b = np.linspace(env.lower[1], env.upper[1], n)
    A, B = np.meshgrid(a, b)
    S = np.stack([A.ravel(), B.ravel()], axis=1)
    idx, val = grid.active(S)
    V = np.einsum('nk,nk->n', d['weights'][0][idx], val).reshape(n, n)
    y, var = env.decode(S)
    hit = task.in_obstacle(task.effectors(y)).reshape(n, n)
    bad = (task.constraint_error(y) > (task.constraint_tol or np.inf)).reshape(n, n)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    ax.imshow(np.log10(var.reshape(n, n) + 1e-12), origin='lower', cmap='Greys',
              extent=(a[0], a[-1], b[0], b[-1]), aspect='auto')
    ax.contourf(A, B, hit.astype(float), levels=[0.5, 1.5], colors='k')
    if bad.any():
        ax.contour(A, B, bad.astype(float), levels=[0.5], colors='tab:red', linewidths=0.8)
    ax.set_title(f'{name}: log variance (dark high), obstacle,\nconstraint edge (red)')
    ax = axes[1]
    cs = ax.contourf(A, B, V, levels=30, cmap='viridis')
    fig.colorbar(cs, ax=ax)
    ax.contourf(A, B, hit.astype(float), levels=[0.5, 1.5], colors='k')
    for p in d['paths_z']:
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], 'w-', lw=1)
        ax.plot(p[0, 0], p[0, 1], 'wo', ms=3)
    ax.set_title(f'{name}: learnt value (trial 0),\ngreedy paths')
    ax = axes[2]
    _draw_obstacles(ax, task)
    demos = _task_points(task, task.task_space(task.effectors(task.Y)))
    ax.plot(demos[:, 0], demos[:, 1], 'o', mfc='none', color='tab:blue', ms=3)
    for p in d['paths_x']:
        p = _task_points(task, np.asarray(p))
        ax.plot(p[:, 0], p[:, 1], '-', color='tab:green', lw=1)
    t = _task_points(task, task.target)[0]
    ax.plot(t[0], t[1], 'rx', ms=10, mew=2)
    _limits(ax, demos)
    ax.set_aspect('equal')
    ax.set_title(f'{name}: greedy paths,\nend-effector space')
    return fig


def _snapshot_figure(plt, task, done):
    fig, axes = plt.subplots(1, len(done), figsize=(5 * len(done), 4.5), squeeze=False)
    for ax, (name, d) in zip(axes[0], done.items()):
        _draw_obstacles(ax, task)
        snaps = d.get('snapshots') or []
        for i, p in enumerate(snaps):
            p = np.asarray(p)
            if p.ndim != 2 or p.shape[0] < 2:
                continue
            shade = 0.3 + 0.7 * i / max(1, len(snaps) - 1)
            ax.plot(p[:, 0], p[:, 1], color=(0, shade, 0), lw=0.8)
            if p.shape[1] >= 4 and task.name != 'lwr_plane':
                ax.plot(p[:, 2], p[:, 3], color=(shade, 0, 0), lw=0.8)
        t = _task_points(task, task.target)[0]
        ax.plot(t[0], t[1], 'kx', ms=10, mew=2)
        _limits(ax, _task_points(task, task.task_space(task.effectors(task.Y))))
        ax.set_aspect('equal')
        ax.set_title(f'{name}: training trajectories (darker = earlier)')
    return fig


def make_figures(task, models, done, directory):
    """
    Draw the experiment's figures.

    Parameters
    ----------
    task : latent_control.rl.tasks.Task
        The task.
    models : dict
        learner -> state model.
    done : dict
        learner -> worker output of :mod:`latent_control.experiments.rl`.
    directory : str
        Output directory.

    Returns
    -------
    list of str
        Written PNG paths.

    """
    from latent_control.experiments.figures import maybe_pyplot, save_figure
    plt = maybe_pyplot()
    if plt is None:
        return []
    paths = []
    tag = task.name
    if tag == 'bimanual_hands':
        paths.append(save_figure(_reward_figure(plt, done, 'Fig. 5.7: mean +- s.d. over trials'),
                                 directory, 'fig5_7_reward'))
        paths.append(save_figure(_snapshot_figure(plt, task, done), directory,
                                 'fig5_8_trajectories'))
    else:
        fig_no = '5_10' if tag == 'bimanual_arms' else '5_12'
        paths.append(save_figure(_reward_figure(plt, done, 'running mean (500 episodes)',
                                                running=500),
                                 directory, f'fig{fig_no}_reward'))
    for name, d in done.items():
        if name != 'full' and np.asarray(d['weights']).ndim == 2 and len(d['grid']['n']) == 2:
            paths.append(save_figure(_latent_figure(plt, task, models[name], name, d),
                                     directory, f'{tag}_{name}_latent'))
    return paths
