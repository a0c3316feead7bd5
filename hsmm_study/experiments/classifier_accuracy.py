"""Classifier accuracy against the observed part of the leader's motion.

Per repeat, one model per interaction (``model.kind``) is trained on a random batch of
training demonstrations; each test demonstration's leader prefix of ``ceil(f * T)`` frames,
for every fraction ``f`` in ``experiment.fractions``, is classified by every classifier in
``experiment.classifiers`` (``hsmm_study.interaction.classification``). Works on leader-only data
(no follower columns): the models then cover the leader only; with a follower they are
fitted on the joint observation and classify with their leader marginal.

Rows per repeat, classifier, fraction and interaction (and ``overall``): ``n_correct``,
``n_test`` and ``accuracy = n_correct / n_test``. Writes

* ``accuracy.csv`` (:func:`accuracy_table`): mean and SD of the accuracy over repeats and
  its 95 % CI over the test demonstrations: the Wilson interval of the mean accuracy with
  ``n_demos``, the number of *distinct* test demonstrations (every repeat reuses them, so
  the pooled decisions are not independent);
* ``decisions.csv``: one row per repeat, classifier, fraction and test demonstration
  (``truth``, ``demo`` index within its interaction, ``predicted``);
* ``confusion.csv`` (:func:`confusion_table`): decisions pooled over repeats per
  classifier, observed part, true and predicted interaction;
* figures ``classifier_accuracy.png`` (overall, with CI bands),
  ``classifier_accuracy_per_interaction.png`` and ``confusion.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import ClassifierAccuracyConfig
from hsmm_study.data.observations import (
    Observations,
    batch_sequences,
    draw_batch,
    select_interactions,
)
from hsmm_study.experiments import loading, runner
from hsmm_study.experiments import statistics as stats
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.classification import prefix_labels, step_log_likelihoods
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_accuracy_with_ci, plot_confusion_matrix
from hsmm_study.results import atomic_write_csv

#: Mean and SD of the accuracy over repeats, with the CI over test demonstrations.
ACCURACY_TABLE = "accuracy.csv"
#: One row per repeat, classifier, fraction and test demonstration.
DECISIONS_TABLE = "decisions.csv"
#: Decisions pooled over repeats per classifier, fraction, truth and prediction.
CONFUSION_TABLE = "confusion.csv"
ACCURACY_FIGURE = "classifier_accuracy.png"
PER_INTERACTION_FIGURE = "classifier_accuracy_per_interaction.png"
CONFUSION_FIGURE = "confusion.png"


def _plan(repeat: int, rng: np.random.Generator, cfg, obs: Observations):
    """One training batch per interaction and the repeat's tasks, one fit per batch."""
    rng.integers(2**31)  # a model seed, drawn first as always (the batches stay the same);
    # the fits do not use it: they are deterministic given the data
    batch_size = int(cfg.experiment.batch_size)
    batches = {name: tuple(draw_batch(obs, name, batch_size, rng)) for name in obs.interactions}
    return batches, list(batches.items())


def _work(key, cfg, obs: Observations):
    """One task: the model of interaction ``name`` fitted on ``batch``, and its per-step
    leader log-likelihood increments of every test demo, ``{truth: [(T,) per demo]}``."""
    name, batch = key
    params = fit_model(cfg.model, cfg.model.kind, batch_sequences(obs, name, batch),
                       n_states_for(cfg.model, name), 0, feature_variance=obs.feature_variance)
    return {truth: [step_log_likelihoods(params, seq[:, obs.leader_dims], obs.leader_dims)
                    for seq in seqs] for truth, seqs in obs.test.items()}


def _cost(key, cfg, obs: Observations) -> float:
    name, batch = key
    lengths = [len(s) for s in batch_sequences(obs, name, batch)]
    return runner.fit_cost(str(cfg.model.kind), lengths, n_states_for(cfg.model, name))


