"""Model benchmark: EM speed against hmmlearn, filter-step time, HSMM fit memory.

Run ``.venv/bin/python benchmarks/bench_models.py`` (one BLAS thread: the Makefile's
``make bench`` sets it). The reference problem: 15 sequences x 250 steps, 12 dims,
3/5/8 states, 40 EM iterations forced (``tol=-inf`` here, ``tol=0`` for hmmlearn, whose
row states the iterations it ran); HSMM ``max_duration = 3 * ceil(250 / n_states)`` (the
package's earlier default rule, fixed here so that the rows stay comparable); times are the
best of ``repeats`` fits after a compile warm-up.
:func:`bench_hsmm_vs_hmmlearn_scaling` fits the 8-state HSMM (max_duration 94) and
hmmlearn's GaussianHMM with ``implementation='scaling'`` alternately in this process and
prints their per-iteration times and ratio (the issue's goal: <= 0.3; the ratio moves by a
few hundredths with the machine's load). :func:`bench_exact_fallback` counts how often
inference recomputes a sequence in log space on NuiSI (skipped without ``../shared/data``).
Each ``bench_*`` function returns rows ``(benchmark, setting, value, unit)``;
:data:`BENCHMARKS` lists the ones :func:`main` runs, so other layers append theirs.
"""

import argparse
import math
import time
import tracemalloc
import warnings
from functools import partial
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hsmm_study.models import exactness, inference
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM

N_SEQUENCES, N_STEPS, N_DIMS, N_LEADER_DIMS, N_ITER = 15, 250, 12, 6, 40
STATE_COUNTS = (3, 5, 8)
MEMORY_LENGTHS = (250, 1000, 4000)


