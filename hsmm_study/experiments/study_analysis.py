"""User-study analysis experiment: questionnaire CSVs -> validated -> tables and figures.

``hsmm-study experiment=study_analysis study.ratings=PATH [study.repeat=PATH]
[study.participants=PATH] study.scale_min=1 study.scale_max=5`` validates the files, runs
every analysis of ``hsmm_study.study.statistics`` and writes the tables and figures of
``hsmm_study.study.pipeline`` into the output folder. Relative paths are relative to the
working directory; ``repeat``/``participants`` set to ``auto`` mean ``repeat.csv`` /
``participants.csv`` beside the ratings file when present (null: none). The default is the
shipped simulated example study (``examples/study/simulated``, run from the repository root).

The returned tidy table has ``run_id, seed, dataset="user_study", interaction="all",
item, metric, value`` plus ``analysis`` (``descriptives``, ``rm_anova``,
``pairwise_ttest``, ``wilcoxon``, ``friedman``, ``mixed_anova``, ``would_repeat``,
``mcnemar``), ``condition`` and ``contrast`` (``A-B``); would-repeat rows have
``item="would_repeat"``; two rows ``item="participants"``, ``analysis="participants"``
give ``n_included`` and ``n_excluded``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from hsmm_study.experiments import runner
from hsmm_study.experiments.registry import Experiment
from hsmm_study.results import RESULT_COLUMNS
from hsmm_study.study.config import StudyConfig
from hsmm_study.study.pipeline import FIGURES, TABLES, StudyResults, analyse, companion_file
from hsmm_study.study.validation import load_study

logger = logging.getLogger(__name__)

_TIDY = [*RESULT_COLUMNS, "item", "analysis", "condition", "contrast"]


def is_simulated(ratings: Path) -> bool:
    """True when ``ratings`` sits beside the README that ``simulate.write_study`` writes."""
    readme = Path(ratings).parent / "README.md"
    return readme.is_file() and readme.read_text().startswith("# SIMULATED")


def resolve_inputs(study_cfg) -> tuple[Path, Path | None, Path | None]:
    """The ratings, repeat and participants paths of a ``study`` config node."""
    ratings = Path(study_cfg.ratings)
    return (ratings, companion_file(study_cfg.repeat, ratings, "repeat.csv"),
            companion_file(study_cfg.participants, ratings, "participants.csv"))


def input_files(cfg) -> list[Path]:
    """The questionnaire files this run reads (fingerprinted in its manifest)."""
    return [p for p in resolve_inputs(cfg.study) if p is not None]


def _run_id(cfg) -> str:

    if "experiment" not in cfg:
        cfg = OmegaConf.merge({"experiment": {"name": "study_analysis"}}, cfg)
    return runner.run_id(cfg)


def _melt(table: pd.DataFrame, analysis: str, metrics: list[str], item: pd.Series | str,
          condition: pd.Series | str = "", contrast: pd.Series | str = "") -> pd.DataFrame:
    frame = pd.DataFrame({"item": item, "analysis": analysis, "condition": condition,
                          "contrast": contrast}, index=table.index)
    frame = pd.concat([frame, table[metrics].astype(float)], axis=1)
    long = frame.melt(id_vars=["item", "analysis", "condition", "contrast"], value_vars=metrics,
                      var_name="metric", value_name="value")
    return long[np.isfinite(long["value"])]


def tidy_results(results: StudyResults, run_id: str, seed: int) -> pd.DataFrame:
    """The study tables in the long ``run_id, seed, dataset, interaction, metric, value``
    form (plus ``item, analysis, condition, contrast``)."""
    parts = [
        _melt(results.descriptives, "descriptives", ["n", "mean", "SD", "median", "IQR"],
              results.descriptives["item"], condition=results.descriptives["condition"]),
        _melt(results.anova, "rm_anova",
              ["n", "ddof1", "ddof2", "F", "p_unc", "np2", "ng2", "eps", "p_GG_corr", "W_spher",
               "p_spher"], results.anova["item"]),
    ]
    pw = results.pairwise
    parts.append(_melt(pw, "pairwise_ttest", ["n", "mean_diff", "T", "dof", "p_unc", "p_corr",
                                              "cohen_dz", "CI95_low", "CI95_high"],
                       pw["item"], contrast=pw["A"] + "-" + pw["B"]))
    nonpar = results.nonparametric
    wil = nonpar[nonpar["test"] == "wilcoxon"]
    parts.append(_melt(wil, "wilcoxon", ["n", "W_val", "p_unc", "p_corr", "RBC"],
                       wil["item"], contrast=wil["A"] + "-" + wil["B"]))
    fri = nonpar[nonpar["test"] == "friedman"]
    parts.append(_melt(fri, "friedman", ["n", "Q", "ddof1", "p_unc", "W"],
                       fri["item"]))
    if results.mixed_anova is not None:
        mixed = results.mixed_anova
        metrics = [c for c in ("SS", "DF1", "DF2", "F", "p_unc", "np2", "eps", "p_GG_corr")
                   if c in mixed]
        parts.append(_melt(mixed, "mixed_anova", metrics, mixed["item"],
                           contrast=mixed["Source"]))
    if results.would_repeat is not None:
        counts = results.would_repeat
        parts.append(_melt(counts, "would_repeat", ["n", "n_yes", "n_no", "proportion_yes"],
                           "would_repeat", condition=counts["condition"]))
        tests = results.would_repeat_tests
        parts.append(_melt(tests, "mcnemar", ["n_participants", "n_pairs", "yes_A_no_B",
                                              "no_A_yes_B", "more_yes_A", "more_yes_B", "chi2",
                                              "p_approx", "p_exact"], "would_repeat",
                           contrast=tests["A"] + "-" + tests["B"]))
    n_included = int(results.descriptives["n"].max())
    parts.append(pd.DataFrame({"item": "participants", "analysis": "participants",
                               "condition": "", "contrast": "",
                               "metric": ["n_included", "n_excluded"],
                               "value": [float(n_included), float(len(results.exclusions))]}))
    table = pd.concat(parts, ignore_index=True)
    table.insert(0, "interaction", "all")
    table.insert(0, "dataset", "user_study")
    table.insert(0, "seed", int(seed))
    table.insert(0, "run_id", run_id)
    return table[_TIDY]


def run(cfg, output_dir: Path) -> pd.DataFrame:
    """Validate the configured CSVs, write every table and figure into ``output_dir`` and
    return the tidy results. ``cfg`` is the full config (with a ``study`` node) or the
    ``study`` node itself."""
    study_cfg = cfg.study if "study" in cfg and cfg.study is not None else cfg
    ratings, repeat, participants = resolve_inputs(study_cfg)
    if is_simulated(ratings):
        logger.warning("%s is a SIMULATED study (see the README beside it): no person took "
                       "part", ratings)
    # ``study_cfg["items"]``: attribute access would find DictConfig.items.
    conditions, items, trials = (study_cfg["conditions"], study_cfg["items"],
                                 study_cfg["trials"])
    study = load_study(
        ratings, repeat, participants, scale_min=int(study_cfg.scale_min),
        scale_max=int(study_cfg.scale_max),
        conditions=None if conditions is None else [str(c) for c in conditions],
        items=None if items is None else [str(i) for i in items],
        trials=None if trials is None else [int(t) for t in trials])
    scales = {str(k): [str(i) for i in v] for k, v in (study_cfg.scales or {}).items()}
    results = analyse(study, output_dir, scales=scales, mixed_between=study_cfg.mixed_between,
                      anova_ss_type=int(study_cfg.anova_ss_type),
                      alpha=float(study_cfg.alpha), likert=bool(study_cfg.likert))
    return tidy_results(results, _run_id(cfg), int(cfg.get("seed", 0) or 0))


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """The ANOVA table (one row per item) from the tidy results, for the CLI to print."""
    anova = results[results["analysis"] == "rm_anova"]
    table = anova.pivot_table(index="item", columns="metric", values="value", sort=False)
    columns = [c for c in ("n", "ddof1", "ddof2", "F", "p_unc", "np2", "ng2", "eps",
                           "p_GG_corr") if c in table]
    return table[columns].rename_axis(columns=None).reset_index()


EXPERIMENT = Experiment(
    name="study_analysis", schema=StudyConfig, group="study", run=run, summary=summary,
    input_files=input_files, tables=TABLES, figures=FIGURES)