def _assemble(repeat: int, batches, results, cfg, obs: Observations):
    """The repeat's rows and decisions: each test demo classified by the repeat's models
    (:func:`prefix_labels` on their increments) at every fraction and classifier."""
    exp = cfg.experiment
    names = list(obs.interactions)
    decisions = {"classifier": [], "fraction": [], "truth": [], "demo": [], "predicted": []}
    groups: dict[tuple, list[tuple[str, bool]]] = {}  # (classifier, fraction): (truth, correct)
    for truth, seqs in obs.test.items():
        for demo in range(len(seqs)):
            increments = np.vstack([results[name, batches[name]][truth][demo] for name in names])
            for row in prefix_labels(names, increments, list(exp.fractions),
                                     list(exp.classifiers)):
                for column, value in zip(decisions, (row["classifier"], row["fraction"], truth,
                                                     demo, row["label"]), strict=True):
                    decisions[column].append(value)
                groups.setdefault((row["classifier"], row["fraction"]), []).append(
                    (truth, row["label"] == truth))
    rows = []
    for (classifier, fraction), decided in groups.items():
        for name in [*obs.test, "overall"]:
            correct = [c for truth, c in decided if name in (truth, "overall")]
            n_correct, n_test = sum(correct), len(correct)
            for metric, value in (("n_correct", n_correct), ("n_test", n_test),
                                  ("accuracy", n_correct / n_test)):
                rows.append({"interaction": name, "model_kind": cfg.model.kind, "metric": metric,
                             "value": float(value), "classifier": classifier,
                             "fraction": float(fraction), "repeat": repeat})
    return rows, pd.DataFrame(decisions).assign(repeat=repeat)


#: A repeat as tasks (:func:`runner.run_planned`): every distinct fit once per run.
REPEAT = runner.Planned(_plan, _work, _assemble, _cost)


def _one_repeat(repeat: int, rng: np.random.Generator, cfg, obs: Observations):
    """Rows and decisions of one repeat, computed on its own."""
    return REPEAT.one_repeat(repeat, rng, cfg, obs)


def accuracy_table(results: pd.DataFrame) -> pd.DataFrame:
    """Mean and SD of accuracy over repeats per classifier, fraction and interaction, and
    the 95 % Wilson interval over the ``n_demos`` distinct test demonstrations.

    Every repeat classifies the same test demonstrations, so the mean accuracy is the mean
    over demonstrations of each one's share of correct decisions over repeats, and the
    independent units are the demonstrations, not the decisions (one of 11 test demos is
    worth 9 points, whatever the number of repeats).
    """
    acc = results[results["metric"] == "accuracy"]
    keys = ["classifier", "fraction", "interaction"]
    table = acc.groupby(keys, sort=False)["value"].agg(mean="mean", sd="std",
                                                       n_repeats="count").reset_index()
    n_test = results[results["metric"] == "n_test"].groupby(keys, sort=False)["value"]
    n_demos = n_test.agg(["min", "max"])
    if (n_demos["min"] != n_demos["max"]).any():
        raise ValueError("every repeat must classify the same test demonstrations; n_test "
                         f"varies over repeats: {n_demos[n_demos['min'] != n_demos['max']]}")
    table["n_demos"] = n_demos["min"].reindex(pd.MultiIndex.from_frame(table[keys])
                                              ).to_numpy().astype(int)
    bounds = [stats.wilson_interval(m, n) for m, n in zip(table["mean"], table["n_demos"],
                                                          strict=True)]
    table["ci_low"] = [low for low, _ in bounds]
    table["ci_high"] = [high for _, high in bounds]
    return table


def confusion_table(decisions: pd.DataFrame, interactions) -> pd.DataFrame:
    """Decisions pooled over repeats per classifier, observed part (%), true and predicted
    interaction (every pair of ``interactions``, zeros included): ``count`` and
    ``fraction`` = count / the true interaction's decisions at that classifier and part."""
    interactions = list(interactions)
    unknown = sorted(set(decisions["truth"]).union(decisions["predicted"]) - set(interactions))
    if unknown:
        raise ValueError(f"decisions name interactions {unknown} that are not among "
                         f"{interactions}")
    rows = []
    for (classifier, fraction), block in decisions.groupby(["classifier", "fraction"],
                                                           sort=False):
        counts = pd.crosstab(block["truth"], block["predicted"]).reindex(
            index=interactions, columns=interactions, fill_value=0)
        totals = counts.sum(axis=1)
        for true in interactions:
            for predicted in interactions:
                count = int(counts.at[true, predicted])
                rows.append({"classifier": classifier, "observed_percent": 100 * float(fraction),
                             "true": true, "predicted": predicted, "count": count,
                             "fraction": count / totals[true] if totals[true] else np.nan})
    return pd.DataFrame(rows)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the accuracy experiment; returns per-repeat tidy rows."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    dataset, obs = loading.load_observations(cfg, velocity=True)
    obs = select_interactions(obs, exp.interactions)
    runner.warn_full_batches(obs, int(exp.batch_size), int(cfg.repeats))
    if len(obs.interactions) < 2:
        raise ValueError(f"classification needs at least 2 interactions, found {obs.interactions}")
    per_repeat = runner.run_planned(REPEAT, int(cfg.repeats), int(cfg.seed), int(cfg.n_jobs),
                                    args=(cfg, obs), label="classifier_accuracy")
    results = runner.tidy([row for rows, _ in per_repeat for row in rows], cfg, dataset.name)
    decisions = pd.concat([d for _, d in per_repeat], ignore_index=True)
    table = accuracy_table(results)
    confusion = confusion_table(decisions, obs.interactions)
    atomic_write_csv(table, output_dir / ACCURACY_TABLE)
    atomic_write_csv(decisions.loc[:, ["repeat", "classifier", "fraction", "truth", "demo",
                                       "predicted"]], output_dir / DECISIONS_TABLE)
    atomic_write_csv(confusion, output_dir / CONFUSION_TABLE)
    _figures(table, confusion, obs.interactions, output_dir)
    return results


