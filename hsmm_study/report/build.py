"""Assemble the report from collected runs: ``build_report(results_dir, out_dir)``.

It finds every complete run under ``results_dir`` (:mod:`hsmm_study.report.runs`), runs
every artefact of :mod:`hsmm_study.report.artefacts` (figures as PNG + PDF under
``figures/``, tables as CSV + Markdown under ``tables/``), and writes ``report.md``, a
self-contained ``report.html`` (figures embedded as base64) and ``manifest.json`` (every run
that fed the report: folder, experiment, config, seed, versions, commit, command; and the
commands that regenerate the report). Every file is written atomically; figures and tables
of an earlier build that this build did not write are removed. Nothing is refitted.

Command line: ``hsmm-study report [RESULTS_DIR] [--out reports]`` (:func:`main`; also
``python -m hsmm_study.report.build``).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib

from hsmm_study.plotting import style
from hsmm_study.report import artefacts as A
from hsmm_study.report import reference as ref
from hsmm_study.report.document import Block, Code, Heading, Paragraph, Table, to_html, to_markdown
from hsmm_study.report.runs import Run, find_runs
from hsmm_study.reproduction import DEFAULT_RESULTS_DIR, PLAN_FILE, REPO_ROOT
from hsmm_study.results import atomic_write_text, dependency_versions, git_commit

logger = logging.getLogger(__name__)

TITLE = "hsmm-study: learning social interactions with HSMMs, reproduced"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
MANIFEST = "manifest.json"


def _method_text(ctx: A.Context) -> list[Block]:
    datasets = sorted({run.dataset for runs in ctx.runs.values() for run in runs
                       if run.experiment != "study_analysis"})
    used = ", ".join(f"`{d}`" for d in datasets) or "none yet"
    return [
        Paragraph(
            "One HSMM per interaction learns the joint distribution of the leader's (the "
            "human's) right-wrist positions and velocities and the follower's; conditioning "
            "on the leader's observations predicts the follower (Gaussian mixture "
            "regression on the forward variable), and comparing the models on a partial "
            "observation classifies the interaction. Every number below was computed by this "
            "package from the runs listed in the table below and in the reproducibility section; "
            "where a result is missing, its section says so and names the command that "
            "produces it."),
        Paragraph(
            f"What differs from the reference: the reference's main dataset, {ref.DATASET}, "
            "is not public in full (only its segmentation indices are), so no result here "
            "comes from it. The real-data experiments use the NuiSI human-human recordings "
            "(the same four interactions, Nuitrack skeletons at about 29.4 Hz, 33 training / "
            "11 test demonstrations, far fewer than the reference's); runs on the built-in "
            "synthetic interactions check the pipeline and are labelled `synthetic`. The "
            "user-study tables come from the simulated example study unless the study run "
            "was given real questionnaire CSVs; the section names its source. The reference's "
            "numbers are quoted beside ours for orientation. Its reg = 1e-2 was absolute (in "
            "m² and (m/frame)²) and its implementation adds 1e-2 at the k-bins "
            "initialisation and reg² = 1e-4 per EM step; this package's default is reg "
            "relative to each dimension's training variance, so that a model does not "
            "depend on the units of the data. The model-comparison and classifier sections "
            "measure both settings side by side (a regularisation ablation); a difference "
            "to the reference that remains under its own setting has not been measured "
            "further (its data is not public in full). Each repeat trains on a random batch of "
            "`batch_size` training demonstrations per interaction (the reference: 15 of its "
            "24-56 per interaction); NuiSI has only 7-9 per interaction, so a batch of 15 would "
            "take all of them in every repeat and make the repeats identical, which is why the "
            "reproduction draws smaller batches (column `batch_size` below). Datasets of this "
            f"report's model runs: {used}."),
    ]


def sections(ctx: A.Context) -> list[tuple[str, list[Block]]]:
    """The report's sections, in order: (title, blocks)."""
    art = A.ARTEFACTS
    return [
        ("Key results", art["key_results"](ctx)),
        ("Limitations", art["limitations"](ctx)),
        ("Method and data", [*_method_text(ctx), *art["data_sources"](ctx)]),
        ("Hyperparameters", [
            Paragraph("The number of states per interaction and the covariance "
                      "regularisation `reg`, and the model-selection scores over the number of "
                      "states that support (or question) the reference's choice of 4 / 4 / 8 / "
                      "3 states and reg = 1e-2."),
            *art["hyperparameters_table"](ctx), *art["model_selection"](ctx)]),
        ("Regularisation", [
            Paragraph("Predictions against the ground truth for each `reg`, with the "
                      "jaggedness of the prediction (mean absolute second difference of the "
                      "predicted follower positions). The reference compared reg in {1e-2, "
                      "1e-3, 1e-6} (absolute) and used 1e-2; here each reg is applied with "
                      "the run's `reg_scale` (hyperparameter table; by default relative to "
                      "each dimension's training variance)."),
            *art["regularisation"](ctx)]),
        ("Trained models", [Paragraph(f"Reference: {ref.INSPECTION_FINDING}."),
                            *art["model_inspection"](ctx)]),
        ("Model comparison", [
            Paragraph("Approaches: `hsmm` (one HSMM per interaction on positions and "
                      "velocities), `position_only`, `single_model` (one HSMM over all "
                      "interactions), `hmm` (one HMM per interaction) and, beyond the "
                      "reference, `mean_trajectory` (a baseline that ignores the leader). "
                      "Metric: the MSE between predicted and recorded follower trajectory "
                      "pooled over all test steps. "
                      f"Reference finding: {ref.MODEL_COMPARISON_FINDING}."),
            *art["model_comparison"](ctx)]),
        ("Classifier accuracy", [
            Paragraph("Test demonstrations classified from the first part of the leader's "
                      "motion, by the majority-vote classifier (the reference's) and by the "
                      "log-likelihood classifier (this package's addition). The ablation "
                      "table repeats the experiment with the reference's absolute "
                      "regularisation: with it, reg = 1e-2 dwarfs the variance of the velocity "
                      "features (on NuiSI at most 4e-4 (m/frame)² per dimension, against "
                      "0.02-0.07 m² for the positions)."),
            *art["classifier_accuracy"](ctx)]),
        ("HSMM vs HMM on noise", [
            Paragraph("The leader's data is replaced by Gaussian noise in training and "
                      "conditioning, so only timing can predict the follower."),
            *art["noise_test"](ctx)]),
        ("Simulated Pepper trials", [Paragraph(f"Reference: {ref.SIMULATION_FINDING}."),
                                     *art["simulation"](ctx)]),
        ("User study", [
            Paragraph("Within-subject design as in the reference: each participant rates "
                      "seven items after every trial with the HSMM and the hard-coded "
                      "algorithm (two trials each); per participant and condition the mean "
                      "of the trials is analysed."),
            *art["user_study"](ctx)]),
    ]


