"""
Run every benchmark under bench/ in turn (``make bench``) and collect their JSON.

Each ``bench/bench_*.py`` prints a readable table and accepts ``--json PATH``; the
figures are written to ``out/bench/<name>.json``. Benchmarks run single-threaded
(``OMP_NUM_THREADS=1``, as the nodes do) unless a benchmark says otherwise.
"""

import os
from pathlib import Path
import subprocess
import sys


def main():
    """Run the benchmarks named on the command line, or all of them."""
    here = Path(__file__).resolve().parent
    out = here.parent / 'out' / 'bench'
    out.mkdir(parents=True, exist_ok=True)
    wanted = set(sys.argv[1:])
    failed = []
    for script in sorted(here.glob('bench_*.py')):
        name = script.stem[len('bench_'):]
        if wanted and name not in wanted:
            continue
        print(f'=== {script.name}', flush=True)
        env = dict(os.environ)
        for var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
            env.setdefault(var, '1')
        code = subprocess.call([sys.executable, str(script), '--json', str(out / f'{name}.json')],
                               env=env)
        if code != 0:
            failed.append(script.name)
    if failed:
        print('failed: ' + ', '.join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
