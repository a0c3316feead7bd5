"""The arm kernels outside the models: retargeting (``data/retarget._track``), the IK
(``sim/ik._solve`` with ``sim/kinematics._hand_and_jacobian``) and the streaming GMR row
(``interaction/prediction._mix_row``). Prints figures, asserts nothing.

``--save FILE`` writes every kernel's outputs on fixed inputs (NuiSI's arms from
``../shared/data`` when present, random poses, poses at and beyond Pepper's limits, IK
targets in and out of reach) to an ``.npz``; ``--check FILE`` recomputes them and compares
bit for bit (exit 1 on any difference). Run ``--save`` in a checkout of the old code
(``PYTHONPATH=OLD_CHECKOUT python benchmarks/bench_arm_kernels.py --save /tmp/old.npz``)
and ``--check`` in the new one.

``--time`` prints the CPU microseconds per call of each kernel (best of ``--repeats``
rounds, after a warm-up); ``--baseline OLD_CHECKOUT`` runs the same timing alternately
in processes importing the old checkout's package and this one, so both see the same load.
``--compile`` prints, per kernel, the CPU seconds numba takes to compile it with an empty
cache (fresh processes, each with its own cache directory, after numba's one-time set-up),
alternating with ``--baseline``'s when given; a kernel is charged for the allocation
routines it is the first to compile (they run in the order printed).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
NUISI = REPO.parent / "shared" / "data" / "nuisi" / "traj_data.npz"


def _random_arms(rng, n):
    """Shoulder, elbow, wrist (n, 9) of random human arms of random segment lengths."""
    shoulder = rng.normal(scale=0.1, size=(n, 3))
    upper = rng.normal(size=(n, 3))
    fore = rng.normal(size=(n, 3))
    upper *= rng.uniform(0.2, 0.4, (n, 1)) / np.linalg.norm(upper, axis=1, keepdims=True)
    fore *= rng.uniform(0.2, 0.4, (n, 1)) / np.linalg.norm(fore, axis=1, keepdims=True)
    return np.hstack([shoulder, shoulder + upper, shoulder + upper + fore])


def _retarget_cases(rng):
    from hsmm_study.data import pepper
    from hsmm_study.data.retarget import arm_positions, two_segment_arm_positions
    from hsmm_study.sim.kinematics import arm_points

    limits = pepper.RIGHT_ARM_LIMITS
    inside = rng.uniform(limits[:, 0], limits[:, 1], size=(400, 4))
    beyond = rng.uniform(limits[:, 0] - 0.5, limits[:, 1] + 0.5, size=(400, 4))
    at_limit = inside.copy()
    joint = rng.integers(0, 4, 400)
    at_limit[np.arange(400), joint] = limits[joint, rng.integers(0, 2, 400)]
    walk = np.cumsum(rng.normal(scale=0.05, size=(300, 4)), axis=0) + pepper.REST_POSE
    straight = inside.copy()
    straight[:, 3] = 0.0  # a straight elbow: elbow yaw is not decided by the points
    cases = {
        "random_arms": (_random_arms(rng, 300), {}),
        "random_arms_independent": (_random_arms(rng, 300), {"independent_frames": True}),
        "pepper_inside": (arm_points(inside)[:, :3].reshape(-1, 9), {"independent_frames": True}),
        "pepper_at_limit": (arm_positions(at_limit), {"independent_frames": True}),
        "pepper_beyond": (arm_positions(beyond), {}),
        "pepper_beyond_unclipped": (arm_positions(beyond), {"clip": False}),
        "straight_elbow": (arm_positions(straight), {}),
        "walk_beyond": (two_segment_arm_positions(walk), {}),
        "weights": (two_segment_arm_positions(walk),
                    {"elbow_weight": 0.005, "smoothing_weight": 0.003}),
    }
    if NUISI.exists():
        from hsmm_study.data.nuisi import read_nuisi_npz

        demos = read_nuisi_npz(NUISI).demos
        for i, demo in enumerate(demos):
            cases[f"nuisi{i}_follower"] = (demo.follower[:, :9], {})
            cases[f"nuisi{i}_leader_unclipped"] = (demo.leader[:, :9], {"clip": False})
        cases["nuisi0_independent"] = (demos[0].follower[:, :9], {"independent_frames": True})
    return cases


def _ik_cases(rng):
    from hsmm_study.data import pepper
    from hsmm_study.sim.kinematics import palm_position

    limits = pepper.RIGHT_ARM_LIMITS
    inside = rng.uniform(limits[:, 0], limits[:, 1], size=(200, 4))
    refs = rng.uniform(limits[:, 0], limits[:, 1], size=(200, 4))
    at_limit = np.where(rng.random((200, 4)) < 0.5, limits[:, 0], limits[:, 1])
    reachable = palm_position(inside)
    far = reachable + rng.normal(scale=0.5, size=(200, 3))
    options = [{}, {"damping": 0.01, "posture_weight": 1e-8, "n_iter": 30},
               {"max_step": 0.01, "n_iter": 5}, {"tol": 0.0, "damping": 0.0}, {"n_iter": 1}]
    cases = []
    for i in range(200):
        for j, opts in enumerate(options):
            target = (reachable if j % 2 == 0 else far)[i]
            start = at_limit[i] if j == 3 else (inside[(i + 1) % 200] if j == 4 else None)
            cases.append((target, refs[i] if j != 2 else at_limit[i], start, opts))
    return cases, np.vstack([inside, refs, at_limit, limits[:, 0] - 1.0, limits[:, 1] + 1.0])


def outputs() -> dict[str, np.ndarray]:
    """Every kernel's outputs on the fixed inputs, by name."""
    from hsmm_study.data.retarget import retarget_right_arm_detailed
    from hsmm_study.interaction.prediction import _mix_row
    from hsmm_study.sim.ik import solve_ik
    from hsmm_study.sim.kinematics import hand_and_jacobian

    rng = np.random.default_rng(20261224)
    out = {}
    for name, (positions, options) in _retarget_cases(rng).items():
        result = retarget_right_arm_detailed(positions, **options)
        out[f"retarget/{name}/angles"] = result.angles
        out[f"retarget/{name}/error"] = result.hand_error
    ik_cases, poses = _ik_cases(rng)
    solutions = [solve_ik(t, r, q_start=s, **o) for t, r, s, o in ik_cases]
    out["ik/angles"] = np.array([s.angles for s in solutions])
    out["ik/error"] = np.array([s.error for s in solutions])
    out["ik/n_iter"] = np.array([s.n_iter for s in solutions])
    for point in ("hand", "palm"):
        pairs = [hand_and_jacobian(q, point) for q in poses]
        pairs += [hand_and_jacobian(np.asfortranarray(poses[i:i + 2].T)[:, 0], point)
                  for i in range(0, 20, 2)]  # a strided (non-contiguous) angle vector
        out[f"jacobian/{point}/hand"] = np.array([p[0] for p in pairs])
        out[f"jacobian/{point}/jacobian"] = np.array([p[1] for p in pairs])
    for k, d_f, d_l in ((1, 1, 1), (3, 4, 2), (8, 6, 5)):
        for rep in range(20):
            h = rng.dirichlet(np.ones(k))
            args = (h, rng.normal(size=d_l), rng.normal(size=(k, d_f, d_l)),
                    rng.normal(size=(k, d_f)), rng.normal(size=(k, d_f, d_f)))
            mean, cov = _mix_row(*args)
            out[f"mix/{k}-{d_f}-{d_l}/{rep}/mean"] = mean
            out[f"mix/{k}-{d_f}-{d_l}/{rep}/cov"] = cov
    return out


