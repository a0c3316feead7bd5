"""The whole user-study analysis: validated study in, tables and figures out.

``analyse(study, output_dir)`` writes (each file atomically: a temporary file in the same
folder, then a rename)

* ``descriptives.csv``, ``anova.csv`` (one row per item), ``pairwise.csv``,
  ``nonparametric.csv``: see ``hsmm_study.study.statistics``;
* ``would_repeat.csv`` (counts) and ``would_repeat_tests.csv`` (per-participant McNemar)
  when answers exist;
* ``demographics.csv`` when ``participants.csv`` was given, ``exclusions.csv`` always;
* ``mixed_anova.csv`` when ``mixed_between`` is set, ``cronbach_alpha.csv`` when scales are;
* ``item_means.png``, ``would_repeat.png`` and (``likert=True``) ``likert.png``.

``analyse_files`` does the same from CSV paths; ``python -m hsmm_study.study.pipeline
RATINGS --out DIR [--repeat PATH] [--participants PATH] [--scale-min 1 --scale-max 5]`` is
its short command line (it prints the ANOVA table).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hsmm_study.plotting import study as plot_study
from hsmm_study.plotting.style import MAX_FIGURE_WIDTH, new_figure, save_figure
from hsmm_study.results import ProblemList, atomic_write_csv, log_to_file
from hsmm_study.study import statistics as stats
from hsmm_study.study.config import AUTO
from hsmm_study.study.schema import StudyData
from hsmm_study.study.validation import load_study

logger = logging.getLogger(__name__)
#: The log of ``hsmm-study study`` in its output folder.
LOG_FILE = "study.log"


#: The tables :func:`analyse` writes, each from the :class:`StudyResults` field of its
#: stem (a table that was not computed is not written).
DESCRIPTIVES_TABLE = "descriptives.csv"
ANOVA_TABLE = "anova.csv"
PAIRWISE_TABLE = "pairwise.csv"
NONPARAMETRIC_TABLE = "nonparametric.csv"
WOULD_REPEAT_TABLE = "would_repeat.csv"
WOULD_REPEAT_TESTS_TABLE = "would_repeat_tests.csv"
DEMOGRAPHICS_TABLE = "demographics.csv"
EXCLUSIONS_TABLE = "exclusions.csv"
MIXED_ANOVA_TABLE = "mixed_anova.csv"
CRONBACH_TABLE = "cronbach_alpha.csv"
TABLES = (DESCRIPTIVES_TABLE, ANOVA_TABLE, PAIRWISE_TABLE, NONPARAMETRIC_TABLE,
          WOULD_REPEAT_TABLE, WOULD_REPEAT_TESTS_TABLE, DEMOGRAPHICS_TABLE, EXCLUSIONS_TABLE,
          MIXED_ANOVA_TABLE, CRONBACH_TABLE)
#: The figures :func:`write_figures` draws (the would-repeat one only with its answers,
#: the Likert one unless switched off).
ITEM_MEANS_FIGURE = "item_means.png"
WOULD_REPEAT_FIGURE = "would_repeat.png"
LIKERT_FIGURE = "likert.png"
FIGURES = (ITEM_MEANS_FIGURE, WOULD_REPEAT_FIGURE, LIKERT_FIGURE)


@dataclass
class StudyResults:
    """Every table of one analysis (None where the input or the option was absent)."""

    descriptives: pd.DataFrame
    anova: pd.DataFrame
    pairwise: pd.DataFrame
    nonparametric: pd.DataFrame
    exclusions: pd.DataFrame
    would_repeat: pd.DataFrame | None = None
    would_repeat_tests: pd.DataFrame | None = None
    demographics: pd.DataFrame | None = None
    mixed_anova: pd.DataFrame | None = None
    cronbach_alpha: pd.DataFrame | None = None
    files: list[Path] = field(default_factory=list)

    def tables(self) -> dict[str, pd.DataFrame]:
        """File name (:data:`TABLES`) -> table, for the tables that were computed."""
        computed = {name: getattr(self, Path(name).stem) for name in TABLES}
        return {name: table for name, table in computed.items() if table is not None}


def compute(study: StudyData, *, scales: Mapping[str, Sequence[str]] | None = None,
            mixed_between: str | None = None, anova_ss_type: int = 2) -> StudyResults:
    """Run every analysis on a validated study (nothing is written).

    ``mixed_between`` names a per-participant column of the ratings (``interaction``) or of
    ``participants.csv`` (e.g. ``gender``); ``anova_ss_type`` (2 or 3) the mixed ANOVA's
    sums of squares.
    """
    means = stats.participant_means(study.ratings)
    conditions = list(study.conditions)
    results = StudyResults(
        descriptives=stats.descriptives(means, conditions),
        anova=stats.rm_anova(means, conditions),
        pairwise=stats.pairwise_ttests(means, conditions),
        nonparametric=stats.nonparametric(means, conditions),
        exclusions=pd.DataFrame({"participant": list(study.excluded),
                                 "reason": "included=no in participants.csv"},
                                columns=["participant", "reason"]),
    )
    if study.repeat is not None:
        results.would_repeat = stats.would_repeat_counts(study.repeat, conditions)
        results.would_repeat_tests = stats.would_repeat_tests(study.repeat, conditions)
    if study.participants is not None:
        results.demographics = stats.demographics(study.participants)
    if mixed_between:
        if mixed_between not in means and study.participants is not None \
                and mixed_between in study.participants:
            groups = study.participants[["participant", mixed_between]]
            means = means.merge(groups, on="participant", how="left", validate="many_to_one")
        results.mixed_anova = stats.mixed_anova(means, mixed_between, conditions,
                                                ss_type=anova_ss_type)
    if scales:
        results.cronbach_alpha = stats.cronbach_alphas(means, scales, conditions)
    return results


def write_figures(study: StudyData, results: StudyResults, output_dir: Path, *,
                  alpha: float = 0.05, likert: bool = True) -> list[Path]:
    """Render the study figures into ``output_dir``; returns the written paths."""

    written = []
    n_items = len(study.items)
    fig, axes = new_figure(figsize=(min(max(6.0, 1.2 * n_items), MAX_FIGURE_WIDTH), 4.5))
    plot_study.plot_item_means(results.descriptives, results.pairwise,
                               conditions=study.conditions, alpha=alpha,
                               scale=(study.scale_min, study.scale_max), ax=axes[0, 0])
    written += save_figure(fig, output_dir / Path(ITEM_MEANS_FIGURE).stem, formats=("png",))
    if results.would_repeat is not None:
        fig, axes = new_figure(figsize=(4.0, 4.0))
        plot_study.plot_would_repeat(results.would_repeat, ax=axes[0, 0])
        written += save_figure(fig, output_dir / Path(WOULD_REPEAT_FIGURE).stem, formats=("png",))
    if likert:
        fig, axes = new_figure(figsize=(7.0, 0.35 * n_items * len(study.conditions) + 1.5))
        plot_study.plot_likert_stacked(study.ratings, study.scale_min, study.scale_max,
                                       conditions=study.conditions, ax=axes[0, 0])
        written += save_figure(fig, output_dir / Path(LIKERT_FIGURE).stem, formats=("png",))
    return written


def analyse(study: StudyData, output_dir: str | Path, *,
            scales: Mapping[str, Sequence[str]] | None = None,
            mixed_between: str | None = None, anova_ss_type: int = 2, alpha: float = 0.05,
            likert: bool = True) -> StudyResults:
    """Compute every analysis and write the tables and figures into ``output_dir``."""
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    if study.excluded:
        logger.info("%d participant(s) excluded: %s", len(study.excluded), list(study.excluded))
    results = compute(study, scales=scales, mixed_between=mixed_between,
                      anova_ss_type=anova_ss_type)
    for name, table in results.tables().items():
        results.files.append(atomic_write_csv(table, output_dir / name))
    if study.repeat is None:
        logger.info("no would-repeat answers: %s not written", WOULD_REPEAT_TABLE)
    if study.participants is None:
        logger.info("no participants.csv: %s not written", DEMOGRAPHICS_TABLE)
    results.files.extend(write_figures(study, results, output_dir, alpha=alpha, likert=likert))
    logger.info("repeated-measures ANOVA per item (n=%d participants):\n%s",
                len(study.participant_ids), results.anova.to_string(index=False))
    return results


def analyse_files(ratings: str | Path, output_dir: str | Path, *,
                  repeat: str | Path | None = None, participants: str | Path | None = None,
                  scale_min: int = 1, scale_max: int = 7,
                  conditions: Sequence[str] | None = None, items: Sequence[str] | None = None,
                  trials: Sequence[int] | None = None,
                  scales: Mapping[str, Sequence[str]] | None = None,
                  mixed_between: str | None = None, anova_ss_type: int = 2,
                  alpha: float = 0.05, likert: bool = True) -> StudyResults:
    """``load_study`` then ``analyse``: the analysis without Hydra."""
    study = load_study(ratings, repeat, participants, scale_min=scale_min, scale_max=scale_max,
                       conditions=conditions, items=items, trials=trials)
    return analyse(study, output_dir, scales=scales, mixed_between=mixed_between,
                   anova_ss_type=anova_ss_type, alpha=alpha, likert=likert)


def _parse_scales(pairs: Sequence[str]) -> dict[str, list[str]]:
    scales = {}
    for pair in pairs:
        name, sep, items = pair.partition("=")
        if not sep or not name or not items:
            raise ValueError(f"--scale expects NAME=ITEM,ITEM,...; found {pair!r}")
        scales[name] = [i for i in items.split(",") if i]
    return scales


def companion_file(value: str | None, ratings: Path, name: str) -> Path | None:
    """The companion file ``name`` (e.g. ``repeat.csv``) for ``value``: a path, None, or
    ``"auto"`` (the file of that name beside ``ratings`` when present, else None; logged)."""
    if value is None:
        return None
    if value == AUTO:
        if not ratings.is_file():
            return None  # load_study reports the missing ratings file
        candidate = ratings.parent / name
        if candidate.is_file():
            logger.info("%s=auto: using %s", Path(name).stem, candidate)
            return candidate
        logger.info("%s=auto: no %s beside %s, analysing without it", Path(name).stem,
                    name, ratings)
        return None
    return Path(value)


def main(argv: Sequence[str] | None = None) -> int:
    """The short command line: ``python -m hsmm_study.study.pipeline RATINGS --out DIR``."""
    import argparse
    import sys

    # The same parser serves ``hsmm-study study``: its usage line names the command typed.
    via_cli = Path(sys.argv[0]).name == "hsmm-study" if sys.argv else False
    parser = argparse.ArgumentParser(
        prog="hsmm-study study" if via_cli else "python -m hsmm_study.study.pipeline",
        description="Validate questionnaire CSVs and write the user-study tables and figures.")
    parser.add_argument("ratings", help="ratings.csv (long format, see docs/study.md)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--repeat", default=AUTO,
                        help="repeat.csv (would-repeat answers); default: repeat.csv beside "
                             "RATINGS when present; 'none' for none")
    parser.add_argument("--participants", default=AUTO,
                        help="participants.csv (inclusion, demographics); default: "
                             "participants.csv beside RATINGS when present; 'none' for none")
    parser.add_argument("--scale-min", type=int, default=1)
    parser.add_argument("--scale-max", type=int, default=7)
    parser.add_argument("--mixed-between", help="per-participant column for a mixed ANOVA")
    parser.add_argument("--anova-ss-type", type=int, choices=(2, 3), default=2,
                        help="sums of squares of the mixed ANOVA (default 2)")
    parser.add_argument("--scale", nargs="*", default=[], metavar="NAME=ITEM,ITEM",
                        help="item groups for Cronbach's alpha")
    parser.add_argument("--no-likert", action="store_true", help="skip likert.png")
    parser.add_argument("--verbose", action="store_true",
                        help=f"log on stderr too (always in OUT/{LOG_FILE})")
    args = parser.parse_args(argv)
    ratings, out = Path(args.ratings), Path(args.out)
    try:
        log_to_file(out / LOG_FILE, args.verbose)
        companions = {
            key: companion_file(None if value == "none" else value, ratings, f"{key}.csv")
            for key, value in (("repeat", args.repeat), ("participants", args.participants))
        }
        results = analyse_files(ratings, out, **companions, scale_min=args.scale_min,
                                scale_max=args.scale_max, scales=_parse_scales(args.scale),
                                mixed_between=args.mixed_between,
                                anova_ss_type=args.anova_ss_type, likert=not args.no_likert)
    except ProblemList as problems:  # the full list in a file, one line here
        try:
            problems.write(out)
        except OSError as error:
            logger.warning("the list of problems could not be written: %s", error)
        sys.stderr.write(f"error: {problems.one_line()}\n")
        return 2
    except ValueError as error:
        sys.stderr.write("error: " + "; ".join(str(error).split("\n")) + "\n")
        return 2
    except OSError as error:
        sys.stderr.write(f"error: cannot write {error.filename or out}: "
                         f"{error.strerror or error}\n")
        return 2
    sys.stdout.write(results.anova.to_string(index=False) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
