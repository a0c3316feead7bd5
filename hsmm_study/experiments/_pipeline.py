"""What the experiments share: observations, model fitting, metrics, seeded parallel repeats.

Observations come from the data layer (``hsmm_study.data.features``), models from
``hsmm_study.models`` and predictions from ``hsmm_study.interaction``; this module only
wires them together for the experiments.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import logging
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf

from hsmm_study.data import features
from hsmm_study.data.core import Dataset, Demonstration
from hsmm_study.interaction.prediction import predict_follower
from hsmm_study.models.em import REG_SCALES, single_thread
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM

logger = logging.getLogger(__name__)

MODEL_KINDS = ("hsmm", "hmm")


@dataclass(frozen=True)
class Observations:
    """Model observations of a dataset, split and grouped by interaction.

    Each sequence is (T, d): the leader block ``leader_dims`` then the follower block
    ``follower_dims``. ``follower_position_dims`` index the follower block's positions
    (the follower block may also hold velocities). ``train_demos[name][i]`` is the
    demonstration of ``train[name][i]``.
    """

    train: dict[str, list[np.ndarray]]
    test: dict[str, list[np.ndarray]]
    train_demos: dict[str, list[Demonstration]]
    leader_dims: np.ndarray
    follower_dims: np.ndarray
    follower_position_dims: np.ndarray
    follower_columns: tuple[str, ...]

    @property
    def interactions(self) -> list[str]:
        return list(self.train)

    @property
    def has_follower(self) -> bool:
        return self.follower_dims.size > 0

    @functools.cached_property
    def feature_variance(self) -> np.ndarray:
        """Variance (d,) of each observation dim over every training sequence of every
        interaction: the scale of ``model.reg_scale=data``, shared by all models of a run."""
        return np.concatenate([s for seqs in self.train.values() for s in seqs]).var(axis=0)


REFERENCE_JOINT = "right_wrist"


def _joints(requested, columns: Sequence[str], role: str) -> tuple[str, ...]:
    if requested is not None:
        return tuple(requested)
    if all(f"{REFERENCE_JOINT}_{axis}" in columns for axis in "xyz"):
        return (REFERENCE_JOINT,)
    logger.info("features.%s_joints=None and no %s columns: using every %s column %s",
                role, REFERENCE_JOINT, role, list(columns))
    return tuple(columns)


def feature_spec(features_cfg, dataset: Dataset, velocity: bool = True) -> features.FeatureSpec:
    """The ``features`` config as a FeatureSpec for ``dataset`` (see FeaturesConfig)."""
    first = dataset.demos[0]
    follower = () if first.follower is None else _joints(
        features_cfg.follower_joints, first.follower_columns, "follower")
    n_steps = features_cfg.n_steps
    return features.FeatureSpec(
        leader_joints=_joints(features_cfg.leader_joints, first.leader_columns, "leader"),
        follower_joints=follower, use_velocity=velocity,
        n_steps=None if n_steps is None else int(n_steps),
    )


def load_observations(cfg: DictConfig, velocity: bool = True) -> tuple[Dataset, Observations]:
    """Load ``cfg.dataset`` and build its observations (positions, velocities if asked).

    Also checks ``cfg.model.kind`` up front: experiments with fixed approaches (model
    comparison, noise test) do not read it, and a typo there must not pass silently.
    """
    from hsmm_study.data import load_dataset

    kind = cfg.model.kind if "model" in cfg and cfg.model is not None else None
    if kind is not None and kind not in MODEL_KINDS:
        raise ValueError(f"model.kind must be one of {MODEL_KINDS}, found {kind!r}")

    dataset = load_dataset(cfg.dataset)
    if not dataset.demos:
        raise ValueError(f"dataset {dataset.name!r} has no demonstrations")
    obs = build_observations(dataset, feature_spec(cfg.features, dataset, velocity))
    if kind is not None:
        check_lengths(obs, cfg.model)
    return dataset, obs


def check_lengths(obs: Observations, model_cfg) -> None:
    """``ValueError`` naming the demo when a training sequence is shorter than its
    interaction's number of states (checked before any fit; k-bins needs one frame per
    state)."""
    for name, sequences in obs.train.items():
        n_states = n_states_for(model_cfg, name)
        for demo, sequence in zip(obs.train_demos[name], sequences, strict=True):
            if len(sequence) < n_states:
                raise ValueError(
                    f"{name}: demo {demo.source_id!r} has {len(sequence)} frames; "
                    f"n_states={n_states} needs at least {n_states}"
                )


def build_observations(dataset: Dataset, spec: features.FeatureSpec) -> Observations:
    """Split ``dataset`` into train/test per interaction and build model observations."""
    unsplit = [d.source_id for d in dataset.demos if d.split not in ("train", "test")]
    if unsplit:
        raise ValueError(
            f"dataset {dataset.name!r}: {len(unsplit)} demos have no train/test split "
            f"(first {unsplit[0]!r}); choose a split in the dataset config"
        )
    train_demos = {n: [d for d in demos if d.split == "train"]
                   for n, demos in dataset.by_interaction().items()}
    test_demos = {n: [d for d in demos if d.split == "test"]
                  for n, demos in dataset.by_interaction().items()}
    lacking = sorted(n for n in train_demos if not train_demos[n] or not test_demos[n])
    if lacking:
        raise ValueError(
            f"dataset {dataset.name!r}: interactions {lacking} lack train or test "
            "demonstrations; every interaction needs both"
        )
    if not train_demos:
        raise ValueError(f"dataset {dataset.name!r} has no demonstrations")
    train, test, layout = {}, {}, None
    for name in train_demos:
        built = features.build_observations(train_demos[name], spec)
        train[name] = built.X_list
        test[name] = features.build_observations(test_demos[name], spec).X_list
        layout = layout or built
    follower_names = [layout.columns[i] for i in layout.follower_dims]
    positions = [i for i, c in enumerate(follower_names) if not c.endswith("_vel")]
    return Observations(
        train=train, test=test, train_demos=train_demos,
        leader_dims=np.asarray(layout.leader_dims, dtype=np.intp),
        follower_dims=np.asarray(layout.follower_dims, dtype=np.intp),
        follower_position_dims=np.asarray(positions, dtype=np.intp),
        follower_columns=tuple(follower_names),
    )


def select_interactions(obs: Observations, names: Sequence[str] | None) -> Observations:
    """``obs`` restricted to ``names`` (None keeps all); ``ValueError`` for absent names."""
    if names is None:
        return obs
    absent = [n for n in names if n not in obs.train]
    if absent:
        raise ValueError(f"interactions {absent} are not in the dataset; found {obs.interactions}")
    return dataclasses.replace(
        obs, train={n: obs.train[n] for n in names}, test={n: obs.test[n] for n in names},
        train_demos={n: obs.train_demos[n] for n in names},
    )


def draw_batch(obs: Observations, interaction: str, size: int,
               rng: np.random.Generator) -> list[int]:
    """Indices into ``obs.train[interaction]`` of a random batch of ``size`` demos (all when
    fewer), drawn by the data layer's sampler."""
    demos = obs.train_demos[interaction]
    position = {id(d): i for i, d in enumerate(demos)}
    return [position[id(d)] for d in features.sample_batch(demos, size, random_state=rng)]


