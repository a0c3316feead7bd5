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
