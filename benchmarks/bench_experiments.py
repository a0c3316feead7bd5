"""Benchmarks of the experiments on NuiSI (``../shared/data/nuisi``).

Default: times one repeat of the report's model comparison (batches of 6: every approach,
all interactions, training and evaluation) on one core, each approach on its own, and one
repeat of the report's classifier experiment; extrapolates the R-repeat experiments on
``--n-jobs`` processes from them: a run computes each distinct task (a fit on one batch, and
its evaluation) once however many repeats draw it (``runner.run_planned``), so the
extrapolation counts the distinct tasks of the run's R repeats, each at its approach's mean
task time. ``--measure R`` also runs both experiments through their ``run`` (wall time,
with statistics and figures). Prints a table.

``--overhead``: the fixed overhead of each repeated experiment, everything but its repeats
(interpreter start, imports, config composition, data, statistics, tables, figures,
manifest): ``hsmm-study experiment=report/<name> repeats=2 n_jobs=1`` in a fresh process,
its CPU time minus the CPU time spent inside the repeats (numba's cache warm); with
``--parts`` also where it goes (start-up, CLI and Hydra, job set-up, the run's own work,
figures, the end; and the cyclic garbage collector's share of them).

``--single R``: the ``single_model`` fit (one HSMM with the states of all interactions) of
each of the first R repeats of the report's model comparison: CPU seconds, iterations and
CPU ms per iteration in each max_duration phase (``monitor_.max_durations``), and the
share of the two E-step kernels.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_experiments.py [--measure 100]
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_experiments.py --overhead [--parts]
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_experiments.py --single 10
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from threadpoolctl import threadpool_limits

from hsmm_study.config import APPROACHES, CONF_DIR
from hsmm_study.data.observations import build_observations, feature_spec
from hsmm_study.experiments import classifier_accuracy, loading, model_comparison, runner

REPO = Path(__file__).resolve().parents[1]
NUISI = REPO.parent / "shared" / "data" / "nuisi"
#: The experiments with repeats whose fixed overhead ``--overhead`` measures.
OVERHEAD_EXPERIMENTS = ("model_comparison", "classifier_accuracy", "noise_test",
                        "regularisation")


def report_config(name: str, repeats: int, n_jobs: int):
    """The report's config of experiment ``name`` with ``repeats`` and ``n_jobs``."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=[
            f"experiment=report/{name}", f"dataset.root={NUISI}", f"repeats={repeats}",
            f"n_jobs={n_jobs}"])


#: The child of ``--overhead``: ``hsmm-study`` in a clean process (none of this script's
#: imports), counting the CPU time inside the repeats (``runner._one_repeat`` of
#: ``run_repeats``; all of ``run_planned``, which in one process does nothing but plan, run
#: and assemble the repeats' tasks; tqdm, which both import lazily, imported first) and
#: where the rest goes: CPU seconds at the phase boundaries (``hsmm_study.cli`` imported,
#: ``jobs.run_job`` entered, the experiment's ``run`` entered and left, ``run_job`` left),
#: inside the experiment's figure function (``_figures`` or ``_figure`` of its module) and
#: inside the cyclic garbage collector (``gc.callbacks``) outside the repeats. Prints them
#: as JSON. argv: experiment name, NuiSI folder, output folder.
OVERHEAD_CHILD = """
import dataclasses, gc, json, os, resource, sys, time
name, nuisi, out = sys.argv[1:4]
cpu = time.process_time
marks, inside, gc_cpu, state = {}, {"repeats": 0.0, "figures": 0.0}, [0.0, 0.0], {}
def collector(phase, info):
    if phase == "start":
        state["gc"] = cpu()
    else:
        gc_cpu[0 if state.get("repeating") else 1] += cpu() - state["gc"]
gc.callbacks.append(collector)
import tqdm
from hsmm_study import cli
from hsmm_study.experiments import jobs, runner
marks["cli imported"] = cpu()
def counted(function, part):
    def timed(*args, **kwargs):
        start, state["repeating"] = cpu(), part == "repeats"
        try:
            return function(*args, **kwargs)
        finally:
            inside[part] += cpu() - start
            state["repeating"] = False
    return timed
def marked(function, before, after):
    def timed(*args, **kwargs):
        marks[before] = cpu()
        try:
            return function(*args, **kwargs)
        finally:
            marks[after] = cpu()
    return timed
runner._one_repeat = counted(runner._one_repeat, "repeats")
runner.run_planned = counted(runner.run_planned, "repeats")
def experiment(entry_name):
    entry = find(entry_name)
    module = sys.modules[entry.run.__module__]
    for figures in ("_figures", "_figure"):
        if hasattr(module, figures):
            setattr(module, figures, counted(getattr(module, figures), "figures"))
    return dataclasses.replace(entry, run=marked(entry.run, "run entered", "run left"))
find, jobs.experiment = jobs.experiment, experiment
jobs.run_job = marked(jobs.run_job, "job entered", "job left")
sys.argv = ["hsmm-study", f"experiment=report/{name}", f"dataset.root={nuisi}", "repeats=2",
            "n_jobs=1", f"hydra.run.dir={out}"]
with open(os.devnull, "w") as quiet:
    stdout, sys.stdout = sys.stdout, quiet
    try:
        code = cli.main()
    finally:
        sys.stdout = stdout
if code:
    raise SystemExit(f"hsmm-study {' '.join(sys.argv[1:])} exited with {code}")
usage = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"total": usage.ru_utime + usage.ru_stime, "end": cpu(), "marks": marks,
                  "gc": {"repeats": gc_cpu[0], "outside": gc_cpu[1]}, **inside}))
"""


