"""
Benchmark: TD(0) training speed (agent-steps per second) for every RL task and learner.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/bench_rl.py [--trials 25] [--episodes 10]
[--fig57-episodes 300] [--json out.json]``. Every learner trains ``trials`` agents in
one batch for ``episodes`` episodes of the task's length (episodes end early on
termination), and the script reports wall-clock and CPU agent-steps per second (CPU
time is the honest figure on a shared machine). Those short runs are dominated by
the first episodes, which end early (optimistic initial values drive the agents
into terminations), so start sampling and encoding weigh more than in a full run.
The minutes of a full 25-trial Fig. 5.7 run (25 x 5000 x 500 agent-steps of the 2-D
learner; the 4-D learner runs in parallel in the second process and its episodes
are shorter) are therefore estimated from a separate, longer run of the 2-D learner
(25 trials x ``fig57_episodes``, by when most episodes last their 500 steps).
Measured (this machine, 2026-12-14): 300 episodes at 124,600 agent-steps per CPU
second, an estimate of 8.4 minutes; the full run took 522 CPU s (8 min 46 s wall).
"""

import argparse
import json
import time

from latent_control.experiments.rl import fit_models
from latent_control.rl import make_task, train_td0
import numpy as np

CASES = [('bimanual_hands', 'gplvm'), ('bimanual_hands', 'full'),
         ('bimanual_arms', 'gplvm'), ('bimanual_arms', 'pca'),
         ('lwr_plane', 'gplvm'), ('lwr_plane', 'pca')]


def bench(task_name, learner, trials, episodes, seed=0):
    """
    Time one training run.

    Parameters
    ----------
    task_name : str
        Task.
    learner : str
        ``gplvm``, ``pca`` or ``full``.
    trials : int
        Agents in the batch.
    episodes : int
        Episodes per agent.
    seed : int
        Seed.

    Returns
    -------
    dict
        Timings.

    """
    task = make_task(task_name)
    model = fit_models(task, [learner], seed=seed, gplvm_iters=100)[learner]
    w0, c0 = time.perf_counter(), time.process_time()
    res = train_td0(model, task, episodes=episodes, trials=trials, seed=seed, eval_starts=1,
                    eval_steps=1)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return {'task': task_name, 'learner': learner, 'trials': trials, 'episodes': episodes,
            'agent_steps': res.agent_steps, 'wall_s': round(wall, 3), 'cpu_s': round(cpu, 3),
            'agent_steps_per_s_wall': round(res.agent_steps / wall),
            'agent_steps_per_s_cpu': round(res.agent_steps / cpu),
            'batch_step_us_cpu': round(1e6 * cpu / max(1, res.agent_steps / trials), 1)}


def main(argv=None):
    """Run the benchmark and print a JSON summary."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--trials', type=int, default=25)
    parser.add_argument('--episodes', type=int, default=10)
    parser.add_argument('--fig57-episodes', type=int, default=300,
                        help='episodes of the 2-D hands run the Fig. 5.7 estimate uses')
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    rows = [bench(t, lrn, args.trials, args.episodes) for t, lrn in CASES]
    out = {'rows': rows}
    g = bench('bimanual_hands', 'gplvm', 25, args.fig57_episodes)
    out['fig5_7_speed_run'] = g
    out['fig5_7_full_run_minutes_estimate'] = round(
        25 * 5000 * 500 / g['agent_steps_per_s_cpu'] / 60.0, 1)
    for r in rows:
        print(f"{r['task']:15s} {r['learner']:6s} {r['agent_steps']:8d} agent-steps  "
              f"{r['agent_steps_per_s_cpu']:8d}/s CPU  {r['agent_steps_per_s_wall']:8d}/s wall  "
              f"{r['batch_step_us_cpu']:7.1f} us/batch-step")
    print(json.dumps({'fig5_7_speed_run_agent_steps_per_s_cpu': g['agent_steps_per_s_cpu'],
                      'fig5_7_full_run_minutes_estimate':
                      out['fig5_7_full_run_minutes_estimate']}))
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == '__main__':
    np.seterr(all='ignore')
    main()