def check(path: Path) -> int:
    """Compare :func:`outputs` with the saved ones bit for bit; the number of differences."""
    saved = np.load(path)
    new = outputs()
    bad = sorted(set(saved.files) ^ set(new))
    for name in sorted(set(saved.files) & set(new)):
        old = saved[name]
        same = (old.dtype == new[name].dtype and old.shape == new[name].shape
                and old.tobytes() == new[name].tobytes())
        if not same:
            bad.append(name)
            print(f"DIFFERENT {name}: max |diff| "
                  f"{np.max(np.abs(old - new[name])) if old.shape == new[name].shape else '?'}")
    n_values = sum(saved[name].size for name in saved.files)
    print(f"{len(saved.files)} arrays ({n_values} values, NuiSI "
          f"{'included' if NUISI.exists() else 'absent'}): "
          f"{'all bitwise identical' if not bad else f'{len(bad)} differ'}")
    return len(bad)


def _kernel_calls():
    """One call of each kernel, by name (inputs prepared outside the call)."""
    from hsmm_study.data.retarget import retarget_right_arm_detailed
    from hsmm_study.interaction.prediction import _mix_row
    from hsmm_study.sim.ik import solve_ik

    rng = np.random.default_rng(1)
    arm = _random_arms(rng, 200)
    if NUISI.exists():
        from hsmm_study.data.nuisi import read_nuisi_npz

        arm = read_nuisi_npz(NUISI).demos[0].follower[:, :9]
    ik_cases, _ = _ik_cases(rng)
    ik_cases = ik_cases[:50]
    k, d_f, d_l = 8, 6, 5
    mix = (rng.dirichlet(np.ones(k)), rng.normal(size=d_l), rng.normal(size=(k, d_f, d_l)),
           rng.normal(size=(k, d_f)), rng.normal(size=(k, d_f, d_f)))
    return {
        f"retarget ({len(arm)} frames)": (lambda: retarget_right_arm_detailed(arm), 1),
        "solve_ik": (lambda: [solve_ik(t, r, q_start=s, **o) for t, r, s, o in ik_cases],
                     len(ik_cases)),
        "_mix_row (K=8)": (lambda: [_mix_row(*mix) for _ in range(1000)], 1000),
    }


