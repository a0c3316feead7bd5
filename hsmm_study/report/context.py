"""What every report section shares: the :class:`Context` (where sections read runs and
write files) and the rules that choose runs (``main_runs``, the reg settings, ``run_table``).
"""

from __future__ import annotations

import functools
import json
import logging
import shlex
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hsmm_study.plotting import style
from hsmm_study.report import claims, paper
from hsmm_study.report.document import (
    Block,
    Figure,
    Paragraph,
    Table,
    format_frame,
    format_number,
    markdown_table,
    split_constant_columns,
)
from hsmm_study.report.runs import Run, shown_path
from hsmm_study.reproduction import DEFAULT_RESULTS_DIR, PLAN_FILE, REPO_ROOT, plan, profiles
from hsmm_study.results import (
    atomic_write_bytes,
    atomic_write_csv,
    atomic_write_text,
    check_current_columns,
)

logger = logging.getLogger(__name__)

FIGURES = "figures"
TABLES = "tables"
SIMULATED_STUDY_DIR = "examples/study/simulated"


@dataclass
class Context:
    """Where the artefacts read (``runs``) and write (``out_dir``), and what they wrote."""

    runs: dict[str, list[Run]]
    out_dir: Path
    results_dir: Path = DEFAULT_RESULTS_DIR
    #: Every file written, relative to ``out_dir``.
    written: list[str] = field(default_factory=list)

    @functools.cached_property
    def commands(self) -> ReportCommands:
        """The commands that rebuild this report, as typed from the repository root."""
        return ReportCommands.of(self.results_dir, self.out_dir)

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
        """Write ``frame`` as ``tables/name.csv`` (full precision, every column) and
        ``.md`` (formatted; columns with one value in every row named in the caption)."""
        csv = atomic_write_csv(frame, self.out_dir / TABLES / f"{name}.csv")
        shown, constants = split_constant_columns(frame, format_frame(frame))
        block = Table(caption, shown, self._record(csv), constants)
        md = atomic_write_text(self.out_dir / TABLES / f"{name}.md",
                               f"{block.full_caption}\n\n{markdown_table(shown)}\n")
        self._record(md)
        return block

    def required_runs(self, experiment: str, what: str) -> list[Run]:
        """The runs of ``experiment``; :class:`MissingRuns` (shown as :meth:`missing`'s
        paragraph by :func:`or_missing`) when there are none."""
        runs = self.runs_of(experiment)
        if not runs:
            raise MissingRuns(self.missing(experiment, what))
        return runs

    def main_runs(self, experiment: str, what: str) -> tuple[list[Run], list[Run], str]:
        """Every run of ``experiment`` (:meth:`required_runs`), the main ones among them
        (:func:`main_runs`) and the label of their regularisation setting."""
        runs = self.required_runs(experiment, what)
        return (runs, *main_runs(runs))

    def paired_table(self, stats: pd.DataFrame, name: str, caption: str, against: str,
                     alpha: float) -> list[Block]:
        """Table ``name`` of a paired statistics table per ``approach``, its caption followed
        by :data:`TEST_CAPTION` (differences to ``against``), and
        :func:`constant_repeats_note`."""
        return [self.table(statistics_table(stats, "approach"), name,
                           f"{caption}; {TEST_CAPTION.format(against=against, alpha=alpha)}"),
                *constant_repeats_note(stats)]

    def reg_ablation(self, runs: list[Run], value_of, shape, name: str,
                     caption: str) -> list[Block]:
        """The regularisation-ablation table ``name`` of a section: :func:`per_reg_setting`
        of ``value_of``, reshaped by ``shape``; ``{reg}`` in ``caption`` is
        :func:`reg_value`. Empty when the runs have a single setting."""
        frame = per_reg_setting(runs, value_of)
        if frame is None:
            return []
        return [self.table(shape(frame), name, caption.format(reg=reg_value(runs)))]

    def missing(self, experiment: str, what: str) -> Paragraph:
        """The paragraph that names missing results, the commands (from the repository
        root) that produce them into this report's results folder with the reproduction's
        profile, and the command that rebuilds this report."""
        commands = self.commands
        steps = commands.steps(experiment) or [f"hsmm-study experiment={experiment}"]
        listed = "; ".join(f"`{c}`" for c in steps)
        return Paragraph(f"**Missing:** {what}: no complete `{experiment}` run under the "
                         f"results folder. Produce it with {listed}, then rebuild the "
                         f"report with `{commands.report}` (from the repository root).")


