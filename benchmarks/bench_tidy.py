"""Tidy-reader benchmark: rows per second and peak memory of ``read_tidy``.

Run ``.venv/bin/python benchmarks/bench_tidy.py`` (``--rows 200000 2000000`` by default).
Each size is a CSV of demonstrations of 250 frames (800 demos per 200 k rows) in the
layout ``write_tidy`` produces: ``demo_id, interaction, split, frame`` plus 9 leader and
9 follower columns with six decimals. The file is written once into a temporary folder;
each read runs in a fresh child process, whose CPU time and peak resident memory
(``ru_maxrss``, the interpreter and pandas included) are printed. Then the same file
with one bad cell on its last line (``abc`` in its last leader column) is read: the
fast read fails on that line's chunk and the bad-line search names it; the ratio of its
CPU time to the valid file's is printed (issue 22: at most 2). It prints figures; it
asserts nothing.
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

FRAMES_PER_DEMO = 250
JOINTS = [f"right_{j}_{a}" for j in ("shoulder", "elbow", "wrist") for a in "xyz"]
LEADER = [f"leader_{c}" for c in JOINTS]
FOLLOWER = [f"follower_{c}" for c in JOINTS]
INTERACTIONS = ("hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump")

_CHILD = """
import resource, sys, time
from hsmm_study.data.tidy import read_tidy
start = time.process_time()
try:
    demos = len(read_tidy(sys.argv[1], sys.argv[2].split(","), sys.argv[3].split(","), 30.0))
except ValueError as error:
    demos = 0
    print(error, file=sys.stderr)
cpu = time.process_time() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(demos, cpu, peak)
"""


def write_file(path: Path, n_rows: int, seed: int = 0) -> Path:
    """A valid tidy CSV of ``n_rows`` rows (whole demos of 250 frames)."""
    rng = np.random.default_rng(seed)
    n_demos = max(1, n_rows // FRAMES_PER_DEMO)
    demo = np.repeat(np.arange(n_demos), FRAMES_PER_DEMO)
    table = pd.DataFrame({
        "demo_id": [f"demo-{i:05d}" for i in range(n_demos)],
        "interaction": [INTERACTIONS[i % 4] for i in range(n_demos)],
        "split": ["train" if i % 5 else "test" for i in range(n_demos)],
    }).iloc[demo].reset_index(drop=True)
    table["frame"] = np.tile(np.arange(FRAMES_PER_DEMO), n_demos)
    values = rng.normal(size=(len(table), len(LEADER) + len(FOLLOWER))).cumsum(axis=0) * 0.01
    for j, column in enumerate(LEADER + FOLLOWER):
        table[column] = values[:, j]
    table.to_csv(path, index=False, float_format="%.6f", lineterminator="\n")
    return path


def spoil_last_line(path: Path) -> None:
    """Replace the last leader value of the file's last line by ``abc``, in place (reading
    the file's tail only: a child inherits its parent's peak memory through exec)."""
    with path.open("r+b") as handle:
        size = handle.seek(0, 2)
        handle.seek(max(0, size - 4096))
        tail = handle.read()
        start = size - len(tail) + tail.rindex(b"\n", 0, len(tail) - 1) + 1
        fields = tail[start - size + len(tail):].rstrip(b"\n").split(b",")
        fields[3 + len(LEADER)] = b"abc"
        handle.seek(start)
        handle.truncate()
        handle.write(b",".join(fields) + b"\n")


def write_in_child(path: Path, n_rows: int) -> Path:
    """:func:`write_file` in a child process, so that this one stays small (a child
    inherits its parent's peak resident memory through exec, which would inflate the
    readers' figures)."""
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"from bench_tidy import write_file; from pathlib import Path; "
            f"write_file(Path({str(path)!r}), {n_rows})")
    subprocess.run([sys.executable, "-c", code], check=True)
    return path


def read_in_child(path: Path) -> tuple[int, float, float, float, str]:
    """(demos, CPU seconds, wall seconds, peak RSS in MiB, error) of one read in a fresh
    process (0 demos and the error's text when the read fails)."""
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path), ",".join(LEADER),
                          ",".join(FOLLOWER)], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    demos, cpu, peak = out.stdout.split()
    return int(demos), float(cpu), wall, float(peak), out.stderr.strip()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, nargs="+", default=[200_000, 2_000_000])
    args = parser.parse_args(argv)
    print(f"{'rows':>10} {'demos':>6} {'file MB':>8} {'CPU s':>7} {'wall s':>7} "
          f"{'rows/s':>10} {'peak MiB':>9}")
    bad = []
    with tempfile.TemporaryDirectory() as folder:
        for n_rows in args.rows:
            path = write_in_child(Path(folder) / f"tidy_{n_rows}.csv", n_rows)
            demos, cpu, wall, peak, _ = read_in_child(path)
            rows = demos * FRAMES_PER_DEMO
            print(f"{rows:>10} {demos:>6} {path.stat().st_size / 1e6:>8.1f} {cpu:>7.2f} "
                  f"{wall:>7.2f} {rows / cpu:>10.0f} {peak:>9.0f}")
            spoil_last_line(path)
            bad.append((rows, cpu, *read_in_child(path)[1:]))
            path.unlink()
    print("\none bad cell on the last line (the fast read fails, the bad-line search names it)")
    print(f"{'rows':>10} {'CPU s':>7} {'wall s':>7} {'peak MiB':>9} {'CPU / valid':>11}  error")
    for rows, valid_cpu, cpu, wall, peak, error in bad:
        print(f"{rows:>10} {cpu:>7.2f} {wall:>7.2f} {peak:>9.0f} {cpu / valid_cpu:>11.2f}  "
              f"{error[-70:]}")


if __name__ == "__main__":
    main()
