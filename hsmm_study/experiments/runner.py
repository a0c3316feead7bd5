"""The seeded repeat runner of the experiments and the tidy table of their rows.

:func:`run_repeats` runs ``fn(repeat, rng, *args)`` once per repeat over processes, each
repeat with its own generator spawned from the run's one seed, so results do not depend on
the number of processes. :func:`run_planned` runs repeats split into deterministic tasks
(:class:`Planned`: a fit on one training batch), each distinct task once however many
repeats draw it. :func:`tidy` labels the rows with the run's id, seed and dataset.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sys
import time
from collections.abc import Callable, Hashable
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from hsmm_study.data.observations import Observations
from hsmm_study.interaction.prediction import predict_follower
from hsmm_study.models.em import single_thread
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM
from hsmm_study.results import RESULT_COLUMNS

logger = logging.getLogger(__name__)


def run_id(cfg: DictConfig) -> str:
    """A short hash of the resolved config (without speed-only keys) naming this run."""
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain.pop("n_jobs", None)
    digest = hashlib.sha1(json.dumps(plain, sort_keys=True, default=str).encode())
    return f"{cfg.experiment.name}-{digest.hexdigest()[:10]}"


def repeat_seeds(seed: int, n_repeats: int) -> list[np.random.SeedSequence]:
    """Child seed sequences of repeats 0..n_repeats-1, all derived from ``seed``."""
    if n_repeats < 1:
        raise ValueError(f"repeats must be >= 1, found {n_repeats}")
    return np.random.SeedSequence(int(seed)).spawn(n_repeats)


def _one_repeat(fn: Callable, repeat: int, seed_seq: np.random.SeedSequence, args: tuple,
                limit_threads: bool = True):
    if not limit_threads:  # the caller holds the one thread limit of the run
        start = time.perf_counter()
        return fn(repeat, np.random.default_rng(seed_seq), *args), time.perf_counter() - start
    with single_thread():
        return _one_repeat(fn, repeat, seed_seq, args, limit_threads=False)


def progress_bar(total: int, label: str):
    """A tqdm bar on stderr over ``total`` steps, disabled when stderr is not a terminal (so
    logs and captured output keep their one line per step)."""
    from tqdm import tqdm  # lazily, like every library not needed to start a run

    return tqdm(total=total, desc=label, unit=label, file=sys.stderr, leave=False,
                disable=not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()))


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity: a Slurm job's allocation, not the
    node's count), what ``n_jobs=-1`` means."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


_WARMED = False


class _AsDebug(logging.Filter):
    """Demote a logger's records to DEBUG (dropped unless DEBUG is enabled)."""

    def filter(self, record: logging.LogRecord) -> bool:
        record.levelno, record.levelname = logging.DEBUG, "DEBUG"
        return logging.getLogger(record.name).isEnabledFor(logging.DEBUG)


#: The loggers of the fits, whose records the warm-up fits demote to DEBUG.
_FIT_LOGGERS = ("hsmm_study.models.em", "hsmm_study.models.hsmm", "hsmm_study.models.hmm")


def warm_numba_cache() -> None:
    """Compile (or load from numba's on-disk cache) the fitting and prediction kernels once
    in this process, so parallel workers start from a warm cache instead of each compiling
    them at the same time. The warm-up fits (one EM iteration on noise) log at DEBUG: their
    "converged=False" is expected, not a failed fit."""
    global _WARMED
    if _WARMED:
        return
    rng = np.random.default_rng(0)
    X = np.cumsum(rng.normal(size=(24, 4)), axis=0)
    demote = _AsDebug()
    loggers = [logging.getLogger(name) for name in _FIT_LOGGERS]
    for fit_logger in loggers:
        fit_logger.addFilter(demote)
    try:
        for model in (GaussianHSMM(n_states=2, n_iter=1, random_state=0),
                      GaussianHMM(n_states=2, n_iter=1, random_state=0)):
            params = model.fit(X, [12, 12]).params_
            predict_follower(params, X[:, :2], np.arange(2), np.arange(2, 4))
    finally:
        for fit_logger in loggers:
            fit_logger.removeFilter(demote)
    _WARMED = True


def _n_workers(n_jobs: int, n_tasks: int) -> int:
    """Processes for ``n_tasks`` at ``n_jobs`` (-1: every usable CPU, -2: all but one)."""
    if n_jobs == 0:
        raise ValueError("n_jobs must be a positive number of processes or -1 (all cores), "
                         "found 0")
    return max(1, min(n_tasks, n_jobs if n_jobs > 0 else max(1, usable_cpus() + 1 + n_jobs)))