@dataclass(frozen=True)
class ReportCommands:
    """The commands that rebuild a report, run from the repository root: its results and
    report folders as typed from there (:func:`~hsmm_study.report.runs.shown_path`), and
    the profile, repeats and extra overrides of the reproduction that filled the results
    folder (its ``reproduce.json``; the full profile when there is none)."""

    results: str
    out: str
    profile: str = "full"
    repeats: int | None = None
    extra: tuple[str, ...] = ()

    @classmethod
    def of(cls, results_dir: Path, out_dir: Path) -> ReportCommands:
        record = reproduction_record(results_dir)
        profile = str(record.get("profile") or "full")
        if profile not in profiles():
            logger.warning("%s names profile %r, which the plan no longer has; the report's "
                           "commands use 'full'", Path(results_dir) / PLAN_FILE, profile)
            profile = "full"
        repeats = record.get("repeats")
        return cls(shown_path(results_dir, REPO_ROOT), shown_path(out_dir, REPO_ROOT),
                   profile, None if repeats is None else int(repeats),
                   tuple(str(o) for o in record.get("extra_overrides") or ()))

    @property
    def report(self) -> str:
        """``hsmm-study report RESULTS --out OUT``."""
        return _shell("hsmm-study", "report", self.results, "--out", self.out)

    @property
    def reproduce(self) -> str:
        """The ``hsmm-study reproduce --fresh`` command that reruns the same plan."""
        options = [] if self.profile == "full" else ["--profile", self.profile]
        if self.repeats is not None:
            options += ["--repeats", str(self.repeats)]
        return _shell("hsmm-study", "reproduce", "--fresh", *options, "--results",
                      self.results, "--out", self.out, *self.extra)

    def make(self, target: str) -> str | None:
        """``make report`` / ``make reproduce`` with the variables that give the same
        command; None when make cannot (a profile, repeats or overrides other than the
        Makefile's)."""
        if target == "reproduce" and (self.profile != "full" or self.repeats is not None
                                      or self.extra):
            return None
        variables = [f"RESULTS={shlex.quote(self.results)}"] if self.results != (
            DEFAULT_RESULTS_DIR.as_posix()) else []
        variables += [f"OUT={shlex.quote(self.out)}"] if self.out != "reports" else []
        return " ".join(["make", target, *variables])

    def steps(self, experiment: str) -> list[str]:
        """The commands of the reproduction's steps that produce ``experiment``'s runs."""
        return [step.command(Path(self.results))
                for step in plan(self.profile, self.extra, self.repeats)
                if step.experiment == experiment]


def _shell(*parts: str) -> str:
    return " ".join(shlex.quote(p) for p in parts)


def reproduction_record(results_dir: Path) -> dict:
    """The ``reproduce.json`` record of ``results_dir`` ({} when it has none)."""
    path = Path(results_dir) / PLAN_FILE
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from None


def figure_grid(nrows=1, ncols=1, figsize=(7.0, 4.0), **kwargs):
    return style.new_figure(nrows, ncols, figsize=figsize, **kwargs)


def concat_results(runs: list[Run]) -> pd.DataFrame:
    return pd.concat([r.results for r in runs], ignore_index=True, sort=False)


def config_value(run: Run, *keys, default=None):
    node = run.config
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return default
        node = node[key]
    return node


class MissingRuns(LookupError):
    """An artefact's experiment has no complete run; ``paragraph`` says so."""

    def __init__(self, paragraph: Paragraph) -> None:
        super().__init__(paragraph.text)
        self.paragraph = paragraph


class MissingTable(LookupError):
    """A run lacks a table its experiment writes (a run of an older version)."""


def run_table(runs: list[Run], filename: str) -> pd.DataFrame:
    """The table ``filename`` that the runs' experiment wrote beside its results (its
    statistics: the report recomputes none). Of several runs with one setting the last
    found is shown (logged); ``MissingTable`` when it has no such file or one with a column of
    an older version (:data:`hsmm_study.results.RENAMED_COLUMNS`)."""
    if len(runs) > 1:
        logger.warning("%d runs of %s with one setting; the report shows the last found, %s",
                       len(runs), runs[-1].experiment, runs[-1].folder)
    path = runs[-1].folder / filename
    if not path.is_file():
        command = runs[-1].command(REPO_ROOT)
        how = f": `{command}` from the repository root" if command else ""
        raise MissingTable(f"{shown_path(path, REPO_ROOT)} is missing (rerun "
                           f"{runs[-1].experiment} with this version to write it{how})")
    table = pd.read_csv(path)
    try:
        check_current_columns(table.columns, shown_path(path, REPO_ROOT))
    except ValueError as exc:
        raise MissingTable(str(exc)) from None
    return table


