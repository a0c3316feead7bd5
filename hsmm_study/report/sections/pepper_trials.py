"""Simulated Pepper trials: the main placement, reach, the controllers' metrics and tests
per placement, and the human-model ablation (the ``pepper_trials`` experiment)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.experiments.pepper_trials import (
    CLIPPING_TABLE,
    DERIVATION_TABLE,
    FRAME_STRIP_FIGURE,
    HAND_DISTANCE_FIGURE,
    HAND_DISTANCE_TABLE,
    PLACEMENT_FIGURE,
    PLACEMENT_TESTS_TABLE,
    POOLED_DEMOS,
    REACH_FIGURE,
    REACH_TABLE,
    SUMMARY_TABLE,
)
from hsmm_study.plotting import style
from hsmm_study.plotting.sim import plot_hand_distance
from hsmm_study.report import paper
from hsmm_study.report.context import (
    TABLES,
    Context,
    concat_results,
    config_value,
    figure_grid,
    interaction_order,
    run_file,
    run_table,
)
from hsmm_study.report.document import Block, Figure, Paragraph
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section
from hsmm_study.results import atomic_write_csv
from hsmm_study.sim import statistics as sim_statistics


def main_placement(results: pd.DataFrame, runs: list[Run] | None = None) -> dict:
    """The main condition of a Pepper-trials table: the one the runs marked in their
    ``reach_feasibility.csv`` (``main``: derived from reach or configured), else the natural
    height (offset 0) when recorded, at the most common human distance of the main height
    (0.85 m by default)."""
    for run in reversed(runs or []):
        path = run.folder / REACH_TABLE
        if path.is_file():
            reach = pd.read_csv(path)
            marked = reach[reach["main"].astype(bool)] if "main" in reach else reach.iloc[:0]
            if not marked.empty:
                return {k: float(marked[k].iloc[0]) for k in ("height_offset",
                                                              "human_distance")}
    out = {}
    if "height_offset" in results:
        offsets = results["height_offset"]
        out["height_offset"] = 0.0 if (offsets == 0.0).any() else float(offsets.iloc[0])
    if "human_distance" in results and results["human_distance"].notna().any():
        part = results
        if "height_offset" in out:
            part = results[results["height_offset"] == out["height_offset"]]
        distances = part["human_distance"].dropna()
        out["human_distance"] = 0.85 if (distances == 0.85).any() else float(distances.iloc[0])
    return out


def _placement_paragraphs(runs: list[Run], where: str) -> list[Block]:
    """How the main condition was chosen (the run's ``placement_derivation.csv``) and the
    definitions of the contact and smoothness metrics."""
    blocks: list[Block] = []
    numbers = run_file(runs, DERIVATION_TABLE)
    if numbers is not None:
        value = numbers.set_index("quantity")["value"]
        blocks.append(Paragraph(
            f"Main condition from reach: Pepper's palm centre reaches at most "
            f"{value['pepper_reach_max']:.3f} m from its shoulder (its URDF chain within the "
            f"joint limits), the human's at most {value['human_reach_max']:.3f} m (the "
            f"demonstrations); of the {int(value['n_contact_frames'])} contact-phase frames of "
            f"the {int(value['n_demos'])} training demonstrations of the contact interactions, "
            f"Pepper reaches the most ({100 * value['main_reach_feasibility']:.1f} %, within "
            f"{value['reach_tolerance']:g} m) with the human at height offset "
            f"{value['main_height_offset']:+g} m and {value['main_distance']:g} m "
            "(`hsmm_study.sim.reach.derive_main_placement`; the run's "
            "`placement_derivation.csv`). The sweep adds the configured heights and distances, "
            "reachable or not."))
    else:
        blocks.append(Paragraph(f"Main condition: {where} (configured, not derived)."))
    blocks.append(Paragraph(
        "Contact metrics are counted inside the human's contact phase (the longest run of "
        "frames with the wrist at least 80 % of its largest forward displacement out): "
        "`contact_reached` (palm centres within 0.1 m at a step of the phase), "
        "`time_to_first_contact` (seconds from the phase's start), `touch_reached`, "
        "`touch_fraction` (pybullet contact of the hands' collision shapes); the "
        "`*_whole_trial` columns count every step of the trial (secondary). "
        "`reach_feasibility` is the fraction of the phase's frames Pepper's palm can reach "
        "(a property of the placement, not the controller). Smoothness, of Pepper's palm "
        "centre over the whole trial at the physics rate: `log_dimensionless_jerk` (LDLJ) of "
        "the path low-passed at 10 Hz, `sparc` (spectral arc length, cut-off at most 10 Hz, "
        "threshold 0.05, zero-padding 4) of the unfiltered speed; higher is smoother for "
        "both. The pooled placement tests and the placement figures cover the contact "
        "interactions for every metric (the hand wave has its own per-interaction tests)."))
    return blocks


#: The ``demo`` entry of the pooled rows the Pepper trials write to ``reach_feasibility.csv``.


def pooled_reach(runs: list[Run]) -> pd.DataFrame | None:
    """The runs' reach feasibility per placement, contact-phase frames of every contact test
    demonstration pooled (the rows the experiment wrote); None when no run wrote it."""
    reach = run_file(runs, REACH_TABLE)
    if reach is None or reach.empty:
        return None
    return reach[reach["demo"] == POOLED_DEMOS]


def _reach_table(ctx: Context, runs: list[Run]) -> list[Block]:
    """Reach feasibility per placement (pooled contact-phase frames of the contact test
    demonstrations) as a table, and the run's figure of it."""
    pooled = pooled_reach(runs)
    if pooled is None:
        return []
    wide = pooled.pivot_table(index="height_offset", columns="human_distance",
                              values="reach_feasibility", sort=True)
    wide = wide.sort_index(ascending=False)
    wide.columns = [f"{d:g} m" for d in wide.columns]
    wide = wide.reset_index()
    main = pooled[pooled["main"].astype(bool)]
    note = (f" (main condition: {main['height_offset'].iloc[0]:+g} m, "
            f"{main['human_distance'].iloc[0]:g} m)" if not main.empty else "")
    blocks: list[Block] = [ctx.table(
        wide, "pepper_reach_feasibility", "Reach feasibility per placement: the fraction of "
        "the contact test demonstrations' contact-phase frames (pooled) whose human palm "
        f"centre Pepper's palm centre can reach, per height offset (rows) and human distance "
        f"(columns){note}")]
    drawn = next((r for r in runs if (r.folder / REACH_FIGURE).is_file()),
                 None)
    if drawn is not None:
        figure = ctx.copy_figure(drawn, REACH_FIGURE,
                                 "pepper_placement_reach_feasibility",
                                 "SIMULATED. Reach feasibility per placement: the share of "
                                 "contact-phase frames Pepper's palm can reach (shade and "
                                 "number), human height offset by distance; the main "
                                 "condition is outlined. Look for where the share drops: "
                                 "there no controller can touch the hand")
        if figure is not None:
            blocks.append(figure)
    return blocks


def at_placement(table: pd.DataFrame, placement: dict) -> pd.DataFrame:
    mask = np.ones(len(table), dtype=bool)
    for key, value in placement.items():
        if key in table:
            mask &= np.isclose(table[key].astype(float), value)
    return table[mask]


def human_model(run: Run) -> str:
    """The human model of a Pepper-trials run (``sim.human``; runs written before the key
    existed replayed the recording)."""
    return str(config_value(run, "sim", "human", default="replay"))


def pepper_runs(ctx: Context) -> tuple[list[Run], dict[str, list[Run]]]:
    """The Pepper-trials runs of the main human model (``responsive`` when present) and the
    others by human model (the ablation, e.g. the open-loop ``replay``)."""
    groups: dict[str, list[Run]] = {}
    for run in ctx.runs_of("pepper_trials"):
        groups.setdefault(human_model(run), []).append(run)
    if not groups:
        return [], {}
    main = "responsive" if "responsive" in groups else next(iter(groups))
    return groups.pop(main), groups


def pooled_tests(runs: list[Run]) -> pd.DataFrame:
    tests = pd.concat([run_table([r], PLACEMENT_TESTS_TABLE) for r in runs], ignore_index=True)
    return tests[tests["scope"] == sim_statistics.POOLED] if "scope" in tests else tests


def _human_ablation(ctx: Context, ablation: dict[str, list[Run]], main: dict,
                    where: str) -> list[Block]:
    """Tables: the placement tests at the main placement under each other human model."""
    blocks: list[Block] = []
    for human, runs in ablation.items():
        pooled = at_placement(pooled_tests(runs), main)
        keep = [c for c in ("metric", "A", "B", "n", "mean_A", "mean_B", "mean_diff", "p_val",
                            "p_holm", "winner") if c in pooled]
        blocks.append(ctx.table(pooled[keep].reset_index(drop=True),
                                f"pepper_placement_tests_{human}",
                                f"Human-model ablation: which controller wins at the main "
                                f"condition ({where}) when the human is `{human}` "
                                "(`replay`: the recorded hand, open loop, never meeting the "
                                "robot), same tests as above"))
    return blocks


def simulation_figures(ctx: Context) -> list[Block]:
    """Tables and figures of the Pepper trials: the main condition, which controller wins
    at which placement, the retargeting's clipped frames, metrics against placement, frame
    strips and hand distance; the other human models as an ablation."""
    runs, ablation = pepper_runs(ctx)
    if not runs:
        return [ctx.missing("pepper_trials", "the simulated Pepper trials (frame strips, "
                            "hand-distance plot, per-controller metrics)")]
    results = concat_results(runs)
    main = main_placement(results, runs)
    where = ", ".join(f"{k.replace('_', ' ')} {v:g} m" for k, v in main.items())
    blocks: list[Block] = [Paragraph(
        "Both hands are their palm centres (Pepper's 0.07 m, the human's 0.05 m beyond the "
        "wrist); the contact metrics are computed for the contact interactions only (not the "
        "hand wave); a time to contact or touch is the mean over the trials that reached it, "
        "`contact_reached` and `touch_reached` are the reach rates. Self-collision between "
        f"Pepper's arm and its body is on. Main condition: {where}."),
        *_placement_paragraphs(runs, where)]
    blocks += _reach_table(ctx, runs)
    summaries = pd.concat([run_table([r], SUMMARY_TABLE) for r in runs], ignore_index=True)
    tests = pd.concat([run_table([r], PLACEMENT_TESTS_TABLE) for r in runs], ignore_index=True)
    blocks.append(Paragraph(f"Human model of these trials: `{human_model(runs[-1])}`"
                            + (f"; the ablation tables at the end repeat the tests with "
                               f"{', '.join(f'`{h}`' for h in ablation)}" if ablation else "")
                            + "."))
    summary = at_placement(summaries, main)
    keys = [*_placement_cols(summary), "interaction", "controller"]
    table = summary[[*keys, *(m for m in sim_statistics.KEY_METRICS if m in summary),
                     "n_demos"]].reset_index(drop=True)
    blocks.append(ctx.table(table, "pepper_trials", f"Trial metrics at the main condition "
                            f"({where}) per interaction and controller, mean over `n_demos` "
                            "test demonstrations (distances m, times s, compute ms)"))
    if not tests.empty:
        pooled = tests[tests["scope"] == sim_statistics.POOLED]
        keep = [c for c in ("height_offset", "human_distance", "metric", "A", "B", "n",
                            "mean_A", "mean_B", "mean_diff", "T", "p_val", "W_val",
                            "p_val_wilcoxon", "p_holm", "winner") if c in pooled]
        blocks.append(ctx.table(at_placement(pooled, main)[keep].reset_index(drop=True),
                                "pepper_placement_tests",
                                f"Which controller wins at the main condition ({where}): "
                                "paired t-test (T, p_val) and exact Wilcoxon signed-rank test "
                                "(W_val, p_val_wilcoxon) of A - B across the contact "
                                "interactions' test demonstrations; p_holm: the t-test's p "
                                "Holm-corrected over the placements; winner: the better "
                                "controller where p_holm < 0.05"))
        wins = (pooled.groupby(["metric", "A", "B", "winner"]).size().rename("placements")
                .reset_index())
        blocks.append(ctx.table(wins, "pepper_placement_wins", "Number of placements (of "
                                f"{pooled.groupby(_placement_cols(pooled)).ngroups}) at "
                                "which each controller of a pair wins (p_holm < 0.05; none: "
                                "no significant difference), contact interactions pooled"))
        full = atomic_write_csv(tests.reset_index(drop=True),
                                ctx.out_dir / TABLES / "pepper_placement_tests_all.csv")
        blocks.append(Paragraph(f"Every placement, metric and scope (each interaction and "
                                f"pooled): [`{ctx._record(full)}`]({ctx._record(full)})."))
    clipping = [pd.read_csv(r.folder / CLIPPING_TABLE) for r in runs
                if (r.folder / CLIPPING_TABLE).is_file()]
    if clipping:
        frame = pd.concat(clipping, ignore_index=True)
        wide = frame.pivot_table(index=["dataset", "interaction"], columns="joint",
                                 values="clipped_fraction", sort=False).reset_index()
        wide.columns.name = None
        per_interaction = [c for c in ("n_frames", "unreached_fraction",
                                       "hand_error_median_mm", "hand_error_p95_mm",
                                       "hand_error_max_mm") if c in frame]
        counts = frame.groupby(["dataset", "interaction"], sort=False)[per_interaction].first()
        wide = wide.merge(counts.reset_index(), on=["dataset", "interaction"])
        if "n_jumps" in frame:
            jumps = frame[frame["joint"] == "any"].set_index(["dataset", "interaction"])
            wide = wide.merge(jumps["n_jumps"].rename("jumps_over_30deg").reset_index(),
                              on=["dataset", "interaction"])
        blocks.append(ctx.table(wide, "retarget_clipping", "Retargeting the follower's arm "
                                "onto Pepper's (bounded least squares on the palm, then the "
                                "upper arm's direction, warm-started per frame): per joint the "
                                "fraction of frames held at one of Pepper's limits (any: at "
                                "least one joint); `unreached_fraction`: frames whose palm "
                                "stays more than the reach tolerance from the scaled human "
                                "palm, with the palm error's median, 95th percentile and "
                                "maximum (mm); `jumps_over_30deg`: frames in which a joint "
                                "turns more than 30° (all demonstrations)"))
    for metric in sim_statistics.TEST_METRICS:
        scope = "the contact interactions"  # the pooled tests' scope, every metric
        drawn = (r for r in runs if (r.folder / PLACEMENT_FIGURE.format(metric=metric)).is_file())
        run = next(drawn, None)
        if run is not None:
            blocks.append(ctx.copy_figure(
                run, PLACEMENT_FIGURE.format(metric=metric), f"pepper_placement_{metric}",
                f"SIMULATED. `{metric}` against the human's height offset, one line per "
                f"controller, one panel per human distance (mean ± SE over the test "
                f"demonstrations of {scope}): look for the placements where the lines "
                "part; the placement tests above say which gap is significant"))
    distance = _hand_distance_figure(ctx, runs, main)
    if distance is not None:
        blocks.append(distance)
    strip_prefix = FRAME_STRIP_FIGURE.split("{")[0]
    for run in runs:
        for png in sorted(run.folder.glob("*.png")):
            if png.stem.startswith("placement_") or png.name == HAND_DISTANCE_FIGURE:
                continue  # shown above: the reach figure beside its table, the distances
            if png.name.startswith(strip_prefix):
                controller = png.stem.removeprefix(strip_prefix)
                caption = (f"SIMULATED. Rendered frames of the `{controller}` controller "
                           f"({run.dataset}, first test demonstration; time under each "
                           "frame): watch Pepper's right hand move towards the human's "
                           "hand during the contact phase")
            else:
                caption = f"SIMULATED. {style.label(png.stem)} ({run.dataset})"
            copied = ctx.copy_figure(run, png.name, f"sim_{png.stem}", caption)
            if copied is not None:
                blocks.append(copied)
    blocks.extend(_human_ablation(ctx, ablation, main, where))
    return blocks


def _placement_cols(table: pd.DataFrame) -> list[str]:
    return [c for c in ("height_offset", "human_distance") if c in table]


def _hand_distance_figure(ctx: Context, runs: list[Run], main: dict | None = None
                          ) -> Figure | None:
    """Hand-to-hand distance over time, all controllers, one test demo per contact
    interaction at the main condition (``main``; else :func:`_main_placement` of the table),
    from the runs' ``hand_distance.csv``."""
    tables = [pd.read_csv(r.folder / HAND_DISTANCE_TABLE) for r in runs
              if (r.folder / HAND_DISTANCE_TABLE).is_file()]
    if not tables:
        return None
    data = pd.concat(tables, ignore_index=True)
    main = main or main_placement(data)
    data = at_placement(data, main)
    offset = main.get("height_offset", 0.0)
    interactions = [i for i in interaction_order(data["interaction"]) if i != "hand_wave"]
    if not interactions:
        return None
    # one interaction per row at the text column's width, one legend below them
    fig, axes = figure_grid(len(interactions), 1, figsize=(style.MAX_FIGURE_WIDTH,
                                                           2.6 * len(interactions) + 0.6),
                            sharey=True)
    for ax, name in zip(axes[:, 0], interactions, strict=True):
        part = data[data["interaction"] == name]
        demo = part["demo"].iloc[0]
        plot_hand_distance(part[part["demo"] == demo], ax=ax,
                           title=f"{style.label(name)} (test demonstration {demo})",
                           legend=False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    style.mark_simulated(fig)
    distance = main.get("human_distance")
    at = f", human at {distance:g} m" if distance is not None else ""
    return ctx.figure(fig, "pepper_hand_distance", "SIMULATED. Palm-to-palm distance over "
                      "time for each controller, first test demonstration per contact "
                      f"interaction (human height offset {offset:g} m{at}: the main "
                      "condition). Look at how close each controller's line comes to zero "
                      "and how early it gets there")


SECTION = Section("Simulated Pepper trials", order=100,
                  intro=(Paragraph(f"The paper: {paper.SIMULATION_FINDING}."),),
                  artefacts={"simulation": simulation_figures})