def run_repeats(fn: Callable, n_repeats: int, seed: int, n_jobs: int, args: tuple = (),
                label: str = "repeat") -> list[Any]:
    """``[fn(repeat, rng, *args) for each repeat]`` over ``n_jobs`` processes.

    Each repeat gets its own generator from ``SeedSequence(seed).spawn``, so the results do
    not depend on ``n_jobs`` (-1: every usable CPU (:func:`usable_cpus`), -2: all but one,
    as in joblib; never more processes than repeats); BLAS runs one thread per process (one
    thread limit for the whole run in this process, one per repeat in a worker). Progress
    is logged per repeat and shown as a progress bar on stderr when it is a terminal
    (:func:`progress_bar`); before workers start, the numba kernels are compiled once
    (:func:`warm_numba_cache`).
    """
    seeds = repeat_seeds(seed, n_repeats)
    n_workers = _n_workers(n_jobs, n_repeats)
    outputs = []
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if n_workers == 1:
            stack.enter_context(single_thread())
            results = (_one_repeat(fn, r, s, args, limit_threads=False)
                       for r, s in enumerate(seeds))
        else:
            from joblib import Parallel, delayed  # only where processes are started

            warm_numba_cache()
            results = Parallel(n_jobs=n_workers, return_as="generator")(
                delayed(_one_repeat)(fn, r, s, args) for r, s in enumerate(seeds))
        bar = stack.enter_context(progress_bar(n_repeats, label))
        for done, (out, seconds) in enumerate(results, start=1):
            outputs.append(out)
            bar.update(1)
            logger.info("%s %d/%d done in %.2f s (%.1f s elapsed)", label, done, n_repeats,
                        seconds, time.perf_counter() - start)
    return outputs


class Planned(NamedTuple):
    """One repeat split into deterministic tasks, for :func:`run_planned`.

    ``plan(repeat, rng, *args) -> (state, keys)`` makes the repeat's random draws (e.g. its
    training batches) and names the tasks it needs by hashable keys; ``work(key, *args)``
    computes one task from its key and ``args`` alone (e.g. fit on the batch the key names,
    fits being deterministic given the data); ``assemble(repeat, state, results, *args)``
    turns ``{key: result}`` into the repeat's output; ``cost(key, *args)`` is a rough
    relative cost of a task (how tasks are shared out over processes), by default 1.
    """

    plan: Callable
    work: Callable
    assemble: Callable
    cost: Callable | None = None

    def one_repeat(self, repeat: int, rng: np.random.Generator, *args):
        """The output of one repeat computed on its own (no task shared with another)."""
        state, keys = self.plan(repeat, rng, *args)
        results = {key: self.work(key, *args) for key in dict.fromkeys(keys)}
        return self.assemble(repeat, state, results, *args)


def fit_cost(kind: str, lengths, n_states: int) -> float:
    """A rough relative cost of fitting and using a model of ``kind`` on demos of ``lengths``
    (for :attr:`Planned.cost`): frames x states, a quarter of that for an HMM (within about a
    factor of 2 of the CPU time of NuiSI's fits of 3 to 19 states)."""
    return float(sum(lengths)) * n_states * (0.25 if kind == "hmm" else 1.0)


def _work_chunk(work: Callable, keys: list, args: tuple, limit_threads: bool = True):
    if not limit_threads:
        start = time.perf_counter()
        return [(key, work(key, *args)) for key in keys], time.perf_counter() - start
    with single_thread():
        return _work_chunk(work, keys, args, limit_threads=False)


#: At most this many chunks per process: each carries the run's ``args`` once.
MAX_CHUNKS_PER_WORKER = 64


def task_chunks(keys: list, costs: list[float], n_workers: int) -> list[list]:
    """``keys`` in chunks for ``n_workers`` processes, costliest first and shrinking (guided
    scheduling: each chunk about a ``2 * n_workers``-th of the cost left, at least a
    ``MAX_CHUNKS_PER_WORKER * n_workers``-th of the total), so that the processes finish
    together although the costs are estimates, and few chunks carry the arguments."""
    costs = [float(c) for c in costs]
    if any(not c >= 0 for c in costs):
        raise ValueError(f"task costs must be >= 0, found {min(costs)}")
    if not any(costs):
        costs = [1.0] * len(keys)
    order = sorted(range(len(keys)), key=lambda i: -costs[i])  # stable: ties keep their order
    remaining = sum(costs)
    floor = remaining / (MAX_CHUNKS_PER_WORKER * n_workers)
    chunks, chunk, chunk_cost = [], [], 0.0
    for i in order:
        chunk.append(keys[i])
        chunk_cost += costs[i]
        if chunk_cost >= max(remaining / (2 * n_workers), floor):
            chunks.append(chunk)
            remaining -= chunk_cost
            chunk, chunk_cost = [], 0.0
    return chunks + ([chunk] if chunk else [])