#: Rows that summarise the interactions: listed after them.
SUMMARY_ROWS = ("average", "overall")


def interaction_order(values) -> list[str]:
    """The distinct ``values``: the paper's interactions in its order, then any others as
    found, then the summary rows (:data:`SUMMARY_ROWS`)."""
    known = list(paper.STATES)
    found = list(dict.fromkeys(values))
    others = [n for n in found if n not in known and n not in SUMMARY_ROWS]
    return ([n for n in known if n in found] + others
            + [n for n in SUMMARY_ROWS if n in found])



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
    model = config_value(run, "model", default={}) or {}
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


def folder_label(folder: Path, results_dir: Path) -> str:
    """``folder`` relative to ``results_dir`` (its name when outside)."""
    try:
        return Path(folder).resolve().relative_to(Path(results_dir).resolve()).as_posix()
    except ValueError:
        return Path(folder).name



#: Caption of a paired statistics table (experiments/statistics.py writes the columns).
TEST_CAPTION = (
    "`mean_diff`: mean over repeats of the paired difference to {against} (same training "
    "batch), with its 95 % CI (`ci_low`, `ci_high`) and `relative_diff` = mean_diff / "
    "the mean of {against}; `t`, `df`, `p`: the corrected resampled t-test (Nadeau & Bengio 2003: "
    "the repeats share their demonstrations, so the variance is inflated by 1/J + "
    "n_test/n_train), significant when p < {alpha:g}, `better` the better approach then, "
    "`verdict` the difference relative to {against} and whether it is significantly better "
    "or worse; "
    "`t_welch`, `p_welch`: the paper's protocol (Welch over repeats as if independent; "
    "it grows with the number of repeats and is shown for comparison only)")


def statistics_table(stats: pd.DataFrame, group: str) -> pd.DataFrame:
    columns = ["interaction", group, "n", "mean", "sd", "mean_diff", "ci_low", "ci_high",
               "relative_diff", "better", "verdict", "t", "df", "p", "significant", "t_welch",
               "p_welch"]
    return stats[[c for c in columns if c in stats.columns]].reset_index(drop=True)


def constant_repeats_note(stats: pd.DataFrame) -> list[Block]:
    """A warning when no value varied over the repeats (t-tests between constants)."""
    if stats.empty or int(stats["n"].max()) < 2 or not (stats["sd"].fillna(0.0) == 0.0).all():
        return []
    return [Paragraph("**Note:** no value varied over the repeats (SD 0 for every approach "
                      "and interaction), e.g. because every repeat trained on all training "
                      "demonstrations when there are fewer than the batch size; t-tests "
                      "between constants carry no information, so ignore the verdicts and "
                      "p-values of this table.")]


def run_statistics(runs: list[Run], filename: str) -> tuple[float, pd.DataFrame]:
    """The runs' significance level and the statistics table ``filename`` their experiment
    wrote."""
    alpha = float(config_value(runs[-1], "experiment", "alpha", default=0.05))
    return alpha, run_table(runs, filename)


def per_reg_setting(runs: list[Run], value_of) -> pd.DataFrame | None:
    """One column ``value_of(runs of a setting)`` per regularisation setting (the default
    first); None when the runs have a single setting (no ablation to show)."""
    groups = by_reg_setting(runs)
    if len(groups) < 2:
        return None
    return pd.DataFrame({reg_label(s): value_of(chosen) for s, chosen in groups.items()})


def reg_value(runs: list[Run]) -> str:
    values = {config_value(r, "model", "reg") for r in runs}
    return ", ".join(format_number(float(v)) for v in sorted(values) if v is not None)


def run_file(runs: list[Run], name: str) -> pd.DataFrame | None:
    """The last run's ``name`` table, None when no run wrote it."""
    paths = [r.folder / name for r in runs if (r.folder / name).is_file()]
    return pd.read_csv(paths[-1]) if paths else None


def or_missing(artefact: Callable[[Context], list[Block]]) -> Callable[[Context], list[Block]]:
    """``artefact``, saying which table is missing instead of failing when a run lacks one."""
    @functools.wraps(artefact)
    def wrapped(ctx: Context) -> list[Block]:
        try:
            return artefact(ctx)
        except MissingRuns as exc:
            return [exc.paragraph]
        except (MissingTable, claims.MissingColumns) as exc:
            return [Paragraph(f"**Missing:** {exc}.")]

    return wrapped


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