def overhead_parts(cpu: dict) -> list[tuple[str, float]]:
    """The parts of one ``OVERHEAD_CHILD`` run's fixed overhead, CPU seconds."""
    marks = cpu["marks"]
    in_run = marks["run left"] - marks["run entered"]
    return [
        ("  start-up: interpreter, importing cli, jobs and runner (Hydra, pandas, numba, "
         "scipy.linalg)", marks["cli imported"]),
        ("  CLI and Hydra until the job (composition, validation)",
         marks["job entered"] - marks["cli imported"]),
        ("  job set-up (importing the experiment, inputs, lock)",
         marks["run entered"] - marks["job entered"]),
        ("  the run outside repeats and figures (data, statistics, tables)",
         in_run - cpu["repeats"] - cpu["figures"]),
        ("  the figures (drawing, saving, importing matplotlib)", cpu["figures"]),
        ("  after the run (results, manifest)",
         cpu["total"] - marks["run left"]),
        ("  of all these: the cyclic garbage collector", cpu["gc"]["outside"]),
    ]


def overhead_rows(names, parts: bool = False) -> list[tuple[str, float]]:
    """Per experiment: a fresh process's CPU seconds outside its repeats (and, with
    ``parts``, where they go: :func:`overhead_parts`)."""
    rows = []
    for name in names:
        with tempfile.TemporaryDirectory() as out:
            done = subprocess.run([sys.executable, "-c", OVERHEAD_CHILD, name, str(NUISI), out],
                                  capture_output=True, text=True, check=True)
        cpu = json.loads(done.stdout.strip().splitlines()[-1])
        rows.append((f"{name}: fixed overhead (CPU, 2 repeats took {cpu['repeats']:.2f} s)",
                     cpu["total"] - cpu["repeats"]))
        if parts:
            rows.extend(overhead_parts(cpu))
    return rows


def print_rows(title: str, rows) -> None:
    width = max(len(name) for name, _ in rows)
    print(title)
    print(f"{'what':<{width}}  seconds")
    for name, seconds in rows:
        print(f"{name:<{width}}  {seconds:7.2f}")


def time_repeat(cfg, obs_pv, obs_p, approaches, n_runs: int) -> list[float]:
    times = []
    with threadpool_limits(limits=1):
        for run in range(n_runs):
            rng = np.random.default_rng(run)
            start = time.perf_counter()
            model_comparison._one_repeat(run, rng, cfg, obs_pv, obs_p, list(approaches))
            times.append(time.perf_counter() - start)
    return times


def time_classifier_repeat(cfg, obs, n_runs: int) -> list[float]:
    """Seconds of one repeat of the report's classifier experiment, on one core."""
    times = []
    with threadpool_limits(limits=1):
        for run in range(n_runs + 1):  # the first loads the kernels for this feature set
            start = time.perf_counter()
            classifier_accuracy._one_repeat(run, np.random.default_rng(run), cfg, obs)
            times.append(time.perf_counter() - start)
    return times[1:]


