"""One function per artefact of the report: collected runs in, figures and tables out.

Each artefact is ``fn(ctx: Context) -> list[Block]``: it reads the runs of its experiment
from ``ctx.runs``, writes its figures (PNG + PDF, ``figures/``) and tables (CSV + Markdown,
``tables/``) under ``ctx.out_dir`` and returns the report blocks that show them beside the
reference's number or finding. When the runs it needs are absent it returns a paragraph
saying which results are missing and the command that produces them; it never invents a
number. The statistics are the experiment modules' own functions; the drawing is the
``plot_*`` functions'. ``analysis/`` holds one thin script per artefact.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hsmm_study.config import EXPERIMENTS
from hsmm_study.data.registry import dataset_entries
from hsmm_study.plotting import study as plot_study
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import (
    plot_model_comparison,
    plot_noise_test,
    plot_selection_scores,
    plot_transition_matrix,
)
from hsmm_study.plotting.sim import plot_hand_distance
from hsmm_study.report import claims
from hsmm_study.report import reference as ref
from hsmm_study.report.document import (
    Block,
    Figure,
    Paragraph,
    Table,
    format_frame,
    format_number,
    markdown_table,
)
from hsmm_study.report.runs import Run
from hsmm_study.reproduction import commands_for
from hsmm_study.results import atomic_write_bytes, atomic_write_csv, atomic_write_text
from hsmm_study.sim import statistics as sim_statistics

logger = logging.getLogger(__name__)

FIGURES = "figures"
TABLES = "tables"
SIMULATED_STUDY_DIR = "examples/study/simulated"


@dataclass
class Context:
    """Where the artefacts read (``runs``) and write (``out_dir``), and what they wrote."""

    runs: dict[str, list[Run]]
    out_dir: Path
    results_dir: Path = Path("outputs/reproduce")
    #: Every file written, relative to ``out_dir``.
    written: list[str] = field(default_factory=list)

    def runs_of(self, experiment: str) -> list[Run]:
        return self.runs.get(experiment, [])

    def _record(self, path: Path) -> str:
        rel = Path(path).relative_to(self.out_dir).as_posix()
        if rel not in self.written:
            self.written.append(rel)
        return rel

    def figure(self, fig, name: str, caption: str) -> Figure:
        """Save ``fig`` as ``figures/name.png`` and ``.pdf``; the block that shows it."""
        png, pdf = style.save_figure(fig, self.out_dir / FIGURES / name)
        return Figure(caption, self._record(png), self._record(pdf))

    def copy_figure(self, run: Run, filename: str, name: str, caption: str) -> Figure | None:
        """Copy a figure a run wrote into ``figures/``: its PNG, and its PDF when present
        (else a PDF that holds the PNG); None when the run wrote no such file."""
        source = run.folder / filename
        if not source.is_file():
            return None
        data = source.read_bytes()
        png = atomic_write_bytes(self.out_dir / FIGURES / f"{name}.png", data)
        pdf_source = source.with_suffix(".pdf")
        pdf_bytes = pdf_source.read_bytes() if pdf_source.is_file() else style.png_as_pdf(data)
        pdf = atomic_write_bytes(self.out_dir / FIGURES / f"{name}.pdf", pdf_bytes)
        return Figure(caption, self._record(png), self._record(pdf))

    def table(self, frame: pd.DataFrame, name: str, caption: str) -> Table:
        """Write ``frame`` as ``tables/name.csv`` (full precision) and ``.md``."""
        csv = atomic_write_csv(frame, self.out_dir / TABLES / f"{name}.csv")
        shown = format_frame(frame)
        md = atomic_write_text(self.out_dir / TABLES / f"{name}.md",
                               f"{caption}\n\n{markdown_table(shown)}\n")
        self._record(md)
        return Table(caption, shown, self._record(csv))

    def missing(self, experiment: str, what: str) -> Paragraph:
        """The paragraph that names missing results and the command that produces them."""
        commands = commands_for(experiment, self.results_dir) or [
            f"hsmm-study experiment={experiment}"]
        listed = "; ".join(f"`{c}`" for c in commands)
        return Paragraph(f"**Missing:** {what}: no complete `{experiment}` run under the "
                         f"results folder. Produce it with {listed}, then rebuild the "
                         "report with `make report`.")


def _figure_grid(nrows=1, ncols=1, figsize=(7.0, 4.0), **kwargs):
    return style.new_figure(nrows, ncols, figsize=figsize, **kwargs)


def _concat(runs: list[Run]) -> pd.DataFrame:
    return pd.concat([r.results for r in runs], ignore_index=True, sort=False)


def _config_value(run: Run, *keys, default=None):
    node = run.config
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return default
        node = node[key]
    return node


class MissingTable(LookupError):
    """A run lacks a table its experiment writes (a run of an older version)."""


def run_table(runs: list[Run], filename: str) -> pd.DataFrame:
    """The table ``filename`` that the runs' experiment wrote beside its results (its
    statistics: the report recomputes none). Of several runs with one setting the last
    found is shown (logged); ``MissingTable`` when it has no such file."""
    if len(runs) > 1:
        logger.warning("%d runs of %s with one setting; the report shows the last found, %s",
                       len(runs), runs[-1].experiment, runs[-1].folder)
    path = runs[-1].folder / filename
    if not path.is_file():
        raise MissingTable(f"{path} is missing (rerun {runs[-1].experiment} with this "
                           "version to write it)")
    return pd.read_csv(path)


def _interaction_order(values) -> list[str]:
    known = list(ref.STATES)
    found = list(dict.fromkeys(values))
    return [n for n in known if n in found] + [n for n in found if n not in known]


# -- the covariance regularisation of a run -----------------------------------------------

#: (model.reg_scale, model.reg_schedule) -> label; runs written before these keys existed
#: used absolute reg at every M-step.
REG_SETTINGS = {
    ("data", "constant"): "relative reg (default)",
    ("absolute", "constant"): "absolute reg",
    ("absolute", "init_then_squared"): "absolute reg, reg² per M-step (reference implementation)",
    ("data", "init_then_squared"): "relative reg, reg² per M-step",
}
DEFAULT_REG_SETTING = ("data", "constant")


def reg_setting(run: Run) -> tuple[str, str]:
    """``(reg_scale, reg_schedule)`` of a run's models."""
    model = _config_value(run, "model", default={}) or {}
    return (str(model.get("reg_scale", "absolute")), str(model.get("reg_schedule", "constant")))


def reg_label(setting: tuple[str, str]) -> str:
    return REG_SETTINGS.get(setting, f"reg_scale={setting[0]}, reg_schedule={setting[1]}")


def by_reg_setting(runs: list[Run]) -> dict[tuple[str, str], list[Run]]:
    """The runs grouped by regularisation setting, the default first."""
    groups: dict[tuple[str, str], list[Run]] = {}
    for run in runs:
        groups.setdefault(reg_setting(run), []).append(run)
    order = sorted(groups, key=lambda s: (s != DEFAULT_REG_SETTING, list(REG_SETTINGS).index(s)
                                          if s in REG_SETTINGS else len(REG_SETTINGS)))
    return {s: groups[s] for s in order}


