"""Kernel benchmark: scaled, upper-bound and log-space passes, filter steps, one EM fit.

Run ``.venv/bin/python benchmarks/bench_kernels.py`` (one BLAS thread). The problem: an
8-state HSMM and HMM, one sequence of T=250 steps, max_duration 12 and 96 (the second is
``bench_models``' rule ``3 * ceil(250 / 8)``); times are the best of ``--repeats`` calls
after a compile warm-up. ``--baseline FILE`` loads another copy of ``_kernels.py`` (e.g.
``git show main:hsmm_study/models/_kernels.py > /tmp/old/_kernels_old.py``) and times it
alternately with the package's kernels, so that both columns see the same machine load;
it also prints the largest difference between the two kernels' outputs.
``--cold-start`` instead times, in two fresh processes, importing the kernels and one call
of each (the second process should load numba's disk cache rather than compile).
``--nuisi`` instead times the scaled HSMM forward and backward (CPU ns per row, best of
``--repeats`` rounds of 3 calls) at the fitted parameters of the four NuiSI models of
``bench_models.bench_nuisi_vs_hmmlearn`` (needs ``../shared/data``), alternately with
``--baseline``'s if given, with the largest difference of their outputs.
"""

import argparse
import importlib.util
import subprocess
import sys
from functools import partial
from pathlib import Path

import numpy as np
from bench_models import N_ITER, _best_cpu_time, _best_time, _nuisi_training_sets, reference_data
from threadpoolctl import threadpool_limits

from hsmm_study.models import GaussianHSMM, _kernels, exactness, inference
from hsmm_study.models.durations import (
    duration_support,
    gaussian_logpmf,
    hazard,
    log_hazard,
    log_survival,
)

K, T = 8, 250
MAX_DURATIONS = (12, 96)


