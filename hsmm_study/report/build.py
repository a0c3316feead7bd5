"""Assemble the report from collected runs: ``build_report(results_dir, out_dir)``.

It finds every complete run under ``results_dir`` (:mod:`hsmm_study.report.runs`), builds
every section of :mod:`hsmm_study.report.sections` in order (figures as PNG + PDF under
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
from hsmm_study.report.context import Context, clean_stale, folder_label
from hsmm_study.report.document import Block, Code, Heading, Paragraph, Table, to_html, to_markdown
from hsmm_study.report.runs import Run, find_runs
from hsmm_study.report.sections import artefacts
from hsmm_study.report.sections import sections as report_sections
from hsmm_study.report.sections.data import data_source
from hsmm_study.reproduction import DEFAULT_RESULTS_DIR, PLAN_FILE, REPO_ROOT
from hsmm_study.results import atomic_write_text, dependency_versions, git_commit

logger = logging.getLogger(__name__)

TITLE = "hsmm-study: learning social interactions with HSMMs, reproduced"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
MANIFEST = "manifest.json"


def sections(ctx: Context) -> list[tuple[str, list[Block]]]:
    """The report's sections, in order: (title, blocks), from the section modules
    (:mod:`hsmm_study.report.sections`)."""
    return [(section.title, section.blocks(ctx)) for section in report_sections()]


def _run_entry(run: Run, plan_commands: dict[str, str], results_dir: Path) -> dict:
    label = folder_label(run.parent or run.folder, results_dir)
    command = run.command(REPO_ROOT) or plan_commands.get(label)
    manifest = {k: v for k, v in run.manifest.items() if k != "config"}
    return {"experiment": run.experiment, "folder": folder_label(run.folder, results_dir),
            "dataset": run.dataset, "data": data_source(run), "seed": manifest.get("seed"),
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


def _reproducibility(ctx: Context, entries: list[dict], results_label: str,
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
    ctx = Context(runs=runs, out_dir=out_dir, results_dir=results_dir)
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
    removed = clean_stale(out_dir, ctx.written)
    if removed:
        logger.info("removed %d stale file(s) of an earlier build", len(removed))
    logger.info("report written to %s in %.1f s (%d files)", md_path,
                time.perf_counter() - start, len(ctx.written) + 3)
    return md_path


def artefact_main(name: str, argv: Sequence[str] | None = None) -> int:
    """Build one artefact (``analysis/<name>.py``): ``RESULTS_DIR [--out reports]``."""
    known = artefacts()
    if name not in known:
        raise ValueError(f"artefact {name!r} unknown; expected one of {sorted(known)}")
    parser = argparse.ArgumentParser(
        prog=f"analysis/{name}.py",
        description=(known[name].__doc__ or name).strip().splitlines()[0])
    parser.add_argument("results_dir", nargs="?", type=Path, default=DEFAULT_RESULTS_DIR)
    parser.add_argument("--out", type=Path, default=Path("reports"))
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    ctx = Context(runs=find_runs(args.results_dir), out_dir=args.out,
                    results_dir=args.results_dir)
    with matplotlib.rc_context(style.RC_PARAMS):
        blocks = known[name](ctx)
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