def _run_entry(run: Run, plan_commands: dict[str, str], results_dir: Path) -> dict:
    label = A.folder_label(run.parent or run.folder, results_dir)
    command = run.command(REPO_ROOT) or plan_commands.get(label)
    manifest = {k: v for k, v in run.manifest.items() if k != "config"}
    return {"experiment": run.experiment, "folder": A.folder_label(run.folder, results_dir),
            "dataset": run.dataset, "data": A.data_source(run), "seed": manifest.get("seed"),
            "git_commit": manifest.get("git_commit"), "git_note": manifest.get("git_note"),
            "wall_time_s": manifest.get("wall_time_s"),
            "finished_utc": manifest.get("finished_utc"), "versions": manifest.get("versions"),
            "results_sha256": manifest.get("results_sha256"),
            "command": command, "config": run.config}


def _plan_commands(results_dir: Path) -> dict[str, str]:
    path = Path(results_dir) / PLAN_FILE
    if not path.is_file():
        return {}
    record = json.loads(path.read_text(encoding="utf-8"))
    return {step["folder"]: step["command"] for step in record.get("steps", [])}


def _display_dir(path: Path) -> str:
    path = Path(path).resolve()
    for base in (REPO_ROOT, Path.cwd()):
        try:
            return path.relative_to(base.resolve()).as_posix()
        except ValueError:
            continue
    return path.name


def _reproducibility(ctx: A.Context, entries: list[dict], results_label: str,
                     out_label: str) -> list[Block]:
    import pandas as pd

    blocks: list[Block] = []
    if entries:
        frame = pd.DataFrame([{k: e[k] for k in ("experiment", "folder", "dataset", "seed",
                                                  "wall_time_s", "finished_utc", "git_note")}
                              | {"git_commit": (e["git_commit"] or "")[:12]} for e in entries])
        blocks.append(ctx.table(frame, "runs", "The runs that fed this report (full configs, "
                                "versions and result checksums: `manifest.json`)"))
        versions = pd.DataFrame(
            [{"package": name, **{e["folder"]: e["versions"].get(name, "")
                                  for e in entries if e.get("versions")}}
             for name in sorted({n for e in entries for n in (e.get("versions") or {})})])
        if not versions.empty:
            distinct = versions.drop(columns="package").nunique(axis=1)
            versions = pd.DataFrame({"package": versions["package"],
                                     "version": versions.drop(columns="package").iloc[:, 0],
                                     "same_in_every_run": distinct <= 1})
            blocks.append(ctx.table(versions, "versions", "Package versions recorded by the "
                                    "runs"))
    commands = [e["command"] for e in entries if e["command"]]
    unrecorded = [e["folder"] for e in entries if not e["command"]]
    text = "\n".join(dict.fromkeys(commands)) or "(no run recorded its command)"
    blocks += [
        Paragraph("Commands of the runs above (from Hydra's recorded overrides or the "
                  "reproduction plan), run from the repository root:"),
        Code(text),
    ]
    if unrecorded:
        blocks.append(Paragraph("Runs without a recorded command (their full config is in "
                                f"`manifest.json`): {', '.join(unrecorded)}."))
    blocks += [
        Paragraph("Regenerate everything (reruns every experiment from scratch with "
                  "progress, then rebuilds this report), or only the report from the "
                  "collected results:"),
        Code(f"make reproduce        # hsmm-study reproduce --fresh "
             f"--results {results_label} --out {out_label}\n"
             f"make report           # hsmm-study report {results_label} "
             f"--out {out_label}"),
    ]
    return blocks


