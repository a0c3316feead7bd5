"""Pepper trials: every controller on every test demonstration of a dataset, in pybullet.

Per interaction, one model (``cfg.model``: kind, states, reg, ...) is fitted on the training
demonstrations (leader wrist features + the follower retargeted to Pepper's angles, see
:mod:`hsmm_study.sim.training`); then every test demonstration is replayed in front of Pepper
with each controller (``hard_coded``, ``hsmm``, ``hsmm_ik``) at every placement of the sweep
(``sim.height_offsets`` x ``sim.distances``, plus the main condition, which by default is
derived from the training demonstrations' contact phases and Pepper's reach,
:func:`hsmm_study.sim.reach.derive_main_placement`). Metrics per trial are those of
:mod:`hsmm_study.sim.metrics`.

Writes into ``output_dir``: ``placement_derivation.csv`` and ``placement_candidates.csv``
(the main condition's derivation), ``reach_feasibility.csv`` (per placement and contact test
demonstration, and pooled: the fraction of contact-phase frames Pepper can reach, figure
``placement_reach_feasibility``), ``summary.csv`` (the mean of every metric over the test
demonstrations per placement x interaction x controller) and ``placement_tests.csv``
(:mod:`hsmm_study.sim.statistics`), ``retarget_clipping.csv``, ``hand_distance.csv`` (every
step of every trial: time, distance), ``placement_<metric>`` figures (the metric against
the placement), ``frame_strip_<controller>`` (rendered frames of one trial per controller)
and ``hand_distance`` (distance over time of that trial, all controllers), each figure as
PNG and PDF.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from hsmm_study.data import load_dataset
from hsmm_study.data.retarget import clipped_fractions
from hsmm_study.experiments import runner
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.plotting.sim import (
    plot_frame_strip,
    plot_hand_distance,
    plot_metric_by_placement,
    plot_reach_feasibility,
)
from hsmm_study.plotting.style import new_figure, save_figure
from hsmm_study.results import RESULT_COLUMNS, atomic_write_csv
from hsmm_study.sim.config import (
    CONTACT_INTERACTIONS,
    CONTROLLERS,
    MainPlacement,
    PepperTrialsConfig,
    main_placement,
    placements,
)
from hsmm_study.sim.controllers import (
    WRIST,
    HardCodedController,
    HardCodedTiming,
    HSMMController,
    HSMMIKController,
    contact_states,
)
from hsmm_study.sim.metrics import contact_phase, trial_metrics
from hsmm_study.sim.reach import derive_main_placement, palm_workspace, reach_feasibility
from hsmm_study.sim.scene import HumanPlacement, PepperScene
from hsmm_study.sim.statistics import TEST_METRICS, placement_tests, summary
from hsmm_study.sim.training import trial_observations
from hsmm_study.sim.trial import TrialSettings, control_times, run_trial, trial_settings

logger = logging.getLogger(__name__)

TIDY_COLUMNS = [
    *RESULT_COLUMNS,
    "demo",
    "controller",
    "height_offset",
    "human_distance",
]


def _sim_config(cfg) -> PepperTrialsConfig:
    """The ``sim`` node as its schema (typed at composition; its values are checked once, by
    :func:`hsmm_study.config_rules.validate_config` in the job)."""
    node = cfg.sim if "sim" in cfg and cfg.sim is not None else None
    if node is None:
        raise ValueError("the config has no 'sim' node; expected the pepper_trials settings there")
    sim = OmegaConf.to_object(node)
    if not isinstance(sim, PepperTrialsConfig):
        raise TypeError(f"config node sim must be typed by PepperTrialsConfig (compose the config "
                        f"with Hydra), found {type(sim).__name__}")
    return sim


def _run_id(cfg) -> str:

    if "experiment" not in cfg:
        cfg = OmegaConf.merge({"experiment": {"name": "pepper_trials"}}, cfg)
    return runner.run_id(cfg)


def _placement(sim: PepperTrialsConfig, height_offset: float, distance: float
               ) -> HumanPlacement:
    return HumanPlacement(
        distance=distance,
        lateral=sim.lateral,
        collar_height=sim.collar_height,
        height_offset=height_offset,
        palm_offset=sim.palm_offset,
    )


def _fit(cfg, interaction: str, train, random_state):

    X, lengths = trial_observations(train)
    sequences = np.split(X, np.cumsum(lengths)[:-1])
    kind = str(cfg.model.kind)
    return fit_model(
        cfg.model, kind, sequences, n_states_for(cfg.model, interaction), random_state
    )


def _controller(name: str, interaction: str, params, sim: PepperTrialsConfig, placement):
    if name == "hard_coded":
        return HardCodedController(
            interaction,
            HardCodedTiming(reach_s=sim.hard_coded_reach_s),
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
            standoff=sim.ik_standoff,
            min_contact_weight=sim.ik_min_contact_weight,
        )
    raise ValueError(f"unknown controller {name!r}; expected one of {CONTROLLERS}")


def _check_data(sim: PepperTrialsConfig, dataset, groups, interactions, tests) -> None:
    """Dataset-dependent checks of the sim settings, before any fit."""
    if sim.interactions:
        absent = sorted(set(sim.interactions) - set(groups))
        if absent:
            raise ValueError(
                f"sim.interactions {absent} are not in dataset {dataset.name!r} "
                f"(it has {sorted(groups)})"
            )
    if not interactions:
        raise ValueError(f"dataset {dataset.name!r} has none of the interactions to simulate")
    setting = TrialSettings(control_rate_hz=sim.control_rate_hz,
                            physics_rate_hz=sim.physics_rate_hz, max_seconds=sim.max_seconds)
    for interaction in interactions:
        train = [d for d in groups[interaction] if d.split == "train"]
        if not train or not tests[interaction]:
            raise ValueError(
                f"dataset {dataset.name!r}, {interaction}: {len(train)} train and "
                f"{len(tests[interaction])} test demonstrations; need at least one of each"
            )
        for demo in tests[interaction]:
            try:
                control_times(demo, setting)
            except ValueError as exc:
                raise ValueError(
                    f"sim.max_seconds={sim.max_seconds} with sim.control_rate_hz="
                    f"{sim.control_rate_hz:g}: {exc}"
                ) from exc


def run(cfg, output_dir: Path) -> pd.DataFrame:
    """Run every configured trial, write the tables and figures, return the tidy results."""

    sim = _sim_config(cfg)
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    dataset = load_dataset(cfg.dataset)
    seed = int(cfg.get("seed", 0) or 0)
    run_id = _run_id(cfg)
    groups = dataset.by_interaction()
    interactions = [i for i in (sim.interactions or groups) if i in groups]
    tests = {
        i: [d for d in groups[i] if d.split == "test"][: sim.max_test_demos] for i in interactions
    }
    _check_data(sim, dataset, groups, interactions, tests)
    children = np.random.SeedSequence(seed).spawn(len(interactions))
    main = _main_condition(sim, groups, interactions, output_dir)
    sweep = placements(sim, main)
    settings = {
        (offset, distance): trial_settings(sim, _placement(sim, offset, distance))
        for offset, distance in sweep
    }
    figure_demo = sim.figure_demo
    if figure_demo is None and interactions:
        first = "handshake" if tests.get("handshake") else interactions[0]
        figure_demo = tests[first][0].source_id if tests[first] else None
    clipping = clipped_fractions(
        [d for i in interactions for d in groups[i] if d.follower is not None]
    )
    clipping.insert(0, "dataset", dataset.name)
    atomic_write_csv(clipping, output_dir / CLIPPING_TABLE)
    reach = _reach_table(sim, sweep, tests, main)
    atomic_write_csv(reach, output_dir / REACH_TABLE)
    feasible = {(r.height_offset, r.human_distance, r.demo): r.reach_feasibility
                for r in reach.itertuples() if r.demo != POOLED_DEMOS}
    rows, steps = [], []
    strip: dict[str, tuple] = {}
    with PepperScene(physics_rate_hz=sim.physics_rate_hz, urdf=sim.urdf,
                     hand_link=sim.hand_link) as scene:
        for interaction, child in zip(interactions, children, strict=True):
            train = [d for d in groups[interaction] if d.split == "train"]
            test = tests[interaction]
            params = _fit(cfg, interaction, train, np.random.default_rng(child))
            for (offset, distance), setting in settings.items():
                controllers = [
                    _controller(name, interaction, params, sim, setting.placement)
                    for name in sim.controllers
                ]
                for demo in test:
                    for controller in controllers:
                        figure = (
                            sim.figures
                            and demo.source_id == figure_demo
                            and (offset, distance) == sweep[0]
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
                            reach_feasibility=feasible.get((offset, distance, demo.source_id)),
                        )
                        for metric, value in metrics.items():
                            rows.append(
                                {
                                    "run_id": run_id,
                                    "seed": seed,
                                    "dataset": dataset.name,
                                    "interaction": interaction,
                                    "metric": metric,
                                    "value": value,
                                    "demo": demo.source_id,
                                    "controller": controller.name,
                                    "height_offset": offset,
                                    "human_distance": distance,
                                }
                            )
                        gap = np.linalg.norm(result.robot_hand - result.human_hand, axis=1)
                        steps.append(
                            pd.DataFrame(
                                {
                                    "demo": demo.source_id,
                                    "interaction": interaction,
                                    "controller": controller.name,
                                    "height_offset": offset,
                                    "human_distance": distance,
                                    "time": result.times,
                                    "distance": gap,
                                    "touch": np.isfinite(result.hand_penetration),
                                }
                            )
                        )
                        if figure:
                            strip[controller.name] = (result, demo)
                logger.info(
                    "%s, height offset %+.2f m, distance %.2f m: %d trials",
                    interaction,
                    offset,
                    distance,
                    len(test) * len(controllers),
                )
    results = pd.DataFrame(rows, columns=TIDY_COLUMNS)
    atomic_write_csv(summary(results, metrics=None), output_dir / SUMMARY_TABLE)
    atomic_write_csv(placement_tests(results), output_dir / PLACEMENT_TESTS_TABLE)
    atomic_write_csv(pd.concat(steps, ignore_index=True), output_dir / HAND_DISTANCE_TABLE)
    if sim.figures:
        _placement_figures(results, output_dir)
        _reach_figure(reach, output_dir)
    if strip:
        _figures(strip, sim, output_dir)
    return results


#: The ``demo`` entry of the pooled rows of ``reach_feasibility.csv``.
POOLED_DEMOS = "all"


def _main_condition(sim: PepperTrialsConfig, groups, interactions, output_dir: Path
                    ) -> tuple[float, float]:
    """The main placement: derived from the training demonstrations of the contact
    interactions and Pepper's reach (``sim.main_placement=reach``; its numbers written to
    ``placement_derivation.csv``, its candidates to ``placement_candidates.csv``), else the
    configured one (also when no contact interaction is simulated)."""
    train = [d for i in interactions if i in CONTACT_INTERACTIONS
             for d in groups[i] if d.split == "train"]
    if sim.main_placement != MainPlacement.reach or not train:
        if sim.main_placement == MainPlacement.reach:
            logger.info("no contact interaction to derive the main placement from: the "
                        "configured one (natural height at %.2f m)", sim.distance)
        return main_placement(sim)
    derivation = derive_main_placement(
        train, lateral=sim.lateral, collar_height=sim.collar_height,
        palm_offset=sim.palm_offset, extension_fraction=sim.extension_fraction,
        tolerance=sim.reach_tolerance)
    atomic_write_csv(derivation.numbers, output_dir / DERIVATION_TABLE)
    atomic_write_csv(derivation.grid, output_dir / CANDIDATES_TABLE)
    return derivation.height_offset, derivation.distance


def _reach_table(sim: PepperTrialsConfig, sweep, tests, main) -> pd.DataFrame:
    """Reach feasibility per placement and contact test demonstration, plus per placement
    the contact-phase frames of all of them pooled (``demo`` = :data:`POOLED_DEMOS`);
    ``main`` marks the main condition."""
    demos = [d for i, ds in tests.items() if i in CONTACT_INTERACTIONS for d in ds]
    columns = ["height_offset", "human_distance", "main", "interaction", "demo", "n_frames",
               "reach_feasibility", "within_reach_sphere"]
    if not demos:
        return pd.DataFrame(columns=columns)
    workspace = palm_workspace()
    parts = []
    for offset, distance in sweep:
        table = reach_feasibility(demos, _placement(sim, offset, distance),
                                  sim.extension_fraction, workspace, sim.reach_tolerance)
        weights = table["n_frames"] / table["n_frames"].sum()
        pooled = {"interaction": POOLED_DEMOS, "demo": POOLED_DEMOS,
                  "n_frames": int(table["n_frames"].sum()),
                  "reach_feasibility": float((weights * table["reach_feasibility"]).sum()),
                  "within_reach_sphere": float((weights * table["within_reach_sphere"]).sum())}
        table = pd.concat([table, pd.DataFrame([pooled])], ignore_index=True)
        table.insert(0, "height_offset", offset)
        table.insert(1, "human_distance", distance)
        table.insert(2, "main", (offset, distance) == tuple(main))
        parts.append(table)
        logger.info("height offset %+.2f m, distance %.2f m: %.1f %% of %d contact-phase "
                    "frames reachable", offset, distance, 100 * pooled["reach_feasibility"],
                    pooled["n_frames"])
    return pd.concat(parts, ignore_index=True)[columns]


def _reach_figure(reach: pd.DataFrame, output_dir: Path) -> None:
    from hsmm_study.plotting.style import MAX_FIGURE_WIDTH, mark_simulated
    pooled = reach[reach["demo"] == POOLED_DEMOS]
    if pooled.empty:
        return
    fig, axes = new_figure(figsize=(min(1.2 * pooled["human_distance"].nunique() + 3.0,
                                        MAX_FIGURE_WIDTH),
                                    0.6 * pooled["height_offset"].nunique() + 1.8))
    plot_reach_feasibility(pooled, ax=axes[0, 0])
    mark_simulated(fig)
    save_figure(fig, output_dir / REACH_FIGURE)


def _placement_figures(results: pd.DataFrame, output_dir: Path) -> None:
    """One figure per :data:`~hsmm_study.sim.statistics.TEST_METRICS` metric: its mean over
    the contact interactions' test demonstrations (the scope of the pooled placement tests,
    for every metric, smoothness included) against the height offset, one line per
    controller, one panel per human distance (the report shows these files)."""
    from hsmm_study.plotting.style import MAX_FIGURE_WIDTH, mark_simulated
    from hsmm_study.sim.metrics import METRIC_UNITS

    if "human_distance" not in results:
        return
    results = results[results["interaction"].isin(CONTACT_INTERACTIONS)]
    distances = sorted(results["human_distance"].dropna().unique())
    for metric in TEST_METRICS:
        part = results[results["metric"] == metric]
        if part.empty:
            continue
        # one panel per human distance, up to three per row, one legend below them all
        ncols = min(3, len(distances))
        nrows = -(-len(distances) // ncols)
        fig, axes = new_figure(nrows, ncols, figsize=(MAX_FIGURE_WIDTH, 3.0 * nrows + 0.8),
                               sharey=True)
        for k, (ax, distance) in enumerate(zip(axes.flat, distances, strict=False)):
            plot_metric_by_placement(part[part["human_distance"] == distance], metric, ax=ax,
                                     title=f"human at {distance:g} m", legend=False,
                                     unit=METRIC_UNITS.get(metric, ""))
            if k + ncols < len(distances):
                ax.set_xlabel("")  # the panel below says it
            if k % ncols:
                ax.set_ylabel("")
        for ax in list(axes.flat)[len(distances):]:
            ax.set_visible(False)
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=len(labels),
                   frameon=False)
        fig.suptitle(f"{metric}: contact interactions", fontsize=10)
        mark_simulated(fig)
        save_figure(fig, output_dir / PLACEMENT_FIGURE.format(metric=metric))


def _figures(strip: dict, sim: PepperTrialsConfig, output_dir: Path) -> None:
    from hsmm_study.plotting.style import MAX_FIGURE_WIDTH, mark_simulated
    from hsmm_study.plotting.style import label as style_label

    for name, (result, demo) in strip.items():
        # rows of at most three frames, each frame a third of the text column wide
        per_row = 3
        rows = [slice(i, i + per_row) for i in range(0, len(result.images), per_row)]
        height, width = np.asarray(result.images[0]).shape[:2]
        row_height = MAX_FIGURE_WIDTH / per_row * height / width
        fig, axes = new_figure(len(rows), 1, figsize=(MAX_FIGURE_WIDTH,
                                                      row_height * len(rows) + 0.5))
        times = result.image_times
        for ax, part in zip(axes[:, 0], rows, strict=True):
            images = list(result.images[part])
            images += [np.full_like(images[0], 255)] * (per_row - len(images))
            shown = None if times is None else [*times[part], *[np.nan] * (per_row - len(
                result.images[part]))]
            plot_frame_strip(images, shown, ax=ax)
        fig.suptitle(f"{name}: {demo.source_id} ({style_label(demo.interaction)})",
                     fontsize=10)
        mark_simulated(fig)
        save_figure(fig, output_dir / FRAME_STRIP_FIGURE.format(controller=name))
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
    fig, axes = new_figure(figsize=(7.5, 3.4))
    plot_hand_distance(
        pd.concat(parts, ignore_index=True),
        ax=axes[0, 0],
        contact_span=span,
        contact_distance=sim.contact_distance,
        title=f"{demo.source_id} ({style_label(demo.interaction)})",
    )
    mark_simulated(fig)
    save_figure(fig, output_dir / HAND_DISTANCE_FIGURE)


#: The main condition's derivation (its numbers) and the candidates it chose from.
DERIVATION_TABLE = "placement_derivation.csv"
CANDIDATES_TABLE = "placement_candidates.csv"
#: Per placement and contact test: can Pepper's palm reach the human's (rows per demo and
#: pooled, ``demo`` = :data:`POOLED_DEMOS`).
REACH_TABLE = "reach_feasibility.csv"
#: The mean of every metric per placement x interaction x controller.
SUMMARY_TABLE = "summary.csv"
#: The controllers' paired tests per placement (:mod:`hsmm_study.sim.statistics`).
PLACEMENT_TESTS_TABLE = "placement_tests.csv"
CLIPPING_TABLE = "retarget_clipping.csv"
#: Every control step of every trial: time and hand distance.
HAND_DISTANCE_TABLE = "hand_distance.csv"
REACH_FIGURE = "placement_reach_feasibility.png"
#: A metric against the placement (``.format(metric=...)``).
PLACEMENT_FIGURE = "placement_{metric}.png"
#: Rendered frames of one trial (``.format(controller=...)``).
FRAME_STRIP_FIGURE = "frame_strip_{controller}.png"
HAND_DISTANCE_FIGURE = "hand_distance.png"

def printed_summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """What the CLI prints: the key metrics' means per placement x interaction x
    controller (:func:`hsmm_study.sim.statistics.summary`; the metrics carry their own
    units)."""
    return summary(results)


EXPERIMENT = Experiment(
    name="pepper_trials", schema=PepperTrialsConfig, group="sim", run=run,
    summary=printed_summary,
    tables=(DERIVATION_TABLE, CANDIDATES_TABLE, REACH_TABLE, SUMMARY_TABLE,
            PLACEMENT_TESTS_TABLE, CLIPPING_TABLE, HAND_DISTANCE_TABLE),
    figures=(REACH_FIGURE, HAND_DISTANCE_FIGURE, PLACEMENT_FIGURE, FRAME_STRIP_FIGURE))