def main_runs(runs: list[Run]) -> tuple[list[Run], str]:
    """The runs of the default regularisation (else of the first setting) and its label;
    the other settings are the regularisation ablation."""
    if not runs:
        return [], reg_label(DEFAULT_REG_SETTING)
    setting, chosen = next(iter(by_reg_setting(runs).items()))
    return chosen, reg_label(setting)


# -- method and data ---------------------------------------------------------------------

DATA_SOURCES = {entry.name: entry.description for entry in dataset_entries()}


def study_source(run: Run) -> str:
    """Where a study run's ratings came from: the simulated example or the user's CSVs."""
    ratings = str(_config_value(run, "study", "ratings", default=""))
    if Path(ratings).as_posix().rstrip("/").endswith(f"{SIMULATED_STUDY_DIR}/ratings.csv"):
        return ("SIMULATED example study (`examples/study/simulated`, generated by "
                "`hsmm_study.study.simulate`; no person took part)")
    return f"questionnaire CSVs given by the user (`{ratings}`)"


def data_source(run: Run) -> str:
    """A one-line description of the data a run used."""
    if run.experiment == "study_analysis":
        return study_source(run)
    name = str(_config_value(run, "dataset", "name", default=run.dataset))
    return DATA_SOURCES.get(name, f"dataset `{name}`")


def data_table(ctx: Context) -> list[Block]:
    """Table: every run with its experiment, dataset, data source, split and repeats."""
    rows = []
    for experiment, runs in ctx.runs.items():
        for run in runs:
            n_steps = _config_value(run, "features", "n_steps")
            rows.append({
                "experiment": experiment,
                "run": folder_label(run.folder, ctx.results_dir),
                "dataset": run.dataset,
                "data": data_source(run),
                "repeats": (_config_value(run, "repeats")
                            if experiment in EXPERIMENTS and EXPERIMENTS[experiment].repeated
                            else None),
                "batch_size": _config_value(run, "experiment", "batch_size"),
                "resampled_steps": n_steps,
                "seed": run.manifest.get("seed"),
            })
    if not rows:
        return [Paragraph("**Missing:** no complete run under the results folder; run "
                          "`make reproduce` to produce every result.")]
    frame = pd.DataFrame(rows)
    return [ctx.table(frame, "data_sources", "The runs of this report and their data "
                      "(`resampled_steps` empty: recorded lengths kept)")]


def folder_label(folder: Path, results_dir: Path) -> str:
    """``folder`` relative to ``results_dir`` (its name when outside)."""
    try:
        return Path(folder).resolve().relative_to(Path(results_dir).resolve()).as_posix()
    except ValueError:
        return Path(folder).name


# -- hyperparameters ----------------------------------------------------------------------

def _model_config(ctx: Context) -> tuple[dict | None, str | None]:
    for experiment in ("hyperparameters", "model_comparison", "classifier_accuracy",
                       "noise_test", "regularisation", "model_inspection"):
        for run in main_runs(ctx.runs_of(experiment))[0]:
            model = _config_value(run, "model")
            if isinstance(model, dict):
                return model, experiment
    return None, None


def hyperparameters_table(ctx: Context) -> list[Block]:
    """Table: states and reg per interaction beside the reference's, and the numbers of
    states the model-selection scores pick (when a ``hyperparameters`` run exists)."""
    model, source = _model_config(ctx)
    if model is None:
        return [ctx.missing("hyperparameters", "the model hyperparameters used")]
    per = model.get("states_per_interaction") or {}
    selection = _concat(ctx.runs_of("hyperparameters")) if ctx.runs_of("hyperparameters") \
        else None
    rows = []
    for name in _interaction_order([*ref.STATES, *per]):
        row = {"interaction": name, "n_states": model.get("n_states") or per.get(name),
               "n_states_reference": ref.STATES.get(name), "reg": model.get("reg"),
               "reg_scale": model.get("reg_scale", "absolute"),
               "reg_schedule": model.get("reg_schedule", "constant"),
               "reg_reference_absolute": ref.REG}
        if selection is not None:
            for metric in ("best_n_states_bic", "best_n_states_heldout"):
                hit = selection[(selection["interaction"] == name)
                                & (selection["metric"] == metric)]["value"]
                row[metric] = float(hit.iloc[0]) if not hit.empty else None
        row.update({"model": model.get("kind"), "duration_model": model.get("duration_model")})
        rows.append(row)
    frame = pd.DataFrame(rows)
    picked = ("; `best_n_states_bic` / `best_n_states_heldout`: the states with the lowest "
              "BIC / highest held-out log-likelihood" if selection is not None else "")
    scale = ("relative to each feature's training variance" if str(model.get("reg_scale"))
             == "data" else "absolute")
    return [ctx.table(frame, "hyperparameters", f"Hyperparameters per interaction (from the "
                      f"`{source}` run's config) beside the reference's; `reg` is {scale} "
                      f"(`reg_scale`), the reference's `reg_reference_absolute` is absolute "
                      f"(m² and (m/frame)²){picked}")]


def selection_scores(ctx: Context) -> list[Block]:
    """Table and figure: model-selection scores over n_states (the hyperparameters run)."""
    runs = ctx.runs_of("hyperparameters")
    if not runs:
        return [ctx.missing("hyperparameters", "the model-selection scores (BIC, held-out "
                            "log-likelihood over n_states)")]
    results = _concat(runs)
    if "n_states" not in results.columns:
        return [Paragraph("**Missing:** the `hyperparameters` results have no `n_states` "
                          f"column (found {list(results.columns)}); no selection table.")]
    scores = (results.groupby(["interaction", "metric", "n_states"], sort=False)["value"]
              .mean().reset_index())
    wide = scores.pivot_table(index=["interaction", "n_states"], columns="metric",
                              values="value", sort=False).reset_index()
    wide.columns.name = None
    blocks: list[Block] = [ctx.table(wide, "model_selection", "Model-selection scores "
                                     "per interaction and number of states (BIC: lower is "
                                     "better; log-likelihoods: higher is better)")]
    metrics = list(dict.fromkeys(scores["metric"]))
    fig, axes = _figure_grid(1, len(metrics), figsize=(4.2 * len(metrics), 3.6))
    for ax, metric in zip(axes[0], metrics, strict=True):
        plot_selection_scores(scores, metric=metric, ax=ax)
        ax.set_title(style.label(metric))
    blocks.append(ctx.figure(fig, "model_selection", "Model-selection scores against the "
                             "number of states; the reference used 4 / 4 / 8 / 3 states"))
    return blocks


# -- regularisation ------------------------------------------------------------------------

