"""
Set the size of the BLAS thread pools already loaded into this process.

Several nodes share two cores; OpenBLAS pools that each take every core made GPLVM
fits many times slower in measurements on this machine. ``OMP_NUM_THREADS`` only
counts before numpy is imported, so this module also finds the OpenBLAS libraries
mapped into the process (numpy's and scipy's wheels ship their own copies) and calls
their ``openblas_set_num_threads``: the same mechanism threadpoolctl uses, without
adding a dependency.
"""

import ctypes
import os

_ENV_VARS = ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS')


def _loaded_openblas_paths():
    paths = set()
    try:
        with open('/proc/self/maps') as maps:
            for line in maps:
                path = line.rsplit(' ', 1)[-1].strip()
                base = os.path.basename(path)
                if 'openblas' in base and '.so' in base:
                    paths.add(path)
    except OSError:
        pass
    return sorted(paths)


def set_blas_threads(n_threads):
    """
    Limit BLAS to ``n_threads`` threads in this process and its future children.

    Parameters
    ----------
    n_threads : int
        Number of threads (>= 1).

    Returns
    -------
    int
        How many loaded OpenBLAS libraries were set (0 when none is loaded yet; then
        only the environment variables take effect, for libraries loaded later).

    """
    n_threads = int(n_threads)
    if n_threads < 1:
        raise ValueError(f'n_threads must be >= 1, got {n_threads}')
    for var in _ENV_VARS:
        os.environ[var] = str(n_threads)
    count = 0
    for path in _loaded_openblas_paths():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in ('openblas_set_num_threads', 'scipy_openblas_set_num_threads64_',
                       'openblas_set_num_threads64_', 'scipy_openblas_set_num_threads'):
            func = getattr(lib, symbol, None)
            if func is not None:
                func(ctypes.c_int(n_threads))
                count += 1
                break
    return count


def get_blas_threads():
    """
    Return the thread counts of the loaded OpenBLAS libraries.

    Returns
    -------
    list of int
        One entry per loaded library that reports its count.

    """
    counts = []
    for path in _loaded_openblas_paths():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in ('openblas_get_num_threads', 'scipy_openblas_get_num_threads64_',
                       'openblas_get_num_threads64_', 'scipy_openblas_get_num_threads'):
            func = getattr(lib, symbol, None)
            if func is not None:
                counts.append(int(func()))
                break
    return counts
