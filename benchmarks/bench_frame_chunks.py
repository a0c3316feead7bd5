"""How the Python call depth a numba compilation starts at changes its cost (CPython 3.11):
prints, per depth, the CPU seconds, system seconds and minor page faults of compiling
``data/retarget._track`` (the first call of ``retarget_right_arm``) in a fresh process with
an empty numba cache, after numba's one-time set-up. Asserts nothing.

CPython 3.11 keeps frames in 16 KiB chunks and unmaps a chunk when its first frame returns,
so a compiler whose calls keep crossing a chunk's end maps and unmaps it each time (system
time, page faults); where the ends fall depends on the frames below. ``--roomy SLOTS`` starts
the compilation from a frame of ``SLOTS`` extra stack slots instead, as ``tests/conftest.py``
runs the tests (``ROOMY_SLOTS``).

    python benchmarks/bench_frame_chunks.py --depths 0 20 40 60 --rounds 2 --roomy 65536
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def _compile_at(depth: int, slots: int) -> str:
    """Compile ``_track`` ``depth`` calls deep (from a frame of ``slots`` extra slots when
    > 0); its CPU s, system s and minor page faults."""
    import numba
    import numpy as np

    from hsmm_study.data.retarget import retarget_right_arm

    @numba.njit
    def warm_up(a, x):  # numba's one-time set-up is not the kernel's
        return a[0] + x, 1

    warm_up(np.zeros(2), 1.0)
    positions = np.random.default_rng(0).normal(size=(20, 9))

    def measured():
        before, cpu = resource.getrusage(resource.RUSAGE_SELF), time.process_time()
        retarget_right_arm(positions)
        after = resource.getrusage(resource.RUSAGE_SELF)
        return (f"{time.process_time() - cpu:.3f} {after.ru_stime - before.ru_stime:.3f} "
                f"{after.ru_minflt - before.ru_minflt}")

    def deep(n):
        return measured() if n == 0 else deep(n - 1)

    def start(n):
        return deep(n)

    if slots:
        start.__code__ = start.__code__.replace(co_stacksize=start.__code__.co_stacksize + slots)
    return start(depth)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--depths", type=int, nargs="+", default=[0, 20, 40, 60])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--roomy", type=int, default=0, help="also from a frame of SLOTS")
    parser.add_argument("--child", type=int, nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(_compile_at(*args.child))
        return
    cases = [(d, 0) for d in args.depths] + ([(0, args.roomy)] if args.roomy else [])
    print("depth  extra slots  CPU s  system s  minor faults (fresh process, empty cache)")
    for _ in range(args.rounds):
        for depth, slots in cases:
            with tempfile.TemporaryDirectory() as cache:
                done = subprocess.run(
                    [sys.executable, __file__, "--child", str(depth), str(slots)],
                    env=dict(os.environ, NUMBA_CACHE_DIR=cache), capture_output=True,
                    text=True, check=True)
            cpu, system, faults = done.stdout.split()
            print(f"{depth:5d}  {slots:11d}  {cpu:>5}  {system:>8}  {faults:>12}")


if __name__ == "__main__":
    main()