def batch_sequences(obs: Observations, interaction: str, indices: Sequence[int]):
    """The training sequences of ``interaction`` at ``indices``."""
    return [obs.train[interaction][i] for i in indices]


def n_states_for(model_cfg, interaction: str) -> int:
    """States for ``interaction``: ``model.n_states`` if set, else the per-interaction table."""
    if model_cfg.n_states is not None:
        return int(model_cfg.n_states)
    table = model_cfg.states_per_interaction
    if interaction not in table:
        raise ValueError(
            f"model.states_per_interaction has no entry for {interaction!r} "
            f"(found {sorted(table)}); add it or set model.n_states"
        )
    return int(table[interaction])


def model_kwargs(model_cfg, reg: float | None = None, feature_variance=None) -> dict:
    """Estimator keyword arguments shared by the HMM and HSMM: iterations, tolerance and the
    covariance regularisation (``reg`` overrides ``model_cfg.reg``). With
    ``model.reg_scale=data``, ``feature_variance`` (e.g. :attr:`Observations.feature_variance`)
    is the variance ``reg`` is relative to; ``None``: that of the sequences fitted."""
    scale = str(model_cfg.reg_scale)
    if scale not in REG_SCALES:
        raise ValueError(f"model.reg_scale must be one of {list(REG_SCALES)}, found {scale!r}")
    if scale == "data" and feature_variance is not None:
        scale = np.asarray(feature_variance, dtype=float)
    return dict(n_iter=int(model_cfg.n_iter), tol=float(model_cfg.tol),
                reg=float(model_cfg.reg if reg is None else reg),
                reg_scale=scale, reg_schedule=str(model_cfg.reg_schedule))


