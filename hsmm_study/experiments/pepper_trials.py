"""Pepper trials: every controller on every test demonstration of a dataset, in pybullet.

Per interaction, one model (``cfg.model``: kind, states, reg, ...) is fitted on the training
demonstrations (leader wrist features + the follower retargeted to Pepper's angles, see
:mod:`hsmm_study.sim.training`); then every test demonstration is replayed in front of Pepper
with each controller (``hard_coded``, ``hsmm``, ``hsmm_ik``) at each human height offset
(``sim.height_offsets``: the lowered placement and the natural height, 0). Metrics per trial
are those of :mod:`hsmm_study.sim.metrics`.

Writes into ``output_dir``: ``summary.csv`` (the mean of every metric over the test
demonstrations per height offset x interaction x controller, see :func:`summary`),
``hand_distance.csv`` (every step of every trial: time, distance),
``frame_strip_<controller>.png`` (rendered frames of one trial per controller) and
``hand_distance.png`` (distance over time of that trial, all controllers).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from hsmm_study.results import atomic_write_csv
from hsmm_study.sim.config import CONTROLLERS, PepperTrialsConfig
from hsmm_study.sim.controllers import (
    WRIST,
    BaselineTiming,
    HardCodedController,
    HSMMController,
    HSMMIKController,
    contact_states,
)
from hsmm_study.sim.metrics import contact_phase, trial_metrics
from hsmm_study.sim.scene import HumanPlacement, PepperScene
from hsmm_study.sim.training import trial_observations
from hsmm_study.sim.trial import TrialSettings, control_times, run_trial

logger = logging.getLogger(__name__)

TIDY_COLUMNS = [
    "run_id",
    "seed",
    "dataset",
    "interaction",
    "model",
    "metric",
    "value",
    "demo",
    "controller",
    "height_offset",
]


def _sim_config(cfg) -> PepperTrialsConfig:
    node = cfg.sim if "sim" in cfg and cfg.sim is not None else None
    if node is None:
        raise ValueError("the config has no 'sim' node; expected the pepper_trials settings there")
    if isinstance(node, PepperTrialsConfig):
        return node
    plain = (
        OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
    )
    unknown = set(plain) - set(PepperTrialsConfig.__dataclass_fields__)
    if unknown:
        raise ValueError(
            f"unknown sim keys {sorted(unknown)}; valid keys: "
            f"{sorted(PepperTrialsConfig.__dataclass_fields__)}"
        )
    return PepperTrialsConfig(**plain)


def _run_id(cfg) -> str:
    from hsmm_study.experiments import _pipeline as P

    if "experiment" not in cfg:
        cfg = OmegaConf.merge({"experiment": {"name": "pepper_trials"}}, cfg)
    return P.run_id(cfg)


def _placement(sim: PepperTrialsConfig, height_offset: float) -> HumanPlacement:
    return HumanPlacement(
        distance=sim.distance,
        lateral=sim.lateral,
        collar_height=sim.collar_height,
        height_offset=height_offset,
        hand_length=sim.hand_length,
    )


def _fit(cfg, interaction: str, train, random_state):
    from hsmm_study.experiments import _pipeline as P

    X, lengths = trial_observations(train)
    sequences = np.split(X, np.cumsum(lengths)[:-1])
    kind = str(cfg.model.kind)
    return P.fit_model(
        cfg.model, kind, sequences, P.n_states_for(cfg.model, interaction), random_state
    )


def _controller(name: str, interaction: str, params, sim: PepperTrialsConfig, placement):
    if name == "hard_coded":
        return HardCodedController(
            interaction,
            BaselineTiming(reach_s=sim.baseline_reach_s),
            start_displacement=sim.start_displacement,
        )
    if name == "hsmm":
        return HSMMController(params, smoothing_s=sim.smoothing_s)
    if name == "hsmm_ik":
        if interaction in sim.contact_states:
            contact = np.asarray(sim.contact_states[interaction], dtype=int)
        elif interaction in sim.contact_interactions:
            contact = contact_states(params, placement, margin=sim.contact_margin)
        else:
            contact = np.array([], dtype=int)
        logger.info(
            "%s: contact states %s at height offset %+.2f m",
            interaction,
            contact.tolist(),
            placement.height_offset,
        )
        return HSMMIKController(
            HSMMController(params, smoothing_s=sim.smoothing_s),
            contact,
            damping=sim.ik_damping,
            posture_weight=sim.ik_posture_weight,
            n_iter=sim.ik_n_iter,
            min_contact_weight=sim.ik_min_contact_weight,
        )
    raise ValueError(f"unknown controller {name!r}; expected one of {CONTROLLERS}")


def run(cfg, output_dir: Path) -> pd.DataFrame:
    """Run every configured trial, write the tables and figures, return the tidy results."""
    from hsmm_study.data import load_dataset

    sim = _sim_config(cfg)
    for name in sim.controllers:
        if name not in CONTROLLERS:
            raise ValueError(
                f"unknown controller {name!r} in sim.controllers; expected {CONTROLLERS}"
            )
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    dataset = load_dataset(cfg.dataset)
    seed = int(cfg.get("seed", 0) or 0)
    run_id = _run_id(cfg)
    groups = dataset.by_interaction()
    interactions = [i for i in (sim.interactions or groups) if i in groups]
    if sim.interactions:
        absent = sorted(set(sim.interactions) - set(groups))
        if absent:
            raise ValueError(
                f"sim.interactions {absent} are not in dataset {dataset.name!r} "
                f"(it has {sorted(groups)})"
            )
    children = np.random.SeedSequence(seed).spawn(len(interactions))
    settings = {
        offset: TrialSettings(
            control_rate_hz=sim.control_rate_hz,
            physics_rate_hz=sim.physics_rate_hz,
            placement=_placement(sim, offset),
            max_seconds=sim.max_seconds,
        )
        for offset in sim.height_offsets
    }
    tests = {
        i: [d for d in groups[i] if d.split == "test"][: sim.max_test_demos] for i in interactions
    }
    figure_demo = sim.figure_demo
    if figure_demo is None and interactions:
        first = "handshake" if tests.get("handshake") else interactions[0]
        figure_demo = tests[first][0].source_id if tests[first] else None
    rows, steps = [], []
    strip: dict[str, tuple] = {}
    with PepperScene(physics_rate_hz=sim.physics_rate_hz) as scene:
        for interaction, child in zip(interactions, children, strict=True):
            demos = groups[interaction]
            train = [d for d in demos if d.split == "train"]
            test = tests[interaction]
            if not train or not test:
                raise ValueError(
                    f"dataset {dataset.name!r}, {interaction}: {len(train)} train "
                    f"and {len(test)} test demonstrations; need at least one of each"
                )
            params = _fit(cfg, interaction, train, np.random.default_rng(child))
            for offset, setting in settings.items():
                controllers = [
                    _controller(name, interaction, params, sim, setting.placement)
                    for name in sim.controllers
                ]
                for demo in test:
                    for controller in controllers:
                        model = "none" if controller.name == "hard_coded" else str(cfg.model.kind)
                        figure = (
                            sim.figures
                            and demo.source_id == figure_demo
                            and offset == sim.height_offsets[0]
                        )
                        times = (
                            np.linspace(
                                0.0, control_times(demo, setting)[-1], sim.n_frames_in_strip
                            )
                            if figure
                            else ()
                        )
                        result = run_trial(
                            demo,
                            controller,
                            setting,
                            scene=scene,
                            image_times=times,
                            render_kwargs={"width": sim.image_width, "height": sim.image_height},
                        )
                        metrics = trial_metrics(
                            result,
                            sim.contact_distance,
                            sim.extension_fraction,
                            jerk_cutoff_hz=sim.jerk_cutoff_hz,
                        )
                        for metric, value in metrics.items():
                            rows.append(
                                {
                                    "run_id": run_id,
                                    "seed": seed,
                                    "dataset": dataset.name,
                                    "interaction": interaction,
                                    "model": model,
                                    "metric": metric,
                                    "value": value,
                                    "demo": demo.source_id,
                                    "controller": controller.name,
                                    "height_offset": offset,
                                }
                            )
                        distance = np.linalg.norm(result.robot_hand - result.human_hand, axis=1)
                        steps.append(
                            pd.DataFrame(
                                {
                                    "demo": demo.source_id,
                                    "interaction": interaction,
                                    "controller": controller.name,
                                    "height_offset": offset,
                                    "time": result.times,
                                    "distance": distance,
                                }
                            )
                        )
                        if figure:
                            strip[controller.name] = (result, demo)
                logger.info(
                    "%s, height offset %+.2f m: %d trials",
                    interaction,
                    offset,
                    len(test) * len(controllers),
                )
    results = pd.DataFrame(rows, columns=TIDY_COLUMNS)
    atomic_write_csv(summary(results, metrics=None), output_dir / "summary.csv")
    atomic_write_csv(pd.concat(steps, ignore_index=True), output_dir / "hand_distance.csv")
    if strip:
        _figures(strip, sim, output_dir)
    return results


#: The metrics of the printed summary (``summary.csv`` has all of them).
KEY_METRICS = (
    "distance_mean",
    "distance_min",
    "time_to_first_contact",
    "contact_reached",
    "log_dimensionless_jerk",
    "command_lag",
    "compute_frame_median_ms",
)


def summary(results: pd.DataFrame, metrics=KEY_METRICS) -> pd.DataFrame:
    """Mean over test demonstrations per height offset x interaction x controller (one column
    per metric; ``metrics=None`` keeps all), with the number of demonstrations ``n_demos``."""
    table = results if metrics is None else results[results["metric"].isin(metrics)]
    keys = ["height_offset", "interaction", "controller"]
    wide = table.pivot_table(
        index=keys, columns="metric", values="value", aggfunc="mean", sort=False
    )
    order = [m for m in (metrics or wide.columns) if m in wide.columns]
    wide = wide[order].rename_axis(columns=None)
    counts = results.groupby(keys, sort=False)["demo"].nunique().rename("n_demos")
    return wide.join(counts).reset_index()


def _figures(strip: dict, sim: PepperTrialsConfig, output_dir: Path) -> None:
    from hsmm_study.report.plot_sim import plot_frame_strip, plot_hand_distance
    from hsmm_study.report.style import new_figure, save_figure

    for name, (result, demo) in strip.items():
        fig, axes = new_figure(figsize=(2.2 * len(result.images), 2.2))
        plot_frame_strip(
            result.images,
            result.image_times,
            ax=axes[0, 0],
            title=f"{name}: {demo.source_id} ({demo.interaction})",
        )
        save_figure(fig, output_dir / f"frame_strip_{name}", formats=("png",))
    parts = [
        pd.DataFrame(
            {
                "controller": name,
                "time": r.times,
                "distance": np.linalg.norm(r.robot_hand - r.human_hand, axis=1),
            }
        )
        for name, (r, _) in strip.items()
    ]
    result, demo = next(iter(strip.values()))
    phase = np.flatnonzero(contact_phase(demo.leader[:, WRIST], sim.extension_fraction))
    span = (phase[0] / demo.rate_hz, (phase[-1] + 1) / demo.rate_hz)
    fig, axes = new_figure(figsize=(7, 3.2))
    plot_hand_distance(
        pd.concat(parts, ignore_index=True),
        ax=axes[0, 0],
        contact_span=span,
        contact_distance=sim.contact_distance,
        title=f"{demo.source_id} ({demo.interaction})",
    )
    save_figure(fig, output_dir / "hand_distance", formats=("png",))
