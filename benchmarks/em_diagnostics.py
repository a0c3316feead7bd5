"""EM diagnostics behind issue 17 (docs/models.md, "EM objective" and "max_duration").

``OMP_NUM_THREADS=1 python benchmarks/em_diagnostics.py [--dataset nuisi synthetic]
[--only tail monotone]`` prints tables, asserts nothing:

- ``tail``: one default HSMM per interaction on its whole training set (the experiments'
  features and pooled feature variance, ``fit_model`` with the default model config): the
  largest duration mass any state puts on its last 5 allowed durations, the initial and
  final max_duration, EM iterations and seconds per fit; plus the generated case (K=8,
  15 x 250 frames, planted durations longer than the default max_duration rule).
- ``monotone``: the same data at reg 1e-2, ``tol=-inf``, 40 iterations (plus any growth
  rounds): the number of decreases of the reported objective beyond 1e-10 relative and
  the largest one, for the interaction's default number of states and for 6 states.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir

from hsmm_study.config import CONF_DIR, register_configs
from hsmm_study.experiments import loading
from hsmm_study.interaction.fitting import model_kwargs, n_states_for
from hsmm_study.models.hsmm import GaussianHSMM

TAIL = 5
RTOL = 1e-10
PLANTED_DURATIONS = (70.0, 12.0, 12.0, 70.0, 20.0, 20.0, 26.0, 20.0)


def _config(dataset: str):
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=["experiment=model_comparison",
                                            f"dataset={dataset}"])


def tail_mass(duration_logpmf: np.ndarray, tail: int = TAIL) -> float:
    """The largest mass any state puts on its last ``tail`` allowed durations."""
    return float(np.exp(duration_logpmf[:, -tail:]).sum(axis=1).max())


def generated_case(seed: int = 0):
    """K=8, 15 demos x 250 frames, 6 dims, left to right; planted mean durations
    ``PLANTED_DURATIONS`` (std 4; each demo cut or padded to 250 frames by its last state):
    two states last about 70 frames, longer than the default max_duration rule gives for
    250-frame demos and 8 states (``ceil(2 * 250 / 8) = 63``)."""
    rng = np.random.default_rng(seed)
    k, n_dims, length = 8, 6, 250
    means = rng.normal(scale=3.0, size=(k, n_dims))
    demos = []
    for _ in range(15):
        durations = np.maximum(1, rng.normal(PLANTED_DURATIONS, 4.0).round().astype(int))
        states = np.repeat(np.arange(k), durations)[:length]
        states = np.concatenate([states, np.full(length - states.size, k - 1)])
        demos.append(means[states] + rng.normal(scale=0.5, size=(length, n_dims)))
    return demos


def _fit(sequences, n_states, **kwargs):
    X, lengths = np.vstack(sequences), [len(s) for s in sequences]
    start = time.perf_counter()
    model = GaussianHSMM(n_states, **kwargs).fit(X, lengths)
    return model, time.perf_counter() - start


def _cases(datasets):
    for dataset in datasets:
        cfg = _config(dataset)
        _, obs = loading.load_observations(cfg, velocity=True)
        for name in obs.interactions:
            kwargs = model_kwargs(cfg.model, feature_variance=obs.feature_variance)
            yield dataset, name, obs.train[name], n_states_for(cfg.model, name), kwargs
    yield "generated", "K8_15x250", generated_case(), 8, {}


def tail_table(datasets) -> pd.DataFrame:
    rows = []
    for dataset, name, sequences, k, kwargs in _cases(datasets):
        model, seconds = _fit(sequences, k, **kwargs)
        logpmf = model.params_.duration_logpmf
        rows.append({"dataset": dataset, "interaction": name, "n_states": k,
                     "max_duration": logpmf.shape[1],
                     "tail_mass": tail_mass(logpmf), "n_iter": model.monitor_.n_iter,
                     "longest_demo": max(len(s) for s in sequences),
                     "seconds": round(seconds, 3)})
    return pd.DataFrame(rows)


def monotone_table(datasets) -> pd.DataFrame:
    rows = []
    for dataset, name, sequences, k, kwargs in _cases(datasets):
        for n_states in sorted({k, 6}):
            kwargs = {**kwargs, "reg": 1e-2, "tol": -np.inf, "n_iter": 40}
            model, seconds = _fit(sequences, n_states, **kwargs)
            h = np.asarray(model.monitor_.history)
            gains = np.diff(h)
            # a growth round changes the model; its first step is not an EM step
            grown = set(getattr(model.monitor_, "growth_iterations", ()))
            drops = [-g for i, g in enumerate(gains, start=1)
                     if i not in grown and g < -RTOL * abs(h[i - 1])]
            rows.append({"dataset": dataset, "interaction": name, "n_states": n_states,
                         "iterations": h.size, "decreases": len(drops),
                         "largest": max(drops, default=0.0), "seconds": round(seconds, 3)})
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", nargs="+", default=["nuisi", "synthetic"])
    parser.add_argument("--only", nargs="+", default=["tail", "monotone"])
    args = parser.parse_args()
    _fit(generated_case()[:2], 3, n_iter=2)  # compile
    pd.set_option("display.width", 200)
    if "tail" in args.only:
        print(tail_table(args.dataset).to_string(index=False))
    if "monotone" in args.only:
        print(monotone_table(args.dataset).to_string(index=False))


if __name__ == "__main__":
    main()