def regularisation_figures(ctx: Context) -> list[Block]:
    """Figures and table: MSE and jaggedness per reg, and predictions against ground truth."""
    runs = ctx.runs_of("regularisation")
    if not runs:
        return [ctx.missing("regularisation", "the regularisation sweep")]
    table = run_table(runs, "statistics.csv")
    wide = table.pivot_table(index=["interaction", "reg"], columns="metric",
                             values=["mean", "sd"], sort=False)
    wide.columns = [f"{metric}_{stat}" for stat, metric in wide.columns]
    wide = wide.reset_index()
    order = [c for m in ("mse_position", "jaggedness", "jaggedness_truth")
             for c in (f"{m}_mean", f"{m}_sd") if c in wide.columns]
    rank = {name: i for i, name in enumerate(_interaction_order(wide["interaction"]))}
    wide = wide[["interaction", "reg", *order]].sort_values(
        ["interaction", "reg"], ascending=[True, False],
        key=lambda col: col.map(rank) if col.name == "interaction" else col)
    blocks: list[Block] = [ctx.table(wide, "regularisation", "Position MSE (m²) and "
                                     "jaggedness (mean absolute second difference, m/step²) "
                                     "per reg; reference reg = 1e-2")]
    fig, axes = _figure_grid(1, 2, figsize=(10.0, 3.8))
    for ax, metric, ylabel in ((axes[0, 0], "mse_position", "position MSE (m²)"),
                               (axes[0, 1], "jaggedness", "jaggedness (m/step²)")):
        for j, name in enumerate(_interaction_order(table["interaction"])):
            block = table[(table["interaction"] == name) & (table["metric"] == metric)]
            block = block.sort_values("reg")
            ax.errorbar(block["reg"], block["mean"], yerr=block["sd"], marker="o",
                        capsize=2, label=style.label(name),
                        color=style.colour(name, j))
            if metric == "jaggedness":
                truth = table[(table["interaction"] == name)
                              & (table["metric"] == "jaggedness_truth")]["mean"]
                if not truth.empty:
                    ax.axhline(float(truth.iloc[0]), linestyle=":", linewidth=0.8,
                               color=style.colour(name, j))
        ax.set_xscale("log")
        ax.set_xlabel("covariance regularisation reg")
        ax.set_ylabel(ylabel)
        ax.axvline(ref.REG, color=style.colour("reference_study"), linewidth=0.6,
                   linestyle="--")
    axes[0, 1].set_title("dotted: the recorded follower's jaggedness", fontsize=8)
    axes[0, 0].legend()
    blocks.append(ctx.figure(fig, "regularisation_metrics", "Position MSE and jaggedness "
                             "against reg (mean ± SD over repeats; dashed line: the "
                             "reference's reg = 1e-2)"))
    copied = ctx.copy_figure(runs[0], "regularisation.png", "regularisation_predictions",
                             "Predicted follower positions against the ground truth for each "
                             "reg (first test demonstration, repeat 0; drawn by the run)")
    if copied is not None:
        blocks.append(copied)
    return blocks


# -- model inspection ----------------------------------------------------------------------

def model_inspection_figures(ctx: Context) -> list[Block]:
    """Figures and tables: a trained model per inspected interaction (handshake, rocket)."""
    runs = ctx.runs_of("model_inspection")
    if not runs:
        return [ctx.missing("model_inspection", "the trained-model inspection")]
    blocks: list[Block] = []
    for run in sorted(runs, key=lambda r: _interaction_order([r.results["interaction"].iloc[0]])):
        results = run.results
        name = str(results["interaction"].iloc[0])
        rate = _config_value(run, "dataset", "rate_hz")
        states = results[results["metric"].isin(["mean_duration_frames", "self_transition"])]
        per_state = states.pivot_table(index="rank", columns="metric", values="value")
        per_state = per_state.reset_index().rename(columns={"rank": "state"})
        per_state.columns.name = None
        if rate:
            per_state["mean_duration_s"] = per_state["mean_duration_frames"] / float(rate)
        blocks.append(ctx.table(per_state, f"model_{name}", f"Trained {run.dataset} model of "
                                f"{style.label(name)}: states in temporal order, mean duration "
                                "and self-transition probability"))
        figure = ctx.copy_figure(run, "model_inspection.png", f"model_{name}",
                                 f"{style.label(name)}: follower training trajectories with "
                                 "the numbered Gaussians (2 SD), transition matrix and duration "
                                 "distributions (drawn by the run)")
        if figure is not None:
            blocks.append(figure)
        trans = results[results["metric"] == "transition_probability"]
        if not trans.empty and "to_state" in trans.columns:
            n = int(trans["state"].max()) + 1
            matrix = np.zeros((n, n))
            matrix[trans["state"].astype(int), trans["to_state"].astype(int)] = trans["value"]
            rank = (results[results["metric"] == "temporal_rank"]
                    .set_index("state")["value"].astype(int))
            order = [int(s) for s in rank.sort_values().index]
            fig, axes = _figure_grid(figsize=(4.6, 4.0))
            plot_transition_matrix(matrix, order=order, ax=axes[0, 0])
            axes[0, 0].set_title(f"{style.label(name)}: transition matrix")
            blocks.append(ctx.figure(fig, f"transitions_{name}", f"{style.label(name)}: "
                                     "transition probabilities between states numbered in "
                                     "temporal order"))
    names = {str(r.results["interaction"].iloc[0]) for r in runs}
    for wanted in ("handshake", "rocket_fist_bump"):
        if wanted not in names:
            blocks.append(ctx.missing("model_inspection", f"the {style.label(wanted)} model"))
    return blocks


# -- model comparison ----------------------------------------------------------------------

#: Caption of a paired statistics table (experiments/statistics.py writes the columns).
TEST_CAPTION = (
    "`mean_diff`: mean over repeats of the paired difference to {baseline} (same training "
    "batch), with its 95 % CI (`ci_low`, `ci_high`) and `relative_diff` = mean_diff / "
    "baseline mean; `t`, `df`, `p`: the corrected resampled t-test (Nadeau & Bengio 2003: "
    "the repeats share their demonstrations, so the variance is inflated by 1/J + "
    "n_test/n_train), significant when p < {alpha:g}, `better` the better approach then; "
    "`t_welch`, `p_welch`: the reference's protocol (Welch over repeats as if independent; "
    "it grows with the number of repeats and is shown for comparison only)")


def _statistics_table(stats: pd.DataFrame, group: str) -> pd.DataFrame:
    columns = ["interaction", group, "n", "mean", "sd", "mean_diff", "ci_low", "ci_high",
               "relative_diff", "better", "t", "df", "p", "significant", "t_welch", "p_welch"]
    return stats[[c for c in columns if c in stats.columns]].reset_index(drop=True)


def constant_repeats_note(stats: pd.DataFrame) -> list[Block]:
    """A warning when no value varied over the repeats (t-tests between constants)."""
    if stats.empty or int(stats["n"].max()) < 2 or not (stats["sd"].fillna(0.0) == 0.0).all():
        return []
    return [Paragraph("**Note:** no value varied over the repeats (SD 0 for every approach "
                      "and interaction), e.g. because every repeat trained on all training "
                      "demonstrations when there are fewer than the batch size; t-tests "
                      "between constants carry no information, so ignore the asterisks and "
                      "p-values of this table.")]


