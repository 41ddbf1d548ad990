"""Benchmark: a Monte Carlo study on 1 and 2 Dask workers, and the client's peak memory.

Goals: 100,000 drops with 1 and with 2 workers on this 2-core machine (goal:
>= 1.7x), and the client's peak RSS at 10,000 and at 100,000 drops (goal: within 20 %).
Each study runs in its own process, as `agas montecarlo --runs N --seed 1 --workers K
--out DIR --quiet` would (an embedded LocalCluster of K worker processes, chunks of
--chunk-size drops, rows streamed to DIR/drops.parquet); the process prints its wall time
(cluster start-up included and excluded) and its own peak RSS (``ru_maxrss`` of the
client process: the scheduler of a LocalCluster runs in it, the workers are separate
processes and not counted). The machine's load average is printed before and after each
run: on a shared machine other work takes cores from the workers.

    source scripts/env.sh
    nice python benchmarks/bench_scale.py [--runs 100000] [--small 10000] [--chunk-size 1000]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile

STUDY = r"""
import json, resource, sys, time
from pathlib import Path
from agas_tools.study_engine import Engine, run_chunked_study, StudySpec

def main():
    runs, workers, chunk, out = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    t0 = time.perf_counter()
    with Engine.local_cluster(workers) as engine:
        t1 = time.perf_counter()
        summary = run_chunked_study(StudySpec(runs, 1), Path(out), engine, chunk_drops=chunk,
                                    write_csv=False)
        t2 = time.perf_counter()
    print(json.dumps({'wall_s': t2 - t0, 'study_s': t2 - t1, 'cep_m': summary['cep_m'],
                      'maxrss_mib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      'busy_s': summary['engine']['worker_busy_s']}))

if __name__ == '__main__':
    main()
"""


def _load() -> str:
    return ' '.join(f'{x:.2f}' for x in os.getloadavg())


def _study(runs: int, workers: int, chunk: int, out: Path) -> dict:
    print(f'  {runs} drops on {workers} worker(s): load {_load()} ...', flush=True)
    done = subprocess.run([sys.executable, '-c', STUDY, str(runs), str(workers), str(chunk),
                           str(out)], check=True, capture_output=True, text=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    print(f'    {result["wall_s"]:.1f} s wall ({result["study_s"]:.1f} s after start-up), '
          f'client peak RSS {result["maxrss_mib"]:.0f} MiB, CEP {result["cep_m"]:.2f} m; '
          f'load {_load()}', flush=True)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--runs', type=int, default=100_000, help='the large study (100000)')
    parser.add_argument('--small', type=int, default=10_000, help='the small study (10000)')
    parser.add_argument('--chunk-size', type=int, default=1000, help='drops per chunk')
    args = parser.parse_args()
    print(f'{os.cpu_count()} cores, load average at start {_load()}')
    with tempfile.TemporaryDirectory(prefix='agas_scale_') as tmp:
        small = _study(args.small, 2, args.chunk_size, Path(tmp) / 'small')
        two = _study(args.runs, 2, args.chunk_size, Path(tmp) / 'two')
        one = _study(args.runs, 1, args.chunk_size, Path(tmp) / 'one')
    print(f'\n{args.runs} drops, seed 1, chunks of {args.chunk_size}:')
    print(f'  1 worker  {one["wall_s"]:8.1f} s wall   ({args.runs / one["study_s"]:.0f} '
          'drops/s after start-up)')
    print(f'  2 workers {two["wall_s"]:8.1f} s wall   ({args.runs / two["study_s"]:.0f} '
          'drops/s after start-up)')
    speedup = one['study_s'] / two['study_s']
    print(f'  speed-up {speedup:.2f}x (goal >= 1.7x: {"met" if speedup >= 1.7 else "NOT met"})')
    print(f'  same CEP on 1 and 2 workers: {one["cep_m"] == two["cep_m"]} '
          f'({one["cep_m"]!r} m)')
    ratio = two['maxrss_mib'] / small['maxrss_mib']
    print(f'client peak RSS: {small["maxrss_mib"]:.0f} MiB at {args.small} drops, '
          f'{two["maxrss_mib"]:.0f} MiB at {args.runs} drops (2 workers): ratio {ratio:.2f} '
          f'(goal within 20 %: {"met" if abs(ratio - 1.0) <= 0.2 else "NOT met"})')
    print(f'load average at end: {_load()}')


if __name__ == '__main__':
    main()
