"""
The model and policy nodes composed in one process, on one executor.

``python -m latent_control.nodes.composed --ros-args --params-file loop.yaml`` runs
:class:`~latent_control.nodes.model.ModelNode` and
:class:`~latent_control.nodes.policy.PolicyNode` (node names ``model`` and ``policy``,
topics and services as in their own executables) on the executor of
:mod:`latent_control.nodes.runner`. Give each node its parameters in a file keyed
``model:`` / ``policy:`` (``-p`` would set a name both nodes declare, such as
``model_path`` or ``max_variance``, on both). ``latent_state`` and ``latent_command``
then pass between two nodes of one process (one DDS participant), without crossing
processes: ``bench/bench_loop.py --compose`` measures what that saves in the loop.

Measured (1 kHz loop, EventsExecutor, shared 2-core machine at load 5-5.6, 20 s runs
one after the other): separate processes 865 joint_command / s at the probe, p50
1.44 ms, p99 4.48 ms, model 52 % + policy 34 % of a core; composed 914 / s, p50
0.73 ms, p99 2.56 ms, model+policy 51 % of a core. Over 60 s (load 3.7-4.7) composed:
850 / s, p50 0.83 ms, p99 3.87 ms.
"""

from latent_control.nodes.model import ModelNode
from latent_control.nodes.policy import PolicyNode
from latent_control.nodes.runner import run_nodes


def main(args=None):
    """Run the model and policy nodes in this process; return the exit code."""
    return run_nodes([ModelNode, PolicyNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
