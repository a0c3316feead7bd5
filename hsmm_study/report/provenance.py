"""The report's reproducibility part: what pins each run that fed it (commit, uncommitted
changes, input files, Python, platform, wall time) and the commands, run from the
repository root, that rebuild its runs and the report itself."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hsmm_study.report.context import Context, folder_label, reproduction_record
from hsmm_study.report.document import Block, Code, Paragraph, format_number
from hsmm_study.report.runs import Run, shown_path
from hsmm_study.report.sections.data import data_source
from hsmm_study.reproduction import REPO_ROOT
from hsmm_study.results import DIRTY_NOTE, git_state

#: The ``git_note`` of a manifest written from a checkout with uncommitted changes.


def run_dirty(manifest: dict) -> bool:
    """Whether a run's checkout had uncommitted changes (``git_dirty``, or for manifests
    written before that key its ``git_note``)."""
    return bool(manifest.get("git_dirty", manifest.get("git_note") == DIRTY_NOTE))


def _input_path(path: str) -> str:
    return shown_path(path, REPO_ROOT) if Path(path).is_absolute() else Path(path).as_posix()


def run_entry(run: Run, plan_commands: dict[str, str], results_dir: Path) -> dict:
    """The manifest entry of one run: where it is, what pins it, the command that reruns it."""
    label = folder_label(run.parent or run.folder, results_dir)
    manifest = run.manifest
    inputs = manifest.get("inputs")
    return {"experiment": run.experiment, "folder": folder_label(run.folder, results_dir),
            "dataset": run.dataset, "data": data_source(run), "seed": manifest.get("seed"),
            "git_commit": manifest.get("git_commit"), "git_note": manifest.get("git_note"),
            "git_dirty": run_dirty(manifest),
            "wall_time_s": manifest.get("wall_time_s"),
            "finished_utc": manifest.get("finished_utc"),
            "python": manifest.get("python"), "platform": manifest.get("platform"),
            "versions": manifest.get("versions"),
            "inputs": None if inputs is None else [
                {**item, "path": _input_path(str(item.get("path")))} for item in inputs],
            "results_sha256": manifest.get("results_sha256"),
            "command": run.command(REPO_ROOT) or plan_commands.get(label),
            "config": run.config}


def plan_commands(results_dir: Path) -> dict[str, str]:
    """Step folder -> command, from the results folder's reproduction record."""
    return {step["folder"]: step["command"]
            for step in reproduction_record(results_dir).get("steps", [])}


def checkout_state(root: Path, exclude: Path | None = None) -> dict:
    """``{"commit", "note", "dirty"}`` of the checkout holding ``root``: changes to tracked
    files under ``exclude`` (the report's own folder, which building rewrites) do not
    count. ``dirty`` is None outside a checkout (:func:`hsmm_study.results.git_state`)."""
    commit, note, dirty = git_state(root, exclude)
    return {"commit": commit, "note": note, "dirty": dirty}


def dirty_warning(entries: list[dict]) -> Paragraph | None:
    """The warning naming the runs made with uncommitted changes (None when none was)."""
    dirty = [e["folder"] for e in entries if e["git_dirty"]]
    if not dirty:
        return None
    which = (f"all {len(entries)} runs were" if len(dirty) == len(entries) else
             f"{len(dirty)} of {len(entries)} runs ({', '.join(f'`{d}`' for d in dirty)}) were")
    return Paragraph(f"**Uncommitted changes:** {which} made from a checkout with uncommitted "
                     "changes, so their recorded commit does not pin the code that made them.",
                     alert=True)


def _duration(seconds: float) -> str:
    minutes = seconds / 60
    if minutes < 1:
        return f"{format_number(seconds)} s"
    return f"{format_number(seconds)} s ({int(minutes // 60)} h {int(minutes % 60)} min)"


def _runs_table(ctx: Context, entries: list[dict]) -> list[Block]:
    frame = pd.DataFrame([{
        "experiment": e["experiment"], "folder": e["folder"], "dataset": e["dataset"],
        "seed": e["seed"], "wall_time_s": e["wall_time_s"], "finished_utc": e["finished_utc"],
        "git_commit": (e["git_commit"] or "")[:12], "uncommitted_changes": e["git_dirty"]}
        for e in entries])
    blocks: list[Block] = [ctx.table(frame, "runs", "The runs that fed this report (full "
                                     "configs, versions and result checksums: "
                                     "`manifest.json`)")]
    times = [float(e["wall_time_s"]) for e in entries if e["wall_time_s"] is not None]
    if times:
        blocks.append(Paragraph(f"Wall time of the {len(times)} run(s): {_duration(sum(times))}"
                                f" in total, {format_number(max(times))} s the longest."))
    return blocks