def distinct_tasks(planned, cfg, n_repeats: int, args: tuple) -> tuple[Counter, int]:
    """Per first key field (the approach, or the interaction): the distinct tasks of a run of
    ``n_repeats`` repeats, and the sum over repeats of each one's distinct tasks."""
    keys = [dict.fromkeys(planned.plan(0, np.random.default_rng(seed), *args)[1])
            for seed in runner.repeat_seeds(int(cfg.seed), n_repeats)]
    distinct = dict.fromkeys(key for repeat in keys for key in repeat)
    return Counter(key[0] for key in distinct), sum(map(len, keys))


def single_model_phases(cfg, obs, n_repeats: int) -> list[str]:
    """One line per distinct ``single_model`` fit of the first ``n_repeats`` repeats: its CPU
    seconds, the share of the two E-step kernels, and per max_duration phase the
    max_duration, iterations and CPU ms per iteration (each E-step timed with the M-step
    before it); then the totals."""
    from hsmm_study.interaction.fitting import model_kwargs
    from hsmm_study.models import _kernels
    from hsmm_study.models.hsmm import GaussianHSMM

    n_states = model_comparison._single_model_states(cfg, obs.interactions)
    kwargs = model_kwargs(cfg.model, feature_variance=obs.feature_variance)
    lines, seen, totals = [], set(), Counter()
    steps, kernel_cpu = [], [0.0]
    cpu = time.process_time

    def timed(function, into):
        def call(*args, **kw):
            start = cpu()
            try:
                return function(*args, **kw)
            finally:
                into(cpu() - start)
        return call

    saved = {name: getattr(_kernels, name) for name in ("hsmm_forward", "hsmm_backward")}
    for name, function in saved.items():
        setattr(_kernels, name,
                timed(function, lambda s: kernel_cpu.__setitem__(0, kernel_cpu[0] + s)))
    e_step = GaussianHSMM._e_step
    GaussianHSMM._e_step = lambda self, *a: (steps.append(cpu()), e_step(self, *a))[1]
    try:
        with threadpool_limits(limits=1):
            for repeat, seed in enumerate(runner.repeat_seeds(int(cfg.seed), n_repeats)):
                key = model_comparison._plan(repeat, np.random.default_rng(seed), cfg, obs,
                                             obs, ["single_model"])[1][0]
                if key in seen:
                    continue
                seen.add(key)
                train = model_comparison._train(obs, None, key[2])
                steps.clear()
                kernel_cpu[0] = 0.0
                start = cpu()
                model = GaussianHSMM(n_states, max_duration=None,
                                     duration_model=str(cfg.model.duration_model),
                                     censor_final_segment=bool(cfg.model.censor_final_segment),
                                     random_state=0, **kwargs)
                model.fit(np.concatenate(train), [len(s) for s in train])
                total = cpu() - start
                monitor = model.monitor_
                ticks = np.diff([start, *steps[1:], start + total])
                bounds = (0, *monitor.growth_iterations, monitor.n_iter)
                phases = [f"{d}: {b - a} x {1e3 * ticks[a:b].mean():.1f}"
                          for d, a, b in zip(monitor.max_durations, bounds[:-1], bounds[1:],
                                             strict=True)]
                totals.update(fits=1, seconds=total, iterations=monitor.n_iter,
                              first_phase=bounds[1], kernels=kernel_cpu[0])
                lines.append(f"repeat {repeat:3d}: {total:6.2f} s, {monitor.n_iter:3d} iterations, "
                             f"kernels {kernel_cpu[0] / total:4.0%}; max_duration: iterations x "
                             f"ms/iteration  " + ", ".join(phases))
    finally:
        GaussianHSMM._e_step = e_step
        for name, function in saved.items():
            setattr(_kernels, name, function)
    n = totals["fits"]
    lines.append(f"{n} distinct fits (K={n_states}): mean {totals['seconds'] / n:.2f} s CPU, "
                 f"{totals['iterations'] / n:.1f} iterations ({totals['first_phase'] / n:.1f} "
                 f"in the first phase), E-step kernels {totals['kernels'] / totals['seconds']:.0%}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs per row (median)")
    parser.add_argument("--repeats", type=int, default=100, help="R of the full experiment")
    parser.add_argument("--n-jobs", type=int, default=2, help="processes for the R repeats")
    parser.add_argument("--measure", type=int, default=0,
                        help="also run this many repeats of the model comparison and of the "
                             "classifier experiment through their run")
    parser.add_argument("--overhead", action="store_true",
                        help="only the fixed overhead (CPU outside the repeats) per experiment")
    parser.add_argument("--parts", action="store_true",
                        help="with --overhead: where each experiment's overhead goes")
    parser.add_argument("--single", type=int, default=0,
                        help="only the single_model fits of the first R repeats, by phase")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if not (NUISI / "traj_data.npz").is_file():
        print(f"NuiSI data not found at {NUISI}", file=sys.stderr)
        return 1
    if args.overhead:
        print_rows("fixed overhead of each experiment in a fresh process (report config, "
                   "2 repeats, 1 process)", overhead_rows(OVERHEAD_EXPERIMENTS, args.parts))
        return 0
    if args.single:
        cfg = report_config("model_comparison", args.single, 1)
        print("\n".join(single_model_phases(cfg, loading.load_observations(cfg, velocity=True)[1],
                                             args.single)))
        return 0
    approaches = list(APPROACHES)
    cfg = report_config("model_comparison", 1, 1)
    dataset, obs_pv = loading.load_observations(cfg, velocity=True)
    obs_p = build_observations(dataset, feature_spec(cfg.features, dataset, velocity=False))
    time_repeat(cfg, obs_pv, obs_p, ["hsmm"], 1)  # compile the kernels once

    rows, task_seconds = [], {}
    n_interactions = len(obs_pv.interactions)
    for approach in approaches:
        seconds = statistics.median(time_repeat(cfg, obs_pv, obs_p, [approach], args.runs))
        rows.append((f"one repeat, {approach} only (1 core)", seconds))
        task_seconds[approach] = seconds / (1 if approach == "single_model" else n_interactions)
    full = statistics.median(time_repeat(cfg, obs_pv, obs_p, approaches, args.runs))
    rows.append((f"one repeat, all {len(approaches)} approaches (1 core)", full))
    counts, named = distinct_tasks(model_comparison.REPEAT, cfg, args.repeats,
                                   (cfg, obs_pv, obs_p, approaches))
    rows.append((f"{args.repeats} repeats on {args.n_jobs} cores (extrapolated: "
                 f"{sum(counts.values())} distinct of {named} tasks)",
                 sum(n * task_seconds[a] for a, n in counts.items()) / args.n_jobs))
    classifier_cfg = report_config("classifier_accuracy", 1, 1)
    _, obs = loading.load_observations(classifier_cfg, velocity=True)
    classifier = statistics.median(time_classifier_repeat(classifier_cfg, obs, args.runs))
    rows.append(("classifier_accuracy: one repeat (1 core)", classifier))
    counts, named = distinct_tasks(classifier_accuracy.REPEAT, classifier_cfg, args.repeats,
                                   (classifier_cfg, obs))
    rows.append((f"classifier_accuracy: {args.repeats} repeats on {args.n_jobs} cores "
                 f"(extrapolated: {sum(counts.values())} distinct of {named} fits)",
                 classifier / len(obs.interactions) * sum(counts.values()) / args.n_jobs))
    if args.measure:
        for module in (model_comparison, classifier_accuracy):
            name = module.EXPERIMENT.name
            run_cfg = report_config(name, args.measure, args.n_jobs)
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                module.run(run_cfg, Path(out))
                rows.append((f"{name}: {args.measure} repeats on {args.n_jobs} cores "
                             "(measured wall, with statistics and figures)",
                             time.perf_counter() - start))
    print_rows(f"experiments on NuiSI (report configs, batches of {cfg.experiment.batch_size}: "
               f"{n_interactions} interactions, {sum(map(len, obs_pv.train.values()))} train / "
               f"{sum(map(len, obs_pv.test.values()))} test demos), median of {args.runs} runs",
               rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