def _run_statistics(runs: list[Run]) -> tuple[float, pd.DataFrame]:
    """The runs' significance level and the ``statistics.csv`` their experiment wrote."""
    alpha = float(_config_value(runs[-1], "experiment", "alpha", default=0.05))
    return alpha, run_table(runs, "statistics.csv")


def model_comparison_figures(ctx: Context) -> list[Block]:
    """Figures and table: MSE per approach per interaction and averaged, * p < 0.05."""
    all_runs = ctx.runs_of("model_comparison")
    if not all_runs:
        return [ctx.missing("model_comparison", "the model comparison")]
    runs, setting = main_runs(all_runs)
    alpha, stats = _run_statistics(runs)
    blocks: list[Block] = []
    for metric, unit in (("mse_position", "m²"), ("mse_all", "mixed units")):
        part = stats[stats["metric"] == metric]
        if part.empty:
            continue
        blocks.append(ctx.table(_statistics_table(part, "model"), f"model_comparison_{metric}",
                                f"Model comparison, {style.label(metric)} ({unit}), {setting}: "
                                f"mean and SD over {int(part['n'].max())} repeats; "
                                f"{TEST_CAPTION.format(baseline='`hsmm`', alpha=alpha)}"))
        blocks.extend(constant_repeats_note(part))
    position = stats[stats["metric"] == "mse_position"]
    per = position[position["interaction"] != "average"]
    avg = position[position["interaction"] == "average"]
    fig, axes = _figure_grid(1, 2, figsize=(12.0, 4.2), gridspec_kw={"width_ratios": [4, 1.3]})
    plot_model_comparison(per, metric="mse_position", ax=axes[0, 0])
    axes[0, 0].set_title("per interaction")
    plot_model_comparison(avg, metric="mse_position", ax=axes[0, 1])
    axes[0, 1].set_title("average over interactions")
    axes[0, 1].legend().remove()
    for ax in axes[0]:
        ax.set_ylabel("follower position MSE (m²)")
    blocks.append(ctx.figure(fig, "model_comparison", "Follower position MSE per approach: "
                             "bars mean ± SD, thin lines min-max, * p < 0.05 against the "
                             "`hsmm` approach (one HSMM per interaction on positions and "
                             "velocities)"))
    blocks.extend(_model_comparison_ablation(ctx, all_runs))
    return blocks


def _model_comparison_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: the `hsmm` approach's position MSE per regularisation setting."""
    def hsmm_mse(chosen: list[Run]) -> pd.Series:
        stats = _run_statistics(chosen)[1]
        part = stats[(stats["metric"] == "mse_position") & (stats["model"] == "hsmm")]
        return part.set_index("interaction")["mean"]

    frame = _per_reg_setting(runs, hsmm_mse)
    if frame is None:
        return []
    frame = frame.loc[[*_interaction_order([i for i in frame.index if i != "average"]),
                       *(["average"] if "average" in frame.index else [])]]
    frame = frame.rename_axis("interaction").reset_index()
    return [ctx.table(frame, "model_comparison_regularisation", "Regularisation ablation: "
                      "follower position MSE (m²) of the `hsmm` approach, mean over "
                      "repeats, per setting of the covariance regularisation (reg = "
                      f"{_reg_value(runs)}): relative to each dimension's training variance "
                      "(the default), absolute (in m² and (m/frame)²), and the reference "
                      "implementation's schedule (absolute reg at k-bins, reg² per M-step)")]


def _per_reg_setting(runs: list[Run], value_of) -> pd.DataFrame | None:
    """One column ``value_of(runs of a setting)`` per regularisation setting (the default
    first); None when the runs have a single setting (no ablation to show)."""
    groups = by_reg_setting(runs)
    if len(groups) < 2:
        return None
    return pd.DataFrame({reg_label(s): value_of(chosen) for s, chosen in groups.items()})


def _reg_value(runs: list[Run]) -> str:
    values = {_config_value(r, "model", "reg") for r in runs}
    return ", ".join(format_number(float(v)) for v in sorted(values) if v is not None)


# -- classifier accuracy -------------------------------------------------------------------

def classifier_accuracy_table(ctx: Context) -> list[Block]:
    """Table and figure: accuracy (%) vs observed fraction, both classifiers, reference."""
    all_runs = ctx.runs_of("classifier_accuracy")
    if not all_runs:
        return [ctx.missing("classifier_accuracy", "the classifier accuracy")]
    runs, setting = main_runs(all_runs)
    acc = run_table(runs, "accuracy.csv")
    wide = acc.pivot_table(index=["classifier", "fraction"], columns="interaction",
                           values="mean", sort=False) * 100.0
    interactions = _interaction_order([c for c in wide.columns if c != "overall"])
    wide = wide[[*interactions, "overall"]].reset_index()
    wide.columns.name = None
    wide["observed_percent"] = wide["fraction"] * 100.0
    wide["reference_overall"] = [ref.CLASSIFIER_ACCURACY.get(round(float(f), 6))
                                 if c == ref.CLASSIFIER_METHOD else None
                                 for c, f in zip(wide["classifier"], wide["fraction"],
                                                 strict=True)]
    wide = wide[["classifier", "observed_percent", *interactions, "overall",
                 "reference_overall"]]
    n_repeats = int(acc["n_repeats"].max())
    blocks: list[Block] = [ctx.table(wide, "classifier_accuracy", "Correctly "
                                     "classified test demonstrations (%) against the observed "
                                     f"part of the leader's motion, {setting}, mean over "
                                     f"{n_repeats} repeats; `reference_overall`: the "
                                     "reference's overall accuracy (majority vote, Bütepage "
                                     "data resampled to 250 steps)")]
    if {"ci_low", "ci_high", "n_demos"} <= set(acc.columns):
        ci = acc[["classifier", "fraction", "interaction", "mean", "ci_low", "ci_high",
                  "n_demos"]].copy()
        for column in ("mean", "ci_low", "ci_high"):
            ci[column] = ci[column] * 100.0
        ci.insert(1, "observed_percent", ci.pop("fraction") * 100.0)
        ci = ci.rename(columns={"mean": "accuracy"})
        blocks.append(ctx.table(ci, "classifier_accuracy_ci", "Accuracy (%) with its 95 % "
                                "Wilson interval over the distinct test demonstrations "
                                "(`n_demos`; the repeats reuse the same demonstrations, so "
                                "they do not narrow it), per classifier, observed part and "
                                "interaction"))
    fig, axes = _figure_grid(figsize=(6.5, 4.0))
    ax = axes[0, 0]
    overall = acc[acc["interaction"] == "overall"]
    has_ci = {"ci_low", "ci_high"} <= set(acc.columns)
    for method, block in overall.groupby("classifier", sort=False):
        x, y = block["fraction"] * 100, block["mean"] * 100
        ax.plot(x, y, marker="o", label=f"{style.label(method)} (this package)",
                color=style.colour(method))
        if has_ci:
            ax.fill_between(x, block["ci_low"] * 100, block["ci_high"] * 100, alpha=0.2,
                            color=style.colour(method), linewidth=0)
    fractions = sorted(ref.CLASSIFIER_ACCURACY)
    ax.plot(np.array(fractions) * 100, [ref.CLASSIFIER_ACCURACY[f] for f in fractions],
            linestyle="--", marker="s", color=style.colour("reference_study"),
            label="reference study (majority vote)")
    n_classes = len(interactions)
    if n_classes:
        ax.axhline(100.0 / n_classes, color="grey", linewidth=0.6, linestyle=":",
                   label=f"chance ({100.0 / n_classes:.0f} %)")
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel("correctly classified, overall (%)")
    ax.set_ylim(0, 102)
    ax.legend(loc="lower right")
    band = ("bands: 95 % Wilson interval over the test demonstrations" if has_ci
            else "no CI in this run (an older version)")
    blocks.append(ctx.figure(fig, "classifier_accuracy", "Overall classification accuracy "
                             f"against the observed part of the motion ({setting}; {band}) "
                             "beside the reference's"))
    for filename, name, caption in (
            ("classifier_accuracy_per_interaction.png", "classifier_accuracy_per_interaction",
             "Accuracy per interaction against the observed part, with 95 % Wilson bands "
             "over the test demonstrations: which interaction the errors come from"),
            ("confusion.png", "classifier_confusion", "Confusion matrices per classifier and "
             "observed part: rows the true interaction, columns the decision (share of the "
             "row's decisions; counts in the cells; drawn by the run)")):
        copied = ctx.copy_figure(runs[-1], filename, name, caption)
        if copied is not None:
            blocks.append(copied)
    confusion_path = runs[-1].folder / "confusion.csv"
    if confusion_path.is_file():
        confusion = pd.read_csv(confusion_path)
        wide_confusion = confusion.pivot_table(
            index=["classifier", "observed_percent", "true"], columns="predicted",
            values="count", sort=False).reset_index()
        wide_confusion.columns.name = None
        blocks.append(ctx.table(wide_confusion, "classifier_confusion", "Confusion counts "
                                "(decisions over all repeats) per classifier, observed part "
                                "and true interaction (rows) against the decided interaction "
                                "(columns)"))
    blocks.extend(_classifier_ablation(ctx, all_runs))
    return blocks


