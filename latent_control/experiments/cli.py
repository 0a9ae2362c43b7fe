"""
``latent-control-experiment``: run one thesis reproduction and print its JSON result.

Subcommands come from the modules of :mod:`latent_control.experiments` that define
``add_commands(subparsers)``; ``latent-control-experiment --help`` lists them.
"""

import argparse
import importlib
import json
import pkgutil
import sys
import time

from latent_control.blas_threads import set_blas_threads
import latent_control.experiments as experiments_pkg
import numpy as np


def _json_default(value):
    # numpy scalars and arrays appear in results; print them as plain JSON.
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'not JSON serialisable: {type(value).__name__}')


def build_parser():
    """
    Build the argument parser with every discovered subcommand.

    Returns
    -------
    argparse.ArgumentParser

    """
    parser = argparse.ArgumentParser(
        prog='latent-control-experiment',
        description='Reproduce the thesis experiments; prints one JSON object.')
    parser.add_argument('--threads', type=int, default=1,
                        help='BLAS/OpenMP threads (default 1: fastest on small matrices)')
    subparsers = parser.add_subparsers(dest='command', metavar='command')
    for info in sorted(pkgutil.iter_modules(experiments_pkg.__path__), key=lambda m: m.name):
        if info.name in ('cli', 'figures') or info.name.startswith('_'):
            continue
        module = importlib.import_module(f'{experiments_pkg.__name__}.{info.name}')
        add_commands = getattr(module, 'add_commands', None)
        if add_commands is not None:
            add_commands(subparsers)
    return parser


def main(argv=None):
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, 'func', None):
        parser.print_help()
        return 2
    set_blas_threads(args.threads)
    start = time.perf_counter()
    result = args.func(args)
    result.setdefault('seconds', round(time.perf_counter() - start, 3))
    text = json.dumps(result, indent=2, default=_json_default)
    json_path = getattr(args, 'json', None)
    if json_path:
        with open(json_path, 'w') as handle:
            handle.write(text + '\n')
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