def _figures(table: pd.DataFrame, confusion: pd.DataFrame, interactions, output_dir: Path):
    # titles at y=1 (no automatic placement: percentages have no offset text to avoid)
    fig, axes = style.new_figure(figsize=(7.0, 4.0))
    plot_accuracy_with_ci(table, "overall", ax=axes[0, 0])
    axes[0, 0].set_title("mean over repeats; band: 95 % CI over test demonstrations",
                         fontsize=style.MIN_FONT_PT, y=1.0)
    style.save_figure(fig, output_dir / ACCURACY_FIGURE)

    panels = [*interactions, "overall"]
    ncols = min(2, len(panels))
    nrows = -(-len(panels) // ncols)
    fig, axes = style.new_figure(nrows, ncols, figsize=(style.MAX_FIGURE_WIDTH, 3.2 * nrows + 0.6),
                                 sharex=True, sharey=True)
    for ax, name in zip(axes.flat, panels, strict=False):
        plot_accuracy_with_ci(table, name, ax=ax, legend=False)
        ax.set_title(style.label(name), y=1.0)
        ax.set_ylabel("correct (%)")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    style.save_figure(fig, output_dir / PER_INTERACTION_FIGURE)

    classifiers = list(dict.fromkeys(confusion["classifier"]))
    percents = list(dict.fromkeys(confusion["observed_percent"]))
    # three panels per row, ticks and labels on the outer panels only: as wide as the text
    # column
    panels = [(c, p) for c in classifiers for p in percents]
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    side = style.MAX_FIGURE_WIDTH / ncols
    fig, axes = style.new_figure(nrows, ncols, figsize=(style.MAX_FIGURE_WIDTH, side * nrows))
    for k, (ax, (classifier, percent)) in enumerate(zip(axes.flat, panels, strict=False)):
        plot_confusion_matrix(confusion, classifier, percent, ax=ax,
                              x_labels=k >= len(panels) - ncols, y_labels=not k % ncols)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    style.save_figure(fig, output_dir / CONFUSION_FIGURE)


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """Overall accuracy (%) per classifier (rows) and observed fraction (columns)."""
    acc = results[(results["metric"] == "accuracy") & (results["interaction"] == "overall")]
    table = acc.pivot_table(index="classifier", columns="fraction", values="value",
                            aggfunc="mean", sort=False) * 100
    return table.reset_index()


def headline(results: pd.DataFrame, unit: str = "") -> list[dict]:
    """Overall accuracy (%) per classifier and observed fraction."""
    acc = results[(results["metric"] == "accuracy") & (results["interaction"] == "overall")]
    return [{"experiment": "classifier_accuracy",
             "quantity": f"{classifier}: accuracy at {fraction:.0%} observed (%)",
             "value": 100 * float(block["value"].mean())}
            for (classifier, fraction), block in acc.groupby(["classifier", "fraction"],
                                                             sort=False)]


EXPERIMENT = Experiment(
    name="classifier_accuracy", schema=ClassifierAccuracyConfig, run=run, summary=summary,
    headline=headline, tables=(ACCURACY_TABLE, DECISIONS_TABLE, CONFUSION_TABLE),
    figures=(ACCURACY_FIGURE, PER_INTERACTION_FIGURE, CONFUSION_FIGURE), repeated=True)