def _classifier_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: overall accuracy per classifier and observed fraction, per regularisation."""
    def overall_accuracy(chosen: list[Run]) -> pd.Series:
        acc = run_table(chosen, "accuracy.csv")
        overall = acc[acc["interaction"] == "overall"]
        return overall.set_index(["classifier", "fraction"])["mean"] * 100

    frame = _per_reg_setting(runs, overall_accuracy)
    if frame is None:
        return []
    frame = frame.reset_index()
    frame.insert(1, "observed_percent", frame.pop("fraction") * 100.0)
    frame["reference_overall"] = [ref.CLASSIFIER_ACCURACY.get(round(p / 100.0, 6))
                                  if c == ref.CLASSIFIER_METHOD else None
                                  for c, p in zip(frame["classifier"], frame["observed_percent"],
                                                  strict=True)]
    return [ctx.table(frame, "classifier_accuracy_regularisation", "Regularisation "
                      "ablation: overall accuracy (%) per classifier and observed part, mean "
                      "over repeats, per setting of the covariance regularisation (reg = "
                      f"{_reg_value(runs)}; see the model comparison's ablation for the "
                      "settings) beside the reference's")]


# -- noise test ---------------------------------------------------------------------------

def noise_test_figures(ctx: Context) -> list[Block]:
    """Figure and table: HSMM vs HMM with the leader replaced by noise, and the verdict."""
    all_runs = ctx.runs_of("noise_test")
    if not all_runs:
        return [ctx.missing("noise_test", "the HSMM-vs-HMM noise test")]
    runs, setting = main_runs(all_runs)
    alpha, stats = _run_statistics(runs)
    position = stats[stats["metric"] == "mse_position"]
    blocks: list[Block] = [ctx.table(_statistics_table(position, "model"), "noise_test",
                                     f"Noise test, follower position MSE (m²), {setting}: "
                                     "mean and SD over repeats; "
                                     f"{TEST_CAPTION.format(baseline='the HSMM', alpha=alpha)}"),
                       *constant_repeats_note(position)]
    avg = position[position["interaction"] == "average"].set_index("model")
    if {"hsmm", "hmm"} <= set(avg.index):
        hsmm, hmm = float(avg.at["hsmm", "mean"]), float(avg.at["hmm", "mean"])
        p = float(avg.at["hmm", "p"])
        if not np.isfinite(p) or p >= alpha:
            verdict = "not significantly different"
        else:
            verdict = "the HSMM better" if hsmm < hmm else "the HMM better"
        blocks.append(Paragraph(
            f"Measured here (average over interactions): HSMM {format_number(hsmm)} m², "
            f"HMM {format_number(hmm)} m², p = {format_number(p)} (primary test): {verdict}; "
            "the interactions where the HMM is better are listed in the key results. "
            f"Reference: {ref.NOISE_FINDING}."))
    fig, axes = _figure_grid(figsize=(8.0, 4.0))
    plot_noise_test(position, ax=axes[0, 0])
    axes[0, 0].set_ylabel("follower position MSE (m²)")
    blocks.append(ctx.figure(fig, "noise_test", "Leader replaced by Gaussian noise: follower "
                             "position MSE of HSMM and HMM (mean ± SD, min-max, * p < 0.05)"))
    copied = ctx.copy_figure(runs[0], "noise_test.png", "noise_test_example",
                             "Noise test as drawn by the run: the bars and an example "
                             "prediction of both models against the ground truth")
    if copied is not None:
        blocks.append(copied)
    blocks.extend(_noise_test_ablation(ctx, all_runs))
    return blocks


def _noise_test_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: HSMM and HMM position MSE and the t-test's p per regularisation setting."""
    def per_model(chosen: list[Run]) -> pd.Series:
        stats = _run_statistics(chosen)[1]
        part = stats[(stats["metric"] == "mse_position")
                     & (stats["interaction"] == "average")].set_index("model")
        return pd.Series({"hsmm_mean": part.at["hsmm", "mean"],
                          "hmm_mean": part.at["hmm", "mean"], "p": part.at["hmm", "p"],
                          "p_welch": part.at["hmm", "p_welch"] if "p_welch" in part else None})

    frame = _per_reg_setting(runs, per_model)
    if frame is None:
        return []
    frame = frame.T.rename_axis("regularisation").reset_index()
    return [ctx.table(frame, "noise_test_regularisation", "Regularisation ablation of the "
                      "noise test: follower position MSE (m², average over interactions) of "
                      "the HSMM and the HMM, the primary test's p and the Welch p, per "
                      "setting of the "
                      f"covariance regularisation (reg = {_reg_value(runs)})")]


# -- simulation -----------------------------------------------------------------------------