def build_report(results_dir: Path | str, out_dir: Path | str = "reports") -> Path:
    """Build the report from the runs under ``results_dir`` into ``out_dir``; returns the
    path of ``report.md``."""
    results_dir, out_dir = Path(results_dir), Path(out_dir)
    runs = find_runs(results_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ctx = A.Context(runs=runs, out_dir=out_dir, results_dir=results_dir)
    start = time.perf_counter()
    blocks: list[Block] = [Heading(TITLE, 1)]
    results_label, out_label = _display_dir(results_dir), _display_dir(out_dir)
    blocks.append(Paragraph(
        f"Generated by `hsmm-study report {results_label} --out "
        f"{out_label}` from {sum(map(len, runs.values()))} run(s); every table is also a CSV "
        "under `tables/` (full precision) and every figure a PNG and PDF under `figures/`."))
    with matplotlib.rc_context(style.RC_PARAMS):
        for title, section in sections(ctx):
            blocks.append(Heading(title))
            blocks.extend(section)
            logger.info("report section %r: %d block(s)", title, len(section))
        plan_commands = _plan_commands(results_dir)
        entries = [_run_entry(run, plan_commands, results_dir)
                   for runs_ in runs.values() for run in runs_]
        blocks.append(Heading("Reproducibility"))
        blocks.extend(_reproducibility(ctx, entries, results_label, out_label))
    markdown = to_markdown(blocks)
    md_path = atomic_write_text(out_dir / REPORT_MD, markdown)
    atomic_write_text(out_dir / REPORT_HTML, to_html(blocks, out_dir, TITLE))
    commit, note = git_commit(REPO_ROOT)
    manifest = {
        "title": TITLE,
        "built_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "results_dir": results_label,
        "report_commit": commit, "report_git_note": note,
        "report_versions": dependency_versions(),
        "commands": {
            "report": f"hsmm-study report {results_label} --out {out_label}",
            "reproduce": f"hsmm-study reproduce --fresh --results "
                         f"{results_label} --out {out_label}",
            "runs": [e["command"] for e in entries if e["command"]],
        },
        "files": sorted([*ctx.written, REPORT_MD, REPORT_HTML]),
        "tables": [b.csv for b in blocks if isinstance(b, Table)],
        "runs": entries,
    }
    atomic_write_text(out_dir / MANIFEST, json.dumps(manifest, indent=2, default=str) + "\n")
    removed = A.clean_stale(out_dir, ctx.written)
    if removed:
        logger.info("removed %d stale file(s) of an earlier build", len(removed))
    logger.info("report written to %s in %.1f s (%d files)", md_path,
                time.perf_counter() - start, len(ctx.written) + 3)
    return md_path


def artefact_main(name: str, argv: Sequence[str] | None = None) -> int:
    """Build one artefact (``analysis/<name>.py``): ``RESULTS_DIR [--out reports]``."""
    if name not in A.ARTEFACTS:
        raise ValueError(f"artefact {name!r} unknown; expected one of {sorted(A.ARTEFACTS)}")
    parser = argparse.ArgumentParser(
        prog=f"analysis/{name}.py",
        description=(A.ARTEFACTS[name].__doc__ or name).strip().splitlines()[0])
    parser.add_argument("results_dir", nargs="?", type=Path, default=DEFAULT_RESULTS_DIR)
    parser.add_argument("--out", type=Path, default=Path("reports"))
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    ctx = A.Context(runs=find_runs(args.results_dir), out_dir=args.out,
                    results_dir=args.results_dir)
    with matplotlib.rc_context(style.RC_PARAMS):
        blocks = A.ARTEFACTS[name](ctx)
    for block in blocks:
        if isinstance(block, Paragraph) and block.text.startswith("**Missing:**"):
            logger.warning("%s", block.text)
    logger.info("%s wrote %s", name, ", ".join(ctx.written) or "nothing")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``hsmm-study report [RESULTS_DIR] [--out reports]``: rebuild the report, no refitting."""
    parser = argparse.ArgumentParser(
        prog="hsmm-study report",
        description="Rebuild the report (figures, tables, report.md/.html, manifest) from "
                    "collected runs without refitting.")
    parser.add_argument("results_dir", nargs="?", type=Path, default=DEFAULT_RESULTS_DIR,
                        help="folder of collected runs (default %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("reports"),
                        help="report folder (default %(default)s)")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        path = build_report(args.results_dir, args.out)
    except ValueError as exc:
        logger.error("%s", exc)
        return 2
    logger.info("report: %s and %s", path, path.with_name(REPORT_HTML))
    return 0


if __name__ == "__main__":
    sys.exit(main())
