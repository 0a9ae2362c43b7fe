"""
ROS 2 node adapters: they translate messages, services and parameters to library calls.

Importing this package defaults the BLAS/OpenMP pools to one thread (before numpy is
loaded by a node module); each node's ``threads`` parameter can raise it again.
"""

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')