def timings(repeats: int) -> dict[str, float]:
    """CPU microseconds per call of each kernel, best of ``repeats`` rounds."""
    found = {}
    for name, (call, per) in _kernel_calls().items():
        call()
        best = np.inf
        for _ in range(repeats):
            start = time.process_time()
            call()
            best = min(best, time.process_time() - start)
        found[name] = 1e6 * best / per
    return found


def compile_times() -> dict[str, float]:
    """CPU seconds of the outermost numba compilations each kernel's first call makes."""
    import numba
    from numba.core import event

    compiled: list[float] = []

    class Listener(event.Listener):
        def __init__(self):
            self.started: list[float] = []

        def on_start(self, ev):
            self.started.append(time.process_time())

        def on_end(self, ev):
            seconds = time.process_time() - self.started.pop()
            if not self.started:
                compiled.append(seconds)

    @numba.njit
    def warm_up(a, x):  # numba's one-time set-up is not any kernel's
        return a[0] + x, 1

    warm_up(np.zeros(2), 1.0)
    event.register("numba:compile", Listener())
    found = {}
    for name, (call, _) in _kernel_calls().items():
        before = len(compiled)
        call()
        found[name] = sum(compiled[before:])
    return found


def _in_process(root: Path | None, mode: str, repeats: int) -> dict[str, float]:
    """Run ``mode`` in a fresh process importing the package under ``root`` (this one when
    None), with an empty numba cache of its own; its figures."""
    env = dict(os.environ)
    if root is not None:
        env["PYTHONPATH"] = str(root)
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        done = subprocess.run(
            [sys.executable, __file__, f"--{mode}-child", "--repeats", str(repeats)],
            env=env, capture_output=True, text=True, check=True)
    return dict((name, float(value)) for name, value in
                (line.rsplit("\t", 1) for line in done.stdout.splitlines()))


def _table(mode: str, baseline: Path | None, rounds: int, repeats: int) -> None:
    unit = "CPU us per call" if mode == "time" else "CPU s to compile (empty cache)"
    columns: dict[str, list[dict[str, float]]] = {"this": [], "baseline": []}
    for _ in range(rounds):
        if baseline is not None:
            columns["baseline"].append(_in_process(baseline, mode, repeats))
        columns["this"].append(_in_process(None, mode, repeats))
    print(f"{unit}, median of {rounds} processes"
          + (f" alternating with {baseline}" if baseline else ""))
    for name in columns["this"][0]:
        new = np.median([run[name] for run in columns["this"]])
        line = f"  {name}: {new:.3g}"
        if baseline is not None:
            old = np.median([run[name] for run in columns["baseline"]])
            line += f" (baseline {old:.3g}, ratio {new / old:.2f})"
        print(line)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", type=Path)
    parser.add_argument("--check", type=Path)
    parser.add_argument("--time", action="store_true")
    parser.add_argument("--compile", action="store_true")
    parser.add_argument("--baseline", type=Path, help="another checkout's repository root")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--time-child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--compile-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.time_child or args.compile_child:
        found = timings(args.repeats) if args.time_child else compile_times()
        for name, value in found.items():
            print(f"{name}\t{value}")
        return 0
    if args.save:
        import hsmm_study

        np.savez(args.save, **outputs())
        print(f"saved {args.save} (the package in {Path(hsmm_study.__file__).parent})")
    if args.check:
        return 1 if check(args.check) else 0
    if args.time:
        _table("time", args.baseline, args.rounds, args.repeats)
    if args.compile:
        _table("compile", args.baseline, args.rounds, args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