def fit_model(model_cfg, kind: str, sequences: Sequence[np.ndarray], n_states: int,
              random_state: np.random.Generator | int | None, reg: float | None = None,
              feature_variance=None):
    """Fit an HSMM or HMM with ``model_cfg``'s hyperparameters; returns the fitted params.

    ``feature_variance``: see :func:`model_kwargs` (pass the run's
    :attr:`Observations.feature_variance` so that every model is regularised alike)."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"model kind must be one of {MODEL_KINDS}, found {kind!r}")
    X = np.concatenate(sequences, axis=0)
    lengths = [len(s) for s in sequences]
    common = dict(n_states=n_states, random_state=random_state,
                  **model_kwargs(model_cfg, reg=reg, feature_variance=feature_variance))
    if kind == "hsmm":
        max_duration = None if model_cfg.max_duration is None else int(model_cfg.max_duration)
        model = GaussianHSMM(max_duration=max_duration,
                             duration_model=str(model_cfg.duration_model),
                             censor_final_segment=bool(model_cfg.censor_final_segment), **common)
    else:
        model = GaussianHMM(**common)
    return model.fit(X, lengths).params_


def predict(params, sequence: np.ndarray, obs: Observations) -> np.ndarray:
    """Predicted follower block (T, d_f) of one sequence from its leader block."""
    return predict_follower(params, sequence[:, obs.leader_dims], obs.leader_dims,
                            obs.follower_dims).mean


def squared_errors(prediction: np.ndarray, truth: np.ndarray, dims=None) -> tuple[float, int]:
    """Sum of squared errors over all steps of ``dims`` and the number of terms."""
    diff = prediction - truth if dims is None else prediction[:, dims] - truth[:, dims]
    return float(np.sum(diff**2)), int(diff.size)


def pooled_mse(pairs: Sequence[tuple[np.ndarray, np.ndarray]], dims=None) -> float:
    """MSE pooled over test sequences: sum over demos, steps and dims / number of terms."""
    total, count = 0.0, 0
    for prediction, truth in pairs:
        sse, n = squared_errors(prediction, truth, dims)
        total += sse
        count += n
    return total / count


def jaggedness(trajectory: np.ndarray) -> float:
    """Mean absolute second difference over steps and dims (units of the data per step²)."""
    if len(trajectory) < 3:
        raise ValueError(f"jaggedness needs at least 3 steps, found {len(trajectory)}")
    return float(np.mean(np.abs(np.diff(trajectory, n=2, axis=0))))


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


_WARMED = False


def warm_numba_cache() -> None:
    """Compile (or load from numba's on-disk cache) the fitting and prediction kernels once
    in this process, so parallel workers start from a warm cache instead of each compiling
    them at the same time."""
    global _WARMED
    if _WARMED:
        return
    rng = np.random.default_rng(0)
    X = np.cumsum(rng.normal(size=(24, 4)), axis=0)
    for model in (GaussianHSMM(n_states=2, n_iter=1, random_state=0),
                  GaussianHMM(n_states=2, n_iter=1, random_state=0)):
        params = model.fit(X, [12, 12]).params_
        predict_follower(params, X[:, :2], np.arange(2), np.arange(2, 4))
    _WARMED = True


def run_repeats(fn: Callable, n_repeats: int, seed: int, n_jobs: int, args: tuple = (),
                label: str = "repeat") -> list[Any]:
    """``[fn(repeat, rng, *args) for each repeat]`` over ``n_jobs`` processes.

    Each repeat gets its own generator from ``SeedSequence(seed).spawn``, so the results do
    not depend on ``n_jobs`` (-1: all cores, -2: all but one, as in joblib; never more
    processes than repeats); BLAS runs one thread per process (one thread limit for the
    whole run in this process, one per repeat in a worker). Progress is logged per repeat
    and shown as a progress bar on stderr when it is a terminal (:func:`progress_bar`);
    before workers start, the numba kernels are compiled once (:func:`warm_numba_cache`).
    """
    seeds = repeat_seeds(seed, n_repeats)
    if n_jobs == 0:
        raise ValueError("n_jobs must be a positive number of processes or -1 (all cores), "
                         "found 0")
    jobs = (delayed(_one_repeat)(fn, r, s, args) for r, s in enumerate(seeds))
    n_workers = min(n_repeats, n_jobs if n_jobs > 0 else max(1, (os.cpu_count() or 1) + 1 + n_jobs))
    outputs = []
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if n_workers == 1:
            stack.enter_context(single_thread())
            results = (_one_repeat(fn, r, s, args, limit_threads=False)
                       for r, s in enumerate(seeds))
        else:
            warm_numba_cache()
            results = Parallel(n_jobs=n_workers, return_as="generator")(jobs)
        bar = stack.enter_context(progress_bar(n_repeats, label))
        for done, (out, seconds) in enumerate(results, start=1):
            outputs.append(out)
            bar.update(1)
            logger.info("%s %d/%d done in %.2f s (%.1f s elapsed)", label, done, n_repeats,
                        seconds, time.perf_counter() - start)
    return outputs


def t_test(sample: Sequence[float], reference: Sequence[float]) -> tuple[float, float]:
    """Welch's two-sample t-test of ``sample`` against ``reference``: (t, p two-sided).

    NaN when a sample has fewer than 2 values or both have zero variance (e.g. every repeat
    trained on all demonstrations of a small dataset): the test is then undefined.
    """
    a, b = np.asarray(sample, float), np.asarray(reference, float)
    if a.size < 2 or b.size < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return float("nan"), float("nan")
    from scipy import stats  # lazily: scipy.stats costs ~0.5 s of every worker's start-up

    with warnings.catch_warnings():
        # scipy warns of precision loss when one sample is (nearly) constant; the
        # statistic is still the Welch statistic of the values given.
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def describe_against(results: pd.DataFrame, group: str, reference: str, alpha: float,
                     keys: Sequence[str] = ("interaction", "metric")) -> pd.DataFrame:
    """Mean, SD, min, max of ``value`` per ``group`` level and ``keys``, with Welch t-tests
    of every level against ``reference`` (``significant`` when p < ``alpha``)."""
    rows = []
    for key_values, block in results.groupby(list(keys), sort=False):
        key_values = key_values if isinstance(key_values, tuple) else (key_values,)
        ref_values = block.loc[block[group] == reference, "value"].to_numpy()
        for level, sub in block.groupby(group, sort=False):
            values = sub["value"].to_numpy()
            t, p = (float("nan"), float("nan")) if level == reference else t_test(values,
                                                                                   ref_values)
            rows.append({
                **dict(zip(keys, key_values, strict=True)), group: level, "n": values.size,
                "mean": values.mean(), "sd": values.std(ddof=1) if values.size > 1 else 0.0,
                "min": values.min(), "max": values.max(), "t": t, "p": p,
                "significant": bool(p < alpha) if np.isfinite(p) else False,
            })
    return pd.DataFrame(rows)


def average_over_interactions(results: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """Per-repeat mean over interactions, labelled ``interaction='average'``."""
    keep = [c for c in results.columns if c not in ("interaction", "value")]
    averaged = results.groupby([c for c in keep if c in (*by, "repeat")], sort=False,
                               as_index=False)["value"].mean()
    for column in keep:
        if column not in averaged.columns:
            averaged[column] = results[column].iloc[0]
    averaged["interaction"] = "average"
    return averaged.loc[:, results.columns]


def tidy(rows: list[dict], cfg: DictConfig, dataset_name: str) -> pd.DataFrame:
    """Rows as a tidy table with ``run_id``, ``seed`` and ``dataset`` filled in."""
    table = pd.DataFrame(rows)
    table.insert(0, "dataset", dataset_name)
    table.insert(0, "seed", int(cfg.seed))
    table.insert(0, "run_id", run_id(cfg))
    front = ["run_id", "seed", "dataset", "interaction", "model", "metric", "value"]
    return table.loc[:, front + [c for c in table.columns if c not in front]]


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(8.0, 4.0), **kwargs):
    """A matplotlib Figure (no pyplot state) and its axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kwargs)


def save_figure(fig, path) -> None:
    """Render ``fig`` to ``path`` (format from the suffix) atomically."""
    import io
    from pathlib import Path

    from hsmm_study.report.style import figure_metadata
    from hsmm_study.results import atomic_write_bytes

    path = Path(path)
    buffer = io.BytesIO()
    fmt = path.suffix.lstrip(".")
    fig.savefig(buffer, format=fmt, dpi=110, metadata=figure_metadata(fmt))
    atomic_write_bytes(path, buffer.getvalue())


def warn_full_batches(obs: Observations, batch_size: int, n_repeats: int) -> None:
    """Log when repeats cannot differ: interactions with at most ``batch_size`` training demos
    train on all of them in every repeat (fits are deterministic given the data)."""
    full = [n for n in obs.interactions if len(obs.train[n]) <= batch_size]
    if full and n_repeats > 1:
        logger.warning(
            "%s have at most batch_size=%d training demos: every one of the %d repeats trains "
            "on all of them, so their repeats give the same numbers (SD 0, t-tests undefined)",
            full, batch_size, n_repeats)