def reference_data(n_sequences=N_SEQUENCES, n_steps=N_STEPS, n_dims=N_DIMS, seed=0):
    """Smooth two-actor-like trajectories: phase-warped sinusoids plus noise."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.5, 2.0, n_dims)
    phase = rng.uniform(0, 2 * np.pi, n_dims)
    demos = []
    for _ in range(n_sequences):
        u = np.sort(rng.uniform(0, 1, n_steps))
        u = np.linspace(0, 1, n_steps) * 0.7 + 0.3 * u
        demos.append(np.sin(2 * np.pi * freq * u[:, None] + phase)
                     + 0.05 * rng.standard_normal((n_steps, n_dims)))
    return np.vstack(demos), np.full(n_sequences, n_steps)


def max_duration_for(n_states, n_steps=N_STEPS):
    return 3 * math.ceil(n_steps / n_states)


def _best_time(fn, repeats, clock=time.perf_counter):
    best = np.inf
    for _ in range(repeats):
        t = clock()
        fn()
        best = min(best, clock() - t)
    return best


def _best_cpu_time(fn, repeats):
    """:func:`_best_time` in CPU seconds of this process (less moved by the load of other
    processes on a shared machine)."""
    return _best_time(fn, repeats, clock=time.process_time)


def _warm_up():
    X, lengths = reference_data(2, 30, 3)
    GaussianHMM(2, n_iter=2).fit(X, lengths)
    GaussianHSMM(2, n_iter=2, max_duration=10).fit(X, lengths)


def bench_hmm_fit(repeats=2):
    X, lengths = reference_data()
    rows = []
    for k in STATE_COUNTS:
        model = GaussianHMM(k, n_iter=N_ITER, tol=-np.inf)
        sec = _best_time(lambda m=model: m.fit(X, lengths), repeats)
        rows.append(("hsmm_study GaussianHMM fit", f"K={k}", 1e3 * sec / N_ITER, "ms/iter"))
    return rows


def bench_hsmm_fit(repeats=2):
    X, lengths = reference_data()
    rows = []
    for k in STATE_COUNTS:
        d = max_duration_for(k)
        model = GaussianHSMM(k, n_iter=N_ITER, tol=-np.inf, max_duration=d)
        sec = _best_time(lambda m=model: m.fit(X, lengths), repeats)
        rows.append(("hsmm_study GaussianHSMM fit", f"K={k} max_duration={d}",
                     1e3 * sec / N_ITER, "ms/iter"))
    return rows


def bench_hmmlearn_fit(repeats=2):
    """hmmlearn's GaussianHMM, covariance 'full', n_iter=40, tol=0 (no early stop here)."""
    from hmmlearn.hmm import GaussianHMM as HmmlearnHMM

    X, lengths = reference_data()
    rows = []
    for k in STATE_COUNTS:
        def fit(k=k):
            model = HmmlearnHMM(n_components=k, covariance_type="full", n_iter=N_ITER,
                                tol=0.0, random_state=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model.fit(X, lengths)
            return model

        sec = _best_time(fit, repeats)
        n_iter = len(fit().monitor_.history)
        rows.append(("hmmlearn GaussianHMM fit", f"K={k} ({n_iter} iter)",
                     1e3 * sec / n_iter, "ms/iter"))
    return rows


def fit_hmmlearn_scaling(n_states, X, lengths):
    """hmmlearn's GaussianHMM, full covariances, ``implementation='scaling'``,
    ``N_ITER`` iterations, tol 0, fitted to ``X, lengths``."""
    from hmmlearn.hmm import GaussianHMM as HmmlearnHMM

    model = HmmlearnHMM(n_components=n_states, covariance_type="full", n_iter=N_ITER,
                        tol=0.0, random_state=0, implementation="scaling")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(X, lengths)
    return model


def bench_hsmm_vs_hmmlearn_scaling(repeats=3, n_states=8, max_duration=94):
    """One HSMM EM iteration against one hmmlearn GaussianHMM iteration with
    ``implementation='scaling'`` on the same data, fitted alternately in this process
    (best of ``repeats`` each), and their ratio (the issue's goal: <= 0.3)."""
    X, lengths = reference_data()
    hsmm = GaussianHSMM(n_states, n_iter=N_ITER, tol=-np.inf, max_duration=max_duration)

    def fit_hmmlearn():
        return fit_hmmlearn_scaling(n_states, X, lengths)

    n_iter = len(fit_hmmlearn().monitor_.history)
    best_hsmm, best_ref = np.inf, np.inf
    for _ in range(repeats):
        best_hsmm = min(best_hsmm, _best_time(lambda: hsmm.fit(X, lengths), 1) / N_ITER)
        best_ref = min(best_ref, _best_time(fit_hmmlearn, 1) / n_iter)
    setting = f"K={n_states} max_duration={max_duration}"
    return [("hsmm_study GaussianHSMM fit (side by side)", setting, 1e3 * best_hsmm, "ms/iter"),
            ("hmmlearn GaussianHMM fit, scaling (side by side)", f"K={n_states} ({n_iter} iter)",
             1e3 * best_ref, "ms/iter"),
            ("HSMM / hmmlearn-scaling iteration time", setting, best_hsmm / best_ref, "ratio")]


def bench_filter_step(repeats=20, n_steps=N_STEPS):
    """``inference.filter_step`` on the 6-dim leader marginal of an 8-state HSMM."""
    X, lengths = reference_data()
    k = 8
    params = GaussianHSMM(k, n_iter=5, max_duration=max_duration_for(k)).fit(X, lengths).params_
    leader = params.marginal(np.arange(N_LEADER_DIMS))
    log_b = inference.log_emission(leader, X[:n_steps, :N_LEADER_DIMS])

    def run():
        state = inference.filter_init(leader)
        for row in log_b:
            state, _, _ = inference.filter_step(leader, state, row)

    run()  # warm up
    sec = _best_time(run, repeats)
    return [("inference.filter_step (HSMM, leader 6 dims)", f"K={k}",
             1e6 * sec / n_steps, "us/step")]


def bench_hsmm_memory(lengths=MEMORY_LENGTHS, n_states=8, n_iter=3):
    """Peak traced memory of one HSMM fit on one sequence of T steps (max_duration fixed)."""
    rows = []
    d = max_duration_for(n_states)
    for T in lengths:
        X, _ = reference_data(1, T)
        model = GaussianHSMM(n_states, n_iter=n_iter, tol=-np.inf, max_duration=d)
        tracemalloc.start()
        model.fit(X, [T])
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append(("GaussianHSMM fit peak memory", f"T={T} K={n_states} max_duration={d}",
                     peak / 2**20, "MiB"))
    return rows


def bench_streaming_step(repeats=20, n_steps=N_STEPS):
    """``StreamingPredictor.step`` (filter + GMR), 6-dim leader of a 12-dim joint HSMM."""
    from hsmm_study.interaction.prediction import StreamingPredictor

    X, lengths = reference_data()
    leader_dims, follower_dims = np.arange(N_LEADER_DIMS), np.arange(N_LEADER_DIMS, N_DIMS)
    rows = []
    for k in STATE_COUNTS:
        params = GaussianHSMM(k, n_iter=5, max_duration=max_duration_for(k)).fit(X, lengths).params_
        predictor = StreamingPredictor(params, leader_dims, follower_dims)
        leader = X[:n_steps, :N_LEADER_DIMS]

        def run(predictor=predictor, leader=leader):
            state = predictor.reset()
            for row in leader:
                state, _, _ = predictor.step(state, row)

        run()
        sec = _best_time(run, repeats)
        rows.append(("StreamingPredictor.step (HSMM, leader 6 of 12 dims)", f"K={k}",
                     1e6 * sec / n_steps, "us/step"))
    return rows


#: NuiSI beside the checkout (``../shared/data``); :func:`bench_exact_fallback` skips without it
NUISI = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "nuisi" / "traj_data.npz"


def bench_exact_fallback(regs=(1e-2, 1e-4, 1e-6, 1e-8), n_states=6,
                         scales=("data", "absolute")):
    """How often the forward bound leaves a sequence's scaled pass uncertified: during EM of
    one HSMM per NuiSI interaction, and when scoring the wrong-class test demos (score,
    then the 9-dim leader filter), and how many of the flagged scoring passes the
    upper-bound pass certifies (the rest run in log space). Rows: flagged / all sequence
    passes, certified / flagged, for the default data-relative ``reg`` and the absolute
    one."""
    if not NUISI.exists():
        return []
    data = np.load(NUISI, allow_pickle=True)
    train = [(np.asarray(x, float), int(y)) for x, y in zip(data["train_data"],
                                                             data["train_labels"], strict=True)]
    test = [(np.asarray(x, float), int(y)) for x, y in zip(data["test_data"],
                                                            data["test_labels"], strict=True)]
    counts, certified = {}, {}
    original, original_upper = exactness.needs_log_space, exactness.upper_certifies

    def counting(fn, store):
        """``fn`` (returning a boolean array), tallying its trues and size per phase."""
        def wrapped(*args, **kwargs):
            out = fn(*args, **kwargs)
            total = store.setdefault(phase[0], [0, 0])
            total[0] += int(out.sum())
            total[1] += out.size
            return out
        return wrapped

    phase = ["train"]
    rows = []
    exactness.needs_log_space = counting(original, counts)
    exactness.upper_certifies = counting(original_upper, certified)
    try:
        for scale, reg in ((scale, reg) for scale in scales for reg in regs):
            counts.clear()
            for label in range(4):
                phase[0] = "train"
                X = np.vstack([x for x, y in train if y == label])
                lengths = [len(x) for x, y in train if y == label]
                params = GaussianHSMM(n_states, reg=reg, reg_scale=scale).fit(X, lengths).params_
                phase[0] = "score"
                leader = params.marginal(np.arange(9))
                for x, y in test:
                    if y != label:
                        inference.score(params, inference.log_emission(params, x))
                        inference.filter_states(leader, inference.log_emission(leader, x[:, :9]))
            for name, key in (("EM on the training demos", "train"),
                              ("wrong-class score + leader filter", "score")):
                flagged, total = counts.get(key, (0, 0))
                rows.append((f"NuiSI forward bound flags, {name}",
                             f"K={n_states} reg={reg:g} ({scale})",
                             100.0 * flagged / max(total, 1), f"% of {total}"))
            ok, tried = certified.get("score", (0, 0))
            rows.append(("NuiSI flagged wrong-class passes the upper pass certifies",
                         f"K={n_states} reg={reg:g} ({scale})", 100.0 * ok / max(tried, 1),
                         f"% of {tried}"))
            certified.clear()
    finally:
        exactness.needs_log_space = original
        exactness.upper_certifies = original_upper
    return rows


def _nuisi_training_sets():
    """``(interaction, sequences, n_states, estimator kwargs)`` of the NuiSI training sets
    as the experiments fit them (the package's dataset loading, the default model config);
    nothing without ``../shared/data``."""
    if not NUISI.exists():
        return []
    from hydra import compose, initialize_config_dir

    from hsmm_study.config import CONF_DIR, register_configs
    from hsmm_study.experiments import loading
    from hsmm_study.interaction.fitting import model_kwargs, n_states_for

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=model_comparison", "dataset=nuisi"])
    _, obs = loading.load_observations(cfg, velocity=True)
    kwargs = model_kwargs(cfg.model, feature_variance=obs.feature_variance)
    return [(name, obs.train[name], n_states_for(cfg.model, name), kwargs)
            for name in obs.interactions]


def _e_step_flops(starts, ends, hi) -> float:
    """Floating-point operations of one HSMM E-step's two kernels: per (step, state) the
    forward's reachable cells ``min(hi_k, t - t0 + 1)`` at 5 (shift 2, mass and hazard
    sums 3) and the backward's ``min(hi_k, T_s - t)`` at 6 (shift 1, segment terms 5)."""
    total = 0.0
    for t0, t1 in zip(starts, ends, strict=True):
        # the forward's t - t0 + 1 and the backward's T_s - t both run over 1 … T_s
        total += 11.0 * np.minimum(hi[None, :], np.arange(1, t1 - t0 + 1)[:, None]).sum()
    return total


def _kernel_times(log_b, starts, ends, params, repeats=5) -> tuple[float, float, float]:
    """CPU seconds of the scaled HSMM forward and backward kernels alone (the E-step's
    certification and log-space passes left out) at ``params``, and the reachable
    (state, duration) cells they visit per row (``_e_step_flops``' count over 11)."""
    from hsmm_study.models import _kernels
    from hsmm_study.models.durations import log_survival

    dc = exactness.duration_constants(params.duration_logpmf)
    pi = exactness.read_only(params.initial_probs)
    A = exactness.read_only(params.transition_matrix)
    fwd_args = (log_b, starts, ends, pi, A, dc.hazard, dc.continuation, dc.lo, dc.hi)
    fwd = _kernels.hsmm_forward(*fwd_args)
    final = np.ascontiguousarray(np.exp(log_survival(dc.logpmf)))
    bwd_args = (fwd[2], fwd[3], fwd[4], starts, ends, np.arange(starts.size), A,
                np.ascontiguousarray(np.exp(dc.logpmf)), final, np.ones(starts.size), dc.lo,
                dc.hi)
    _kernels.hsmm_backward(*bwd_args)
    t_fwd = _best_cpu_time(partial(_kernels.hsmm_forward, *fwd_args), repeats)
    t_bwd = _best_cpu_time(partial(_kernels.hsmm_backward, *bwd_args), repeats)
    return t_fwd, t_bwd, _e_step_flops(starts, ends, dc.hi) / 11.0 / log_b.shape[0]


def flop_ceiling(n=512, repeats=2000) -> float:
    """GFLOP/s of a compiled multiply-add loop over two L1-resident arrays (one core,
    vectorised: the practical ceiling of loops like the kernels')."""
    from numba import njit

    @njit(fastmath={"nsz", "arcp", "contract", "reassoc"})
    def kernel(x, y, reps):
        acc = 0.0
        for _ in range(reps):
            for i in range(x.shape[0]):
                acc += x[i] * y[i]
            x[0] += 1e-300  # keep the repetitions
        return acc

    x, y = np.random.default_rng(0).random((2, n))
    kernel(x, y, 1)
    best = _best_cpu_time(lambda: kernel(x, y, repeats), 5)
    return 2.0 * n * repeats / best / 1e9


def bench_nuisi_vs_hmmlearn(repeats=5):
    """Per NuiSI interaction: CPU seconds per EM iteration of the default HSMM (default states,
    data-driven max_duration, the experiments' reg; time / E-steps run) and of hmmlearn's
    GaussianHMM with ``implementation='scaling'`` (same states, full covariances, 40
    iterations, tol 0), fitted alternately; their ratio (issue 19: <= 0.35), the HSMM's
    final log-likelihood (to compare code versions), the E-step alone at the fitted
    parameters against the same hmmlearn iteration (the part of the ratio that the
    kernels set), the E-step kernels' flop rate next to :func:`flop_ceiling`, and the
    scaled forward and backward kernels' CPU per row and per reachable cell
    (:func:`_kernel_times`)."""
    rows = []
    sets = _nuisi_training_sets()
    if not sets:
        return rows
    ceiling = flop_ceiling()
    rows.append(("multiply-add ceiling (one core)", "L1-resident", ceiling, "GFLOP/s"))
    for name, sequences, k, kwargs in sets:
        X, lengths = np.vstack(sequences), np.array([len(s) for s in sequences])
        hsmm = GaussianHSMM(k, **kwargs)

        def fit_ref(k=k, X=X, lengths=lengths):
            return fit_hmmlearn_scaling(k, X, lengths)

        n_ref = len(fit_ref().monitor_.history)
        hsmm.fit(X, lengths)
        n_hsmm = len(hsmm.monitor_.history)
        best_hsmm, best_ref = np.inf, np.inf
        for _ in range(repeats):
            best_hsmm = min(best_hsmm, _best_cpu_time(partial(hsmm.fit, X, lengths), 1) / n_hsmm)
            best_ref = min(best_ref, _best_cpu_time(fit_ref, 1) / n_ref)
        starts, ends = inference.sequence_bounds(lengths, X.shape[0])
        p = hsmm.params_
        log_b = inference.log_emission(p, X)
        args = (log_b, starts, ends, p.initial_probs, p.transition_matrix, p.duration_logpmf)
        inference.hsmm_posteriors_arrays(*args)
        e_step = _best_cpu_time(partial(inference.hsmm_posteriors_arrays, *args), 5)
        flops = _e_step_flops(starts, ends, exactness.duration_constants(p.duration_logpmf).hi)
        t_fwd, t_bwd, cells = _kernel_times(log_b, starts, ends, p)
        n_rows = X.shape[0]
        setting = f"{name} K={k} max_duration={p.max_duration} ({n_hsmm} it)"
        rows += [("NuiSI HSMM EM iteration", setting, 1e3 * best_hsmm, "ms/iter"),
                 ("NuiSI hmmlearn scaling iteration", f"{name} K={k}", 1e3 * best_ref,
                  "ms/iter"),
                 ("NuiSI HSMM / hmmlearn-scaling iteration", name, best_hsmm / best_ref,
                  "ratio"),
                 ("NuiSI HSMM final log-likelihood", name, hsmm.monitor_.log_likelihood[-1],
                  "nats"),
                 ("NuiSI HSMM E-step (final params) / hmmlearn-scaling iteration", name,
                  e_step / best_ref, "ratio"),
                 ("NuiSI HSMM E-step kernels (final params)", name, flops / e_step / 1e9,
                  "GFLOP/s"),
                 ("NuiSI HSMM scaled forward kernel (final params)", name,
                  1e9 * t_fwd / n_rows, "ns/row"),
                 ("NuiSI HSMM scaled backward kernel (final params)", name,
                  1e9 * t_bwd / n_rows, "ns/row"),
                 ("NuiSI HSMM reachable cells (final params)", name, cells, "cells/row"),
                 ("NuiSI HSMM forward + backward kernels per cell", name,
                  1e9 * (t_fwd + t_bwd) / n_rows / cells, "ns/cell")]
    return rows


def _timed_sections(fit, sections) -> dict:
    """CPU seconds spent in each ``(label, owner, attribute)`` of ``sections`` (module or
    class attributes, wrapped for the call and restored) while ``fit()`` runs."""
    spent = dict.fromkeys((label for label, _, _ in sections), 0.0)
    saved = []

    def timed(label, fn):
        def call(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] += time.process_time() - start
        return call

    for label, owner, name in sections:
        saved.append((owner, name, owner.__dict__[name]))
        setattr(owner, name, timed(label, getattr(owner, name)))
    try:
        fit()
    finally:
        for owner, name, original in reversed(saved):
            setattr(owner, name, original)
    return spent


def bench_nuisi_em_sections(repeats=3):
    """Per NuiSI interaction (the fits of :func:`bench_nuisi_vs_hmmlearn`): CPU µs per EM
    iteration in each part of a fit, by timing wrappers (which add about a microsecond
    per call): the two E-step kernels, the E-step's Python around them, the emission
    densities, the Gaussian M-step, the covariance log-prior, the other M-steps
    (transitions, durations) and the rest (set-up, Cholesky, bookkeeping)."""
    from hsmm_study.models import _kernels, em

    rows = []
    sections = [("E-step kernels", _kernels, "hsmm_forward"),
                ("E-step kernels", _kernels, "hsmm_backward"),
                ("E-step", GaussianHSMM, "_e_step"),
                ("emission densities", _kernels, "gaussian_log_density"),
                ("Gaussian M-step", em, "weighted_gaussians"),
                ("covariance log-prior", em, "covariance_log_prior"),
                ("other M-steps", GaussianHSMM, "_m_step")]
    for name, sequences, k, kwargs in _nuisi_training_sets():
        X, lengths = np.vstack(sequences), np.array([len(s) for s in sequences])
        model = GaussianHSMM(k, **kwargs).fit(X, lengths)
        n_iter = len(model.monitor_.history)
        best = None
        for _ in range(repeats):
            start = time.process_time()
            spent = _timed_sections(partial(model.fit, X, lengths), sections)
            spent["total"] = time.process_time() - start
            if best is None or spent["total"] < best["total"]:
                best = spent
        kernels = best["E-step kernels"]
        parts = {"E-step kernels": kernels, "E-step Python": best.pop("E-step") - kernels}
        parts.update((label, best[label]) for label in
                     ("emission densities", "Gaussian M-step", "covariance log-prior",
                      "other M-steps"))
        parts["rest of the fit"] = best["total"] - sum(parts.values())
        parts["outside the E-step kernels"] = best["total"] - kernels
        rows += [(f"NuiSI HSMM EM iteration: {label}", name, 1e6 * value / n_iter, "us/iter")
                 for label, value in parts.items()]
    return rows


def _single_model_kernel_args(n_per_interaction=6):
    """The model comparison's 19-state single model, fitted on the first
    ``n_per_interaction`` training demos of each NuiSI interaction: its scaled forward's
    arguments, the backward's after them, and ``(starts, ends, hi)``; ``None`` without
    ``../shared/data``."""
    sets = _nuisi_training_sets()
    if not sets:
        return None
    sequences = [s for _, seqs, _, _ in sets for s in seqs[:n_per_interaction]]
    n_states = sum(k for _, _, k, _ in sets)
    X, lengths = np.vstack(sequences), np.array([len(s) for s in sequences])
    p = GaussianHSMM(n_states, **sets[0][3]).fit(X, lengths).params_
    starts, ends = inference.sequence_bounds(lengths, X.shape[0])
    dc = exactness.duration_constants(p.duration_logpmf)
    A = exactness.read_only(p.transition_matrix)
    fwd = (inference.log_emission(p, X), starts, ends, exactness.read_only(p.initial_probs), A,
           dc.hazard, dc.continuation, dc.lo, dc.hi)
    bwd = (starts, ends, np.arange(starts.size), A, np.ascontiguousarray(np.exp(dc.logpmf)),
           np.ascontiguousarray(np.exp(dc.log_survival)), np.ones(starts.size), dc.lo, dc.hi)
    return fwd, bwd, (starts, ends, dc.hi)


def bench_single_model_rows(repeats=5):
    """The 19-state single model of the model comparison (:func:`_single_model_kernel_args`):
    CPU ns per row of the scaled HSMM forward and backward at its fitted parameters, and
    with every support cut to duration 1 (the same emissions, normalisers and K x K
    transition work per row, no duration cells beyond the first), and its reachable
    (state, duration) cells per row."""
    from hsmm_study.models import _kernels

    problem = _single_model_kernel_args()
    if problem is None:
        return []
    fwd, bwd, (starts, ends, hi) = problem
    log_b = fwd[0]
    T, K = log_b.shape
    D = fwd[5].shape[1]
    first = np.zeros((K, D))
    first[:, 0] = 1.0
    one = np.ones(K, dtype=fwd[7].dtype)
    cut_fwd = (*fwd[:5], exactness.read_only(first), exactness.read_only(np.zeros((K, D))),
               one, one)
    cut_bwd = (*bwd[:4], np.ascontiguousarray(first), np.ascontiguousarray(first), bwd[6], one,
               one)
    rows = []
    for label, f_args, b_args in (("fitted supports", fwd, bwd),
                                  ("supports cut to d = 1", cut_fwd, cut_bwd)):
        out = _kernels.hsmm_forward(*f_args)
        b_all = (exactness.read_only(out[2]), exactness.read_only(out[3]),
                 exactness.read_only(out[4]), *b_args)
        for name, call in (("forward", partial(_kernels.hsmm_forward, *f_args)),
                           ("backward", partial(_kernels.hsmm_backward, *b_all))):
            rows.append((f"single model (K={K}) scaled {name}, {label}", f"T={T}",
                         1e9 * _best_cpu_time(call, repeats) / T, "ns/row"))
    cells = sum(np.minimum(hi[None, :], np.arange(1, t1 - t0 + 1)[:, None]).sum()
                for t0, t1 in zip(starts, ends, strict=True))
    rows.append((f"single model (K={K}) reachable cells per row (forward)", f"T={T}",
                 cells / T, "cells"))
    return rows


#: the benchmarks :func:`main` runs, in order (append a ``bench_*`` function to add rows)
BENCHMARKS = [bench_hmm_fit, bench_hsmm_fit, bench_hmmlearn_fit, bench_hsmm_vs_hmmlearn_scaling,
              bench_filter_step, bench_hsmm_memory, bench_streaming_step, bench_exact_fallback,
              bench_nuisi_vs_hmmlearn, bench_nuisi_em_sections, bench_single_model_rows]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None,
                        help="names of bench_* functions to run (default: all)")
    args = parser.parse_args(argv)
    known = [b.__name__ for b in BENCHMARKS]
    unknown = sorted(set(args.only or ()) - set(known))
    if unknown or args.only == []:
        parser.error(f"--only {' '.join(unknown) or '(nothing)'}: not a benchmark; the "
                     f"benchmarks are {', '.join(known)} (names separated by spaces)")
    selected = [b for b in BENCHMARKS if args.only is None or b.__name__ in args.only]
    with threadpool_limits(1):
        _warm_up()
        rows = [row for bench in selected for row in bench()]
    width = max(len(r[0]) for r in rows)
    setting_width = max(len(r[1]) for r in rows)
    print(f"{'benchmark':<{width}}  {'setting':<{setting_width}}  {'value':>10}  unit")
    for name, setting, value, unit in rows:
        print(f"{name:<{width}}  {setting:<{setting_width}}  {value:>14.10g}  {unit}")


if __name__ == "__main__":
    main()