def _main_placement(results: pd.DataFrame, runs: list[Run] | None = None) -> dict:
    """The main condition of a Pepper-trials table: the one the runs marked in their
    ``reach_feasibility.csv`` (``main``: derived from reach or configured), else the natural
    height (offset 0) when recorded, at the most common human distance of the main height
    (0.85 m by default)."""
    for run in reversed(runs or []):
        path = run.folder / "reach_feasibility.csv"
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


def _run_file(runs: list[Run], name: str) -> pd.DataFrame | None:
    """The last run's ``name`` table, None when no run wrote it."""
    paths = [r.folder / name for r in runs if (r.folder / name).is_file()]
    return pd.read_csv(paths[-1]) if paths else None


def _placement_paragraphs(runs: list[Run], where: str) -> list[Block]:
    """How the main condition was chosen (the run's ``placement_derivation.csv``) and the
    definitions of the contact and smoothness metrics."""
    blocks: list[Block] = []
    numbers = _run_file(runs, "placement_derivation.csv")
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
POOLED_REACH_DEMO = "all"


def pooled_reach(runs: list[Run]) -> pd.DataFrame | None:
    """The runs' reach feasibility per placement, contact-phase frames of every contact test
    demonstration pooled (the rows the experiment wrote); None when no run wrote it."""
    reach = _run_file(runs, "reach_feasibility.csv")
    if reach is None or reach.empty:
        return None
    return reach[reach["demo"] == POOLED_REACH_DEMO]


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
    drawn = next((r for r in runs if (r.folder / "placement_reach_feasibility.png").is_file()),
                 None)
    if drawn is not None:
        figure = ctx.copy_figure(drawn, "placement_reach_feasibility.png",
                                 "pepper_placement_reach_feasibility",
                                 "Reach feasibility per placement (outlined: the main "
                                 "condition; drawn by the run)")
        if figure is not None:
            blocks.append(figure)
    return blocks


def _at(table: pd.DataFrame, placement: dict) -> pd.DataFrame:
    mask = np.ones(len(table), dtype=bool)
    for key, value in placement.items():
        if key in table:
            mask &= np.isclose(table[key].astype(float), value)
    return table[mask]


def human_model(run: Run) -> str:
    """The human model of a Pepper-trials run (``sim.human``; runs written before the key
    existed replayed the recording)."""
    return str(_config_value(run, "sim", "human", default="replay"))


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


def _pooled_tests(runs: list[Run]) -> pd.DataFrame:
    tests = pd.concat([run_table([r], "placement_tests.csv") for r in runs], ignore_index=True)
    return tests[tests["scope"] == sim_statistics.POOLED] if "scope" in tests else tests