def _load(path):
    spec = importlib.util.spec_from_file_location("_kernels_baseline", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's disk cache finds the module by name
    spec.loader.exec_module(module)
    return module


def problem(max_duration, seed=0):
    """Random HSMM constants and log-emissions (T, K) of moderate spread."""
    rng = np.random.default_rng(seed)
    pi = rng.dirichlet(np.ones(K))
    A = rng.dirichlet(np.ones(K), size=K)
    np.fill_diagonal(A, 0.0)
    A /= A.sum(axis=1, keepdims=True)
    means = rng.uniform(2, max_duration * 0.7, K)
    logpmf = np.ascontiguousarray(gaussian_logpmf(means, means / 3, max_duration))
    log_b = rng.normal(scale=3.0, size=(T, K))
    h, r = hazard(logpmf)
    log_h, log_r = log_hazard(logpmf)
    lo, hi = duration_support(logpmf)
    with np.errstate(divide="ignore"):
        return dict(
            log_b=log_b, starts=np.array([0]), ends=np.array([T]), seqs=np.array([0]),
            pi=pi, A=A, log_pi=np.log(pi), log_A=np.ascontiguousarray(np.log(A)),
            h=np.ascontiguousarray(h), r=np.ascontiguousarray(r),
            log_h=np.ascontiguousarray(log_h), log_r=np.ascontiguousarray(log_r),
            lo=lo, hi=hi, pmf=np.ascontiguousarray(np.exp(logpmf)), logpmf=logpmf,
            log_final=np.ascontiguousarray(log_survival(logpmf)),
        )


def _log_forward(kern, p):
    """A zero-argument call of the exact HSMM forward (``hsmm_forward_log``): the
    per-state-reference kernel, or a baseline's older log-space one (other arguments)."""
    s, e, q = p["starts"], p["ends"], p["seqs"]
    try:
        kern.hsmm_forward_log(p["log_b"], s, e, q, p["pi"], p["A"], p["h"], p["r"],
                              p["log_final"], p["logpmf"], p["lo"], p["hi"])
    except TypeError:  # a baseline from before (log-space recursion, log arguments only)
        return lambda: kern.hsmm_forward_log(p["log_b"], s, e, q, p["log_pi"], p["log_A"],
                                             p["log_h"], p["log_r"], p["lo"], p["hi"])
    return lambda: kern.hsmm_forward_log(p["log_b"], s, e, q, p["pi"], p["A"], p["h"],
                                         p["r"], p["log_final"], p["logpmf"], p["lo"],
                                         p["hi"])


def calls(kern, p):
    """name -> zero-argument call of one kernel on problem ``p`` (the inputs of the
    backward passes and the filter step come from the matching forward pass)."""
    s, e, q = p["starts"], p["ends"], p["seqs"]
    # the HMM first: a baseline whose emission step does not say fastmath=False compiles it with
    # the flags of its first caller (strict here, as the package's is)
    hf = kern.hmm_forward(p["log_b"], s, e, p["pi"], p["A"])
    fwd = kern.hsmm_forward(p["log_b"], s, e, p["pi"], p["A"], p["h"], p["r"], p["lo"], p["hi"])
    _, _, sb, start, end, _ = fwd
    log_forward = _log_forward(kern, p)
    _, _, lsb, ls, le = log_forward()[:5]
    final = np.ascontiguousarray(np.exp(p["log_final"]))
    hlf = kern.hmm_forward_log(p["log_b"], s, e, q, p["log_pi"], p["log_A"])
    D = p["logpmf"].shape[1]

    def hsmm_filter():
        lp = np.full((K, D), -np.inf)
        for t in range(T):
            lp, _, _ = kern.hsmm_filter_step_log(lp, t == 0, p["log_b"][t], p["log_pi"],
                                                 p["log_A"], p["log_h"], p["log_r"],
                                                 p["lo"], p["hi"])
        return lp

    def hmm_filter():
        lp = np.full(K, -np.inf)
        for t in range(T):
            lp, _, _ = kern.hmm_filter_step_log(lp, t == 0, p["log_b"][t], p["log_pi"],
                                                p["log_A"])
        return lp

    return {
        "hsmm forward scaled": lambda: kern.hsmm_forward(
            p["log_b"], s, e, p["pi"], p["A"], p["h"], p["r"], p["lo"], p["hi"]),
        "hsmm forward up": lambda: kern.hsmm_forward_up(
            p["log_b"], s, e, q, p["pi"], p["A"], p["h"], p["r"], p["lo"], p["hi"], fwd[1],
            1e-9),
        "hsmm forward log": log_forward,
        "hsmm backward scaled": lambda: kern.hsmm_backward(
            sb, start, end, s, e, q, p["A"], p["pmf"], final, np.ones(1), p["lo"], p["hi"]),
        "hsmm backward log": lambda: kern.hsmm_backward_log(
            lsb, ls, le, s, e, q, p["log_A"], p["logpmf"], p["log_final"], np.zeros(1),
            p["lo"], p["hi"]),
        "hsmm filter step log (x T)": hsmm_filter,
        "hmm forward scaled": lambda: kern.hmm_forward(p["log_b"], s, e, p["pi"], p["A"]),
        "hmm forward up": lambda: kern.hmm_forward_up(p["log_b"], s, e, q, p["pi"], p["A"],
                                                      hf[1], 1e-9),
        "hmm forward log": lambda: kern.hmm_forward_log(p["log_b"], s, e, q, p["log_pi"],
                                                        p["log_A"]),
        "hmm backward scaled": lambda: kern.hmm_backward(hf[0], hf[2], s, e, q, p["A"]),
        "hmm backward log": lambda: kern.hmm_backward_log(hlf[2], hlf[3], s, e, q, p["log_A"]),
        "hmm filter step log (x T)": hmm_filter,
    }


def _max_difference(a, b):
    """Largest absolute difference over the (nested tuples of) arrays of two outputs,
    ``inf`` where their finite/infinite pattern differs."""
    a = a if isinstance(a, tuple) else (a,)
    b = b if isinstance(b, tuple) else (b,)
    worst = 0.0
    n = min(len(a), len(b))  # the exact forward now also returns its event counts
    for x, y in zip(a[:n], b[:n], strict=True):
        x, y = np.asarray(x, float), np.asarray(y, float)
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        if not np.array_equal(np.isfinite(x), np.isfinite(y)):
            return np.inf
        if not same.all():
            worst = max(worst, float(np.max(np.abs(x[~same] - y[~same]))))
    return worst


def em_fit_time(repeats):
    """One 8-state HSMM fit (max_duration 96, 40 iterations) on bench_models' data."""
    X, lengths = reference_data()
    model = GaussianHSMM(K, n_iter=N_ITER, tol=-np.inf, max_duration=96)
    model.fit(X[:500], lengths[:2])  # warm-up
    return _best_time(lambda: model.fit(X, lengths), repeats), model


def run(repeats, baseline):
    kernels = {"package": _kernels}
    if baseline:
        kernels["baseline"] = _load(baseline)
    print(f"{'kernel':<28} {'max_dur':>7} " + " ".join(f"{n + ' ms':>12}" for n in kernels)
          + ("   max |diff|" if baseline else ""))
    for D in MAX_DURATIONS:
        p = problem(D)
        table = {name: calls(kern, p) for name, kern in kernels.items()}
        for fn in (f for c in table.values() for f in c.values()):
            fn()  # compile / warm up
        for label in table["package"]:
            best = {name: np.inf for name in kernels}
            for _ in range(repeats):  # alternate, so both see the same load
                for name in kernels:
                    best[name] = min(best[name], _best_time(table[name][label], 1))
            line = f"{label:<28} {D:>7} " + " ".join(f"{1e3 * best[n]:>12.3f}" for n in kernels)
            if baseline:
                diff = _max_difference(table["package"][label](), table["baseline"][label]())
                line += f"   {diff:.1e}"
            print(line)
    sec, model = em_fit_time(max(1, repeats // 10))
    print(f"{'hsmm EM fit (15 x 250, 40 it)':<28} {96:>7} {1e3 * sec:>12.1f}   "
          f"final log-likelihood {model.monitor_.history[-1]:.12f}")


def nuisi_problems():
    """``(interaction, scaled forward arguments, backward arguments after the forward's
    outputs)`` at the fitted parameters of the four NuiSI default HSMMs."""
    out = []
    for name, sequences, k, kwargs in _nuisi_training_sets():
        X, lengths = np.vstack(sequences), np.array([len(s) for s in sequences])
        p = GaussianHSMM(k, **kwargs).fit(X, lengths).params_
        starts, ends = inference.sequence_bounds(lengths, X.shape[0])
        dc = exactness.duration_constants(p.duration_logpmf)
        A = exactness.read_only(p.transition_matrix)
        fwd = (inference.log_emission(p, X), starts, ends, exactness.read_only(p.initial_probs),
               A, dc.hazard, dc.continuation, dc.lo, dc.hi)
        bwd = (starts, ends, np.arange(starts.size), A, np.ascontiguousarray(np.exp(dc.logpmf)),
               np.ascontiguousarray(np.exp(dc.log_survival)), np.ones(starts.size), dc.lo,
               dc.hi)
        out.append((name, fwd, bwd))
    return out


def run_nuisi(repeats, baseline):
    """CPU ns per row of the scaled HSMM forward and backward kernels on the NuiSI models,
    the package's and ``baseline``'s alternately (the same load for both)."""
    kernels = {"package": _kernels}
    if baseline:
        kernels["baseline"] = _load(baseline)
    print(f"{'interaction':<20} " + " ".join(f"{n + ' fwd':>13} {n + ' bwd':>13}" for n in kernels)
          + ("   fwd ratio  bwd ratio  max |diff|" if baseline else "") + "   (ns/row)")
    for name, fwd_args, bwd_args in nuisi_problems():
        calls, outputs = {}, {}
        for label, kern in kernels.items():
            fwd = kern.hsmm_forward(*fwd_args)
            b_args = (fwd[2], fwd[3], fwd[4], *bwd_args)
            outputs[label] = fwd + kern.hsmm_backward(*b_args)
            calls[label] = (partial(kern.hsmm_forward, *fwd_args),
                            partial(kern.hsmm_backward, *b_args))
        best = {label: [np.inf, np.inf] for label in kernels}
        for _ in range(repeats):
            for label in kernels:
                for i in range(2):
                    best[label][i] = min(best[label][i], _best_cpu_time(calls[label][i], 3))
        rows = fwd_args[0].shape[0]
        line = f"{name:<20} " + " ".join(f"{1e9 * b[0] / rows:>13.1f} {1e9 * b[1] / rows:>13.1f}"
                                         for b in best.values())
        if baseline:
            ratio = [best["package"][i] / best["baseline"][i] for i in range(2)]
            diff = _max_difference(outputs["package"], outputs["baseline"])
            line += f"   {ratio[0]:>9.3f}  {ratio[1]:>9.3f}  {diff:.1e}"
        print(line, flush=True)


_COLD = """
import sys, time
t = time.perf_counter()
sys.path.insert(0, {here!r})
from bench_kernels import calls, problem
from hsmm_study.models import _kernels
for fn in calls(_kernels, problem(12)).values():
    fn()
print(f"{{time.perf_counter() - t:.2f}}")
"""


def cold_start():
    """Seconds of import + first call of every kernel in two fresh processes."""
    for run_number in (1, 2):
        code = _COLD.format(here=str(Path(__file__).resolve().parent))
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        print(f"fresh process {run_number}: import + first calls {out.stdout.strip()} s")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--baseline", default=None, help="another _kernels.py to time beside")
    parser.add_argument("--cold-start", action="store_true")
    parser.add_argument("--nuisi", action="store_true",
                        help="the scaled HSMM E-step kernels on the four fitted NuiSI models")
    args = parser.parse_args(argv)
    if args.cold_start:
        cold_start()
        return
    with threadpool_limits(1):
        if args.nuisi:
            run_nuisi(args.repeats, args.baseline)
        else:
            run(args.repeats, args.baseline)


if __name__ == "__main__":
    main()