def run_planned(planned: Planned, n_repeats: int, seed: int, n_jobs: int, args: tuple = (),
                label: str = "repeat") -> list[Any]:
    """``[planned.one_repeat(repeat, rng, *args) for each repeat]``, each distinct task once.

    The repeats are planned here in order, each with its generator from
    ``SeedSequence(seed).spawn`` (as in :func:`run_repeats`); the distinct tasks of all of
    them run over ``n_jobs`` processes (:func:`task_chunks`; in this process in the order
    the repeats name them when one process is asked for) and the repeats are assembled here.
    A task several repeats draw (the same training batch) runs once, so the outputs equal
    those of the repeats run one by one. Progress is logged per repeat (one process) or per
    chunk of tasks.
    """
    seeds = repeat_seeds(seed, n_repeats)
    plans = [planned.plan(r, np.random.default_rng(s), *args) for r, s in enumerate(seeds)]
    keys = list(dict.fromkeys(key for _, repeat_keys in plans for key in repeat_keys))
    n_workers = _n_workers(n_jobs, len(keys))
    results: dict[Hashable, Any] = {}
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        bar = stack.enter_context(progress_bar(len(keys), "task"))
        if n_workers == 1:  # repeat by repeat, each computing the tasks no earlier one did
            stack.enter_context(single_thread())
            for r, (_, repeat_keys) in enumerate(plans, start=1):
                new = [key for key in dict.fromkeys(repeat_keys) if key not in results]
                pairs, seconds = _work_chunk(planned.work, new, args, limit_threads=False)
                results.update(pairs)
                bar.update(len(pairs))
                logger.info("%s %d/%d done in %.2f s (%d new tasks, %.1f s elapsed)", label, r,
                            n_repeats, seconds, len(pairs), time.perf_counter() - start)
        else:
            from joblib import Parallel, delayed

            costs = ([planned.cost(key, *args) for key in keys] if planned.cost is not None
                     else [1.0] * len(keys))
            warm_numba_cache()
            done = Parallel(n_jobs=n_workers, batch_size=1, return_as="generator_unordered")(
                delayed(_work_chunk)(planned.work, chunk, args)
                for chunk in task_chunks(keys, costs, n_workers))
            for pairs, seconds in done:
                results.update(pairs)
                bar.update(len(pairs))
                logger.info("%s: %d/%d tasks done (%d in %.2f s, %.1f s elapsed)", label,
                            len(results), len(keys), len(pairs), seconds,
                            time.perf_counter() - start)
    outputs = [planned.assemble(r, state, {key: results[key] for key in repeat_keys}, *args)
               for r, (state, repeat_keys) in enumerate(plans)]
    logger.info("%s: %d repeats from %d distinct tasks in %.1f s", label, n_repeats, len(keys),
                time.perf_counter() - start)
    return outputs


def tidy(rows: list[dict], cfg: DictConfig, dataset_name: str) -> pd.DataFrame:
    """Rows as a tidy table with ``run_id``, ``seed`` and ``dataset`` filled in, the
    :data:`~hsmm_study.results.RESULT_COLUMNS` first."""
    table = pd.DataFrame(rows)
    table.insert(0, "dataset", dataset_name)
    table.insert(0, "seed", int(cfg.seed))
    table.insert(0, "run_id", run_id(cfg))
    front = list(RESULT_COLUMNS)
    return table.loc[:, front + [c for c in table.columns if c not in front]]


def warn_full_batches(obs: Observations, batch_size: int, n_repeats: int) -> None:
    """Log when repeats cannot differ: interactions with at most ``batch_size`` training demos
    train on all of them in every repeat (fits are deterministic given the data)."""
    full = [n for n in obs.interactions if len(obs.train[n]) <= batch_size]
    if full and n_repeats > 1:
        logger.warning(
            "%s have at most batch_size=%d training demos: every one of the %d repeats trains "
            "on all of them, so their repeats give the same numbers (SD 0, t-tests undefined)",
            full, batch_size, n_repeats)
