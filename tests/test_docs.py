"""The shell blocks the docs mark as runnable run as written from the repository root.

A block is runnable when the line before its opening fence is ``<!-- runnable -->``. Each
command (backslash continuations joined) runs in bash with the virtual environment's
``bin`` first on PATH; a ``hsmm-study`` run gets ``hydra.run.dir`` appended, so the test
writes into a temporary folder instead of ``outputs/``.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted([REPO / "README.md", REPO / "data" / "README.md", *(REPO / "docs").glob("*.md")])
MARK = "<!-- runnable -->"
SUBCOMMANDS = {"collect", "report", "study", "reproduce"}


def runnable_commands(path: Path) -> list[str]:
    lines = path.read_text(encoding="utf-8").splitlines()
    commands = []
    for i, line in enumerate(lines):
        if line.strip() != MARK or i + 1 >= len(lines) or not lines[i + 1].startswith("```"):
            continue
        block = []
        for body in lines[i + 2:]:
            if body.startswith("```"):
                break
            block.append(body)
        text = re.sub(r"\\\n\s*", " ", "\n".join(block))
        commands += [c.strip() for c in text.splitlines() if c.strip()
                     and not c.strip().startswith("#")]
    return commands


CASES = [(p.relative_to(REPO).as_posix(), c) for p in DOCS for c in runnable_commands(p)]


def test_the_docs_mark_runnable_blocks():
    assert len(CASES) >= 3, CASES


@pytest.mark.slow
@pytest.mark.parametrize("doc, command", CASES, ids=[f"{d}:{i}" for i, (d, _) in
                                                     enumerate(CASES)])
def test_runnable_doc_command(doc, command, tmp_path):
    words = shlex.split(command, comments=True)
    if words[0] == "hsmm-study" and not (SUBCOMMANDS & set(words[1:2])) and "--cfg" not in words:
        command = f"{command.split(' #')[0]} hydra.run.dir={shlex.quote(str(tmp_path / 'run'))}"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg",
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    out = subprocess.run(["bash", "-c", command], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=600, check=False)
    assert out.returncode == 0, f"{doc}: {command}\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"


def readme_layout() -> list[str]:
    """The paths the README's layout block names (first word of each line)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    block = section.split("```", 2)[1]
    return [line.split()[0] for line in block.splitlines()
            if line.strip() and not line.startswith(" ")]


def test_readme_layout_matches_the_tree():
    listed = readme_layout()
    missing = [p for p in listed if not (REPO / p).exists()]
    assert not missing, f"README's layout names paths that do not exist: {missing}"
    package = REPO / "hsmm_study"
    parts = [f"hsmm_study/{p.name}/" for p in package.iterdir()
             if p.is_dir() and (p / "__init__.py").is_file()]
    parts += [f"hsmm_study/{p.name}" for p in package.glob("*.py") if p.name != "__init__.py"]
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                             check=False).stdout.split()
    folders = {f"{path.split('/')[0]}/" for path in tracked
               if "/" in path and not path.startswith(".")}
    unlisted = sorted(p for p in {*parts, *folders} - {"hsmm_study/"} if p not in listed)
    assert not unlisted, f"README's layout block does not list: {unlisted}"


def test_docs_do_not_send_readers_outside_the_repository():
    offenders = [p.relative_to(REPO).as_posix() for p in DOCS
                 if "shared/DESIGN.md" in p.read_text(encoding="utf-8")]
    assert not offenders, f"these docs point at ../shared/DESIGN.md: {offenders}"
