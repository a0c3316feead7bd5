"""Scoring benchmark: ``score()`` of a sequence the model fits well against one it fits
badly (issue 19: the ratio <= 1.5).

Run ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scoring.py``. The problem: an
8-state HSMM (default max_duration) fitted to ``bench_models``' reference data (15 x 250
frames, 12 dims); the well-fitted sequence is its first training sequence, the badly
fitted one the first sequence of the same generator with another seed (other
frequencies and phases: a sequence from another source, as in wrong-class scoring).
Times are the best of ``--repeats`` calls of each, alternately; the script also prints
whether the badly fitted score needed the exact forward (and how many of its state-steps
left the linear arithmetic), and the badly fitted sequence's exact, upper-bound and scaled
forward kernels alone.
"""

import argparse

import numpy as np
from bench_models import _best_time, reference_data
from threadpoolctl import threadpool_limits

from hsmm_study.models import GaussianHSMM, _kernels, exactness, inference

K, T = 8, 250


def problem():
    X, lengths = reference_data()
    model = GaussianHSMM(K, random_state=0).fit(X, lengths)
    other, _ = reference_data(seed=1)
    return model, X[:T], other[:T]


def run(repeats):
    model, good, bad = problem()
    model.score(good)
    model.score(bad)  # compile / warm up
    best = {"well fitted": np.inf, "badly fitted": np.inf}
    for _ in range(repeats):
        best["well fitted"] = min(best["well fitted"], _best_time(lambda: model.score(good), 1))
        best["badly fitted"] = min(best["badly fitted"], _best_time(lambda: model.score(bad), 1))
    print(f"score() K={K} D={good.shape[1]} T={T} max_duration={model.max_duration_}")
    for name, sec in best.items():
        print(f"  {name:<14} {1e3 * sec:8.3f} ms")
    print(f"  ratio          {best['badly fitted'] / best['well fitted']:8.2f}")
    log_b = inference.log_emission(model.params_, bad)
    ran = []
    original = _kernels.hsmm_forward_log
    _kernels.hsmm_forward_log = lambda *a: ran.append(original(*a)[-1]) or original(*a)
    try:
        fast = inference.score(model.params_, log_b)
    finally:
        _kernels.hsmm_forward_log = original
    events = (f"ran ({ran[0][0]} rebases, {ran[0][1]} end masses in log space, "
              f"{ran[0][2]} raises of {K * T} state-steps)" if ran else "not needed")
    print(f"  badly fitted: exact forward {events}, log-likelihood {fast:.10f}")
    p = model.params_
    dc = exactness.duration_constants(p.duration_logpmf)
    bounds = (np.array([0]), np.array([T]))
    A = exactness.read_only(p.transition_matrix)
    args = (log_b, *bounds, np.array([0]), exactness.read_only(p.initial_probs), A,
            dc.hazard, dc.continuation, dc.log_survival, dc.logpmf, dc.lo, dc.hi)
    scaled = (log_b, *bounds, p.initial_probs, A, dc.hazard, dc.continuation, dc.lo, dc.hi)
    lower_log_c = _kernels.hsmm_forward(*scaled)[1]
    upper = (log_b, *bounds, np.array([0]), p.initial_probs, A, *dc.upper_pair, dc.lo, dc.hi,
             lower_log_c, exactness.EXACT_RTOL)  # as inference runs it (it stops early)
    print(f"  badly fitted kernels: exact forward "
          f"{1e3 * _best_time(lambda: _kernels.hsmm_forward_log(*args), repeats):.3f} ms, "
          f"upper-bound pass "
          f"{1e3 * _best_time(lambda: _kernels.hsmm_forward_up(*upper), repeats):.3f} ms, "
          f"scaled {1e3 * _best_time(lambda: _kernels.hsmm_forward(*scaled), repeats):.3f} ms")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args(argv)
    with threadpool_limits(1):
        run(args.repeats)


if __name__ == "__main__":
    main()