def _human_ablation(ctx: Context, ablation: dict[str, list[Run]], main: dict,
                    where: str) -> list[Block]:
    """Tables: the placement tests at the main placement under each other human model."""
    blocks: list[Block] = []
    for human, runs in ablation.items():
        pooled = _at(_pooled_tests(runs), main)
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
    results = _concat(runs)
    main = _main_placement(results, runs)
    where = ", ".join(f"{k.replace('_', ' ')} {v:g} m" for k, v in main.items())
    blocks: list[Block] = [Paragraph(
        "Both hands are their palm centres (Pepper's 0.07 m, the human's 0.05 m beyond the "
        "wrist); the contact metrics are computed for the contact interactions only (not the "
        "hand wave); a time to contact or touch is the mean over the trials that reached it, "
        "`contact_reached` and `touch_reached` are the reach rates. Self-collision between "
        f"Pepper's arm and its body is on. Main condition: {where}."),
        *_placement_paragraphs(runs, where)]
    blocks += _reach_table(ctx, runs)
    summaries = pd.concat([run_table([r], "summary.csv") for r in runs], ignore_index=True)
    tests = pd.concat([run_table([r], "placement_tests.csv") for r in runs], ignore_index=True)
    blocks.append(Paragraph(f"Human model of these trials: `{human_model(runs[-1])}`"
                            + (f"; the ablation tables at the end repeat the tests with "
                               f"{', '.join(f'`{h}`' for h in ablation)}" if ablation else "")
                            + "."))
    summary = _at(summaries, main)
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
        blocks.append(ctx.table(_at(pooled, main)[keep].reset_index(drop=True),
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
    clipping = [pd.read_csv(r.folder / "retarget_clipping.csv") for r in runs
                if (r.folder / "retarget_clipping.csv").is_file()]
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
        drawn = (r for r in runs if (r.folder / f"placement_{metric}.png").is_file())
        run = next(drawn, None)
        if run is not None:
            blocks.append(ctx.copy_figure(
                run, f"placement_{metric}.png", f"pepper_placement_{metric}",
                f"{metric} against the human's height offset per controller and human "
                f"distance (mean ± SE over the test demonstrations of {scope}; drawn by the "
                "run)"))
    distance = _hand_distance_figure(ctx, runs, main)
    if distance is not None:
        blocks.append(distance)
    for run in runs:
        for png in sorted(run.folder.glob("*.png")):
            if png.stem.startswith("placement_"):
                continue  # shown above (the reach figure beside its table)
            copied = ctx.copy_figure(run, png.name, f"sim_{png.stem}",
                                     f"Simulation ({run.dataset}): {style.label(png.stem)} "
                                     "(drawn by the run)")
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
    tables = [pd.read_csv(r.folder / "hand_distance.csv") for r in runs
              if (r.folder / "hand_distance.csv").is_file()]
    if not tables:
        return None
    data = pd.concat(tables, ignore_index=True)
    main = main or _main_placement(data)
    data = _at(data, main)
    offset = main.get("height_offset", 0.0)
    interactions = [i for i in _interaction_order(data["interaction"]) if i != "hand_wave"]
    if not interactions:
        return None
    fig, axes = _figure_grid(1, len(interactions), figsize=(4.6 * len(interactions), 3.4),
                             sharey=True)
    for ax, name in zip(axes[0], interactions, strict=True):
        part = data[data["interaction"] == name]
        demo = part["demo"].iloc[0]
        plot_hand_distance(part[part["demo"] == demo], ax=ax, title=f"{demo}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("hand-to-hand distance (m)")
    distance = main.get("human_distance")
    at = f", human at {distance:g} m" if distance is not None else ""
    return ctx.figure(fig, "pepper_hand_distance", "Hand-to-hand distance over time for each "
                      f"controller, first test demonstration per interaction (human height "
                      f"offset {offset:g} m{at}: the main condition)")


# -- user study ----------------------------------------------------------------------------

def _study_csv(run: Run, name: str) -> pd.DataFrame | None:
    path = run.folder / f"{name}.csv"
    return pd.read_csv(path) if path.is_file() else None


def user_study_tables(ctx: Context) -> list[Block]:
    """Tables and figures of the user study, labelled with their data source."""
    runs = ctx.runs_of("study_analysis")
    if not runs:
        return [ctx.missing("study_analysis", "the user-study analysis")]
    run = runs[-1]
    blocks: list[Block] = [Paragraph(f"Data: {study_source(run)}.")]
    descriptives = _study_csv(run, "descriptives")
    pairwise = _study_csv(run, "pairwise")
    alpha = float(_config_value(run, "study", "alpha", default=0.05))
    scale = (int(_config_value(run, "study", "scale_min", default=1)),
             int(_config_value(run, "study", "scale_max", default=7)))
    if descriptives is not None:
        blocks.append(ctx.table(descriptives, "study_descriptives", "User study: rating per "
                                "item and condition (participant means over their trials)"))
        fig, axes = _figure_grid(figsize=(8.0, 4.2))
        plot_study.plot_item_means(descriptives, pairwise, alpha=alpha, scale=scale,
                                   ax=axes[0, 0])
        axes[0, 0].set_ylabel(f"mean rating ± SD ({scale[0]}–{scale[1]} scale)")
        blocks.append(ctx.figure(fig, "study_item_means", "Item means ± SD per condition; "
                                 f"* Holm-corrected paired t-test p < {alpha:g}"))
    for name, caption in (("anova", "Repeated-measures ANOVA per item (pingouin columns)"),
                          ("pairwise", "Paired t-tests per item (Holm-corrected `p_corr`, "
                                       "Cohen's d_z)"),
                          ("nonparametric", "Wilcoxon signed-rank and Friedman tests per item")):
        frame = _study_csv(run, name)
        if frame is not None:
            blocks.append(ctx.table(frame, f"study_{name}", f"User study: {caption}"))
    repeat = _study_csv(run, "would_repeat")
    if repeat is not None:
        repeat = repeat.copy()
        repeat["reference"] = repeat["condition"].map(ref.STUDY_WOULD_REPEAT)
        blocks.append(ctx.table(repeat, "study_would_repeat", "Would you like to have the "
                                "interaction again: answers per condition beside the "
                                "reference's (16 of 28 yes for the HSMM algorithm, slightly "
                                "fewer than for the hard-coded one)"))
        fig, axes = _figure_grid(figsize=(4.5, 4.0))
        plot_study.plot_would_repeat(repeat, ax=axes[0, 0])
        blocks.append(ctx.figure(fig, "study_would_repeat", "Would-repeat answers per "
                                 "condition (yes / all answers)"))
        tests = _study_csv(run, "would_repeat_tests")
        if tests is not None:
            blocks.append(ctx.table(tests, "study_would_repeat_tests", "Would-repeat "
                                    "answers tested per participant (the trials of one person "
                                    "are not independent): R's McNemar test with one trial "
                                    "per participant, the clustered McNemar test (Durkalski "
                                    "et al. 2003) with several; `p_exact`: exact sign test "
                                    "over the participants who said yes more often in one "
                                    "condition (`more_yes_A` / `more_yes_B`)"))
    demographics = _study_csv(run, "demographics")
    if demographics is not None:
        demographics = demographics.copy()
        reference_cells = []
        for row in demographics.itertuples(index=False):
            if row.variable == "age":
                reference_cells.append(f"{ref.STUDY_AGE_MEAN} ± {ref.STUDY_AGE_SD}")
            elif row.variable == "gender" and str(row.level) in ref.STUDY_GENDER:
                reference_cells.append(str(ref.STUDY_GENDER[str(row.level)]))
            else:
                reference_cells.append(None)
        demographics["reference"] = reference_cells
        blocks.append(ctx.table(demographics, "study_demographics", "Pre-questionnaire "
                                "(included participants) beside the reference's (14 "
                                "analysed: age 24.29 ± 2.76, 3 female, 11 male)"))
    exclusions = _study_csv(run, "exclusions")
    if exclusions is not None:
        listed = ", ".join(map(str, exclusions["participant"])) or "none"
        blocks.append(Paragraph(f"Excluded participants: {len(exclusions)} ({listed}); the "
                                f"reference recruited {ref.STUDY_RECRUITED} and analysed "
                                f"{ref.STUDY_PARTICIPANTS}."))
    return blocks


# -- key results and limitations -----------------------------------------------------------

#: The unit of a position MSE per dataset (the follower's positions in metres; YuMi's and
#: Pepper's followers are joint angles); a dataset not listed (``tidy``) has no known unit.
MSE_UNITS = {"synthetic": "m²", "nuisi": "m²", "nuisi_raw": "m²", "buetepage_hh": "m²",
             "buetepage_hr": "rad²"}
#: Observed fractions of the classifier quoted in the key results (the reference's extremes).
KEY_FRACTIONS = (0.1, 0.6)


def mse_unit(runs: list[Run]) -> str:
    """The unit of the runs' follower MSE when their dataset's is known, else ``""``."""
    units = {MSE_UNITS.get(r.dataset, "") for r in runs}
    return units.pop() if len(units) == 1 else ""


def _setting_note(setting: str, runs: list[Run]) -> str:
    return f"{runs[-1].dataset}, {setting}, reg = {_reg_value(runs)}"


#: The Pepper metrics of the key results, and their words.
PEPPER_KEY_METRICS = ("distance_mean", "contact_reached", "sparc", "log_dimensionless_jerk")
PEPPER_METRIC_LABELS = {
    "distance_mean": "Mean palm-to-palm distance (m; lower is better)",
    "contact_reached": "Contact reached inside the human's contact phase (share of demos)",
    "sparc": "SPARC smoothness of Pepper's palm speed (higher is smoother)",
    "log_dimensionless_jerk": "Log dimensionless jerk of Pepper's palm path (higher is "
                              "smoother)",
}


def _placement_text(placement: dict) -> str:
    return ", ".join(f"{k.replace('_', ' ')} {v:+g} m" if k == "height_offset"
                     else f"{k.replace('_', ' ')} {v:g} m" for k, v in placement.items())


def _pepper_key_results(ctx: Context) -> list[tuple[str, list[str]]]:
    """(lead-in, sentences) of the Pepper trials: reach at the main placement, the winners
    there, wins at reachable and unreachable placements, and the human-model ablation."""
    pepper, ablation = pepper_runs(ctx)
    if not pepper:
        return []
    pooled = _pooled_tests(pepper)
    main = _main_placement(_concat(pepper), pepper)
    reach = pooled_reach(pepper)
    sentences = []
    at_main = _at(reach, main) if reach is not None else pd.DataFrame()
    if not at_main.empty:
        sentences.append(f"At the main placement ({_placement_text(main)}) Pepper can reach "
                         f"{100 * float(at_main['reach_feasibility'].iloc[0]):.1f} % of the "
                         "contact-phase frames of the contact test demonstrations.")
    sentences.extend(claims.placement_claims(pooled, main, PEPPER_KEY_METRICS,
                                             PEPPER_METRIC_LABELS))
    if reach is not None:
        sentences.extend(claims.placement_win_claims(
            pooled, reach, ("distance_mean", "contact_reached"), labels=PEPPER_METRIC_LABELS))
    found = [(f"Simulated Pepper trials (`tables/pepper_placement_tests.csv`, "
              f"`tables/pepper_reach_feasibility.csv`; human: `{human_model(pepper[-1])}`; "
              "paired t-tests over the contact interactions' test demonstrations, Holm over "
              "placements):", sentences)]
    for human, runs in ablation.items():
        found.append((f"The same at the main placement with the human `{human}` "
                      f"(`tables/pepper_placement_tests_{human}.csv`):",
                      claims.placement_claims(_pooled_tests(runs), main,
                                              PEPPER_KEY_METRICS[:2], PEPPER_METRIC_LABELS)))
    return found


def key_results(ctx: Context) -> list[Block]:
    """The report's key results: one sentence per finding, built from the statistics tables
    the runs wrote (direction, effect with 95 % CI, test, p), reversals stated beside wins."""
    blocks: list[Block] = [Paragraph(
        "Each sentence below is generated from a table of this report (named in its bullet "
        "list's lead-in); differences are model minus baseline, lower errors are better, and "
        "`better` needs p < alpha of the primary test. The primary test of the repeated "
        "experiments is the corrected resampled t-test (repeats share their training and test "
        "demonstrations; see the model-comparison section).")]

    def section(lead: str, sentences: list[str]) -> None:
        if sentences:
            blocks.append(Paragraph(lead))
            blocks.append(Paragraph("\n".join(f"- {s}" for s in sentences)))

    for experiment, quantity, lead in (
            ("model_comparison", "follower position MSE",
             "Model comparison (`tables/model_comparison_mse_position.csv`), each approach "
             "against `hsmm`"),
            ("noise_test", "follower position MSE with the leader replaced by noise",
             "HSMM vs HMM on noise (`tables/noise_test.csv`)")):
        runs, setting = main_runs(ctx.runs_of(experiment))
        if not runs:
            blocks.append(ctx.missing(experiment, f"the {experiment.replace('_', ' ')}"))
            continue
        stats = run_table(runs, "statistics.csv")
        section(f"{lead}; {_setting_note(setting, runs)}:",
                claims.paired_claims(stats, quantity, mse_unit(runs)))
    runs, setting = main_runs(ctx.runs_of("classifier_accuracy"))
    if runs:
        accuracy = run_table(runs, "accuracy.csv")
        sentences = claims.accuracy_claims(accuracy, KEY_FRACTIONS, ref.CLASSIFIER_ACCURACY,
                                           ref.CLASSIFIER_METHOD.replace("_", " "))
        for other, chosen in list(by_reg_setting(ctx.runs_of("classifier_accuracy")).items())[1:]:
            other_acc = run_table(chosen, "accuracy.csv")
            other_sentences = claims.accuracy_claims(other_acc, KEY_FRACTIONS[-1:])
            sentences.extend(f"Under {reg_label(other)}: {s[0].lower()}{s[1:]}"
                             for s in other_sentences)
        section("Classifier accuracy (`tables/classifier_accuracy.csv`), "
                f"{_setting_note(setting, runs)}; CIs over the test demonstrations:", sentences)
    else:
        blocks.append(ctx.missing("classifier_accuracy", "the classifier accuracy"))
    for lead, sentences in _pepper_key_results(ctx):
        section(lead, sentences)
    selection = ctx.runs_of("hyperparameters")
    if selection:
        scores = _concat(selection)
        if "n_states" in scores.columns:
            section("Model selection (`tables/model_selection.csv`):",
                    claims.selection_edge_claims(scores))
    return blocks


def _span(values: pd.Series, fmt: str = "{:.0f}") -> str:
    low, high = fmt.format(values.min()), fmt.format(values.max())
    return low if low == high else f"{low}-{high}"


def limitations(ctx: Context) -> list[Block]:
    """What the data and the set-up cannot show: dataset size and origin, what was not
    measured, which parts are simulated."""
    items = []
    datasets = sorted({r.dataset for runs in ctx.runs.values() for r in runs
                       if r.experiment != "study_analysis"})
    for name in datasets:
        if name in DATA_SOURCES:
            items.append(f"Data: {DATA_SOURCES[name]}. All results of this report come from "
                         "it; none from the reference's dataset, which is not public in full.")
    runs, _ = main_runs(ctx.runs_of("model_comparison"))
    if runs:
        stats = run_table(runs, "statistics.csv")
        if {"n_train", "n_test"} <= set(stats.columns):
            per = stats[(stats["interaction"] != "average") & stats["n_test"].notna()]
            if not per.empty:
                worth = _span(100.0 / per["n_test"], "{:.0f}")
                items.append(
                    f"Size: each interaction is tested on {_span(per['n_test'])} held-out "
                    "demonstrations and trained on "
                    f"batches of {int(per['n_train'].max())}; one test demonstration is "
                    f"{worth} percentage points of an interaction's accuracy. "
                    "The repeats resample the same demonstrations, so they narrow the "
                    "uncertainty of the training batch, not of the test set; the CIs say how "
                    "much the conclusions rest on few recordings.")
    items.append("Not measured: why this package's accuracy and errors differ from the "
                 "reference's under the reference's own regularisation (its data is not "
                 "public in full, so the difference cannot be separated into data and code).")
    study = ctx.runs_of("study_analysis")
    if study and not _config_value(study[-1], "study", "ratings"):
        items.append(f"User study: {study_source(study[-1])}; its tables show the analysis, "
                     "not a finding about people.")
    if ctx.runs_of("pepper_trials"):
        items.append("Simulation: Pepper is a kinematic model of its right arm in pybullet "
                     "(this package's URDF, position-controlled motors), the human is a "
                     "recorded hand (see the simulation section for the human model and the "
                     "placements); no robot or person took part.")
    return [Paragraph("\n".join(f"- {item}" for item in items))]


def _or_missing(artefact: Callable[[Context], list[Block]]) -> Callable[[Context], list[Block]]:
    """``artefact``, saying which table is missing instead of failing when a run lacks one."""
    @functools.wraps(artefact)
    def wrapped(ctx: Context) -> list[Block]:
        try:
            return artefact(ctx)
        except (MissingTable, claims.MissingColumns) as exc:
            return [Paragraph(f"**Missing:** {exc}.")]

    return wrapped


#: Artefact name -> function; ``analysis/<name>.py`` runs one of them.
ARTEFACTS: dict[str, Callable[[Context], list[Block]]] = {name: _or_missing(fn) for name, fn in {
    "key_results": key_results,
    "limitations": limitations,
    "data_sources": data_table,
    "hyperparameters_table": hyperparameters_table,
    "model_selection": selection_scores,
    "regularisation": regularisation_figures,
    "model_inspection": model_inspection_figures,
    "model_comparison": model_comparison_figures,
    "classifier_accuracy": classifier_accuracy_table,
    "noise_test": noise_test_figures,
    "simulation": simulation_figures,
    "user_study": user_study_tables,
}.items()}


def clean_stale(out_dir: Path, keep: list[str]) -> list[Path]:
    """Remove files in ``figures/`` and ``tables/`` not written by this build."""
    removed = []
    keep_set = set(keep)
    for sub in (FIGURES, TABLES):
        folder = Path(out_dir) / sub
        if not folder.is_dir():
            continue
        for path in folder.iterdir():
            if path.is_file() and path.relative_to(out_dir).as_posix() not in keep_set:
                path.unlink()
                removed.append(path)
    return removed