def _environment_table(ctx: Context, entries: list[dict]) -> list[Block]:
    rows = {"python": [e["python"] for e in entries],
            "platform": [e["platform"] for e in entries]}
    names = sorted({n for e in entries for n in (e.get("versions") or {})})
    rows |= {name: [(e.get("versions") or {}).get(name) for e in entries] for name in names}
    records = []
    for name, values in rows.items():
        known = list(dict.fromkeys(str(v) for v in values if v is not None))
        if known:
            records.append({"component": name, "version": ", ".join(known),
                            "same_in_every_run": len(known) == 1 and None not in values})
    if not records:
        return []
    return [ctx.table(pd.DataFrame(records), "versions", "Python, platform and package "
                      "versions recorded by the runs (a cell lists several when they differ)")]


def _inputs_table(ctx: Context, entries: list[dict]) -> list[Block]:
    counts: dict[tuple, int] = {}
    for entry in entries:
        for item in entry["inputs"] or []:
            key = (item["path"], item.get("size"), item.get("sha256"))
            counts[key] = counts.get(key, 0) + 1
    blocks: list[Block] = []
    if counts:
        frame = pd.DataFrame([{"file": path, "size_bytes": size, "sha256": sha, "runs": n}
                              for (path, size, sha), n in sorted(counts.items(),
                                                                 key=lambda kv: str(kv[0]))])
        blocks.append(ctx.table(frame, "inputs", "Input files the runs read, with the size and "
                                "SHA-256 each run recorded (`runs`: how many; – : the file "
                                "was absent)"))
        paths = frame["file"].tolist()
        differing = sorted({p for p in paths if paths.count(p) > 1})
        if differing:
            blocks.append(Paragraph("**Inputs differ between runs:** "
                                    f"{', '.join(f'`{p}`' for p in differing)} had "
                                    "different contents in different runs.", alert=True))
    unpinned = [e["folder"] for e in entries if e["inputs"] is None]
    if unpinned:
        blocks.append(Paragraph(f"{len(unpinned)} run(s) recorded no input fingerprints "
                                f"(written before they were recorded): {', '.join(unpinned)}."))
    return blocks


def reproducibility(ctx: Context, entries: list[dict], report_state: dict) -> list[Block]:
    """The blocks of the reproducibility section."""
    blocks: list[Block] = []
    warning = dirty_warning(entries)
    if warning is not None:
        blocks.append(warning)
    if report_state["dirty"]:
        blocks.append(Paragraph("**Uncommitted changes:** this report was built from a "
                                "checkout with uncommitted changes (outside its own folder) "
                                f"at commit `{report_state['commit'][:12]}`.", alert=True))
    if entries:
        blocks += _runs_table(ctx, entries) + _inputs_table(ctx, entries)
        blocks += _environment_table(ctx, entries)
    commands = [e["command"] for e in entries if e["command"]]
    unrecorded = [e["folder"] for e in entries if not e["command"]]
    blocks += [Paragraph("Commands of the runs above (from Hydra's recorded overrides or the "
                         "reproduction plan), run from the repository root:"),
               Code("\n".join(dict.fromkeys(commands)) or "(no run recorded its command)")]
    if unrecorded:
        blocks.append(Paragraph("Runs without a recorded command (their full config is in "
                                f"`manifest.json`): {', '.join(unrecorded)}."))
    rebuild = ctx.commands
    make = {target: rebuild.make(target) for target in ("reproduce", "report")}
    lines = [rebuild.reproduce + (f"    # or: {make['reproduce']}" if make["reproduce"] else ""),
             rebuild.report + f"    # or: {make['report']}"]
    blocks += [Paragraph("Regenerate everything (reruns every experiment from scratch with "
                         "progress, then rebuilds this report), or only the report from the "
                         "collected results, from the repository root:"),
               Code("\n".join(lines))]
    return blocks
