"""``hsmm-study --help`` (one screen, built from ``conf/``) and the one-line errors of bad
overrides. In this process where a subprocess adds nothing; the installed console script
runs once."""

from __future__ import annotations

import ast
import dataclasses
import gc
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hydra.errors import MissingConfigException

from hsmm_study import cli
from hsmm_study.config import CONF_DIR, ModelConfig
from hsmm_study.config_rules import describe_validation_error
from tests.cli_runs import composition_error, run_cli
from tests.sources import syntax_tree

PACKAGE = Path(cli.__file__).resolve().parent
#: The option groups the help lists besides the experiments (conf/config.yaml's defaults).
GROUPS = ("dataset", "model", "sim", "study", "hydra/launcher")


def _names(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def _section(lines: list[str], header: str) -> list[str]:
    """The lines after the one starting with ``header``, up to the next empty one."""
    start = next(i for i, line in enumerate(lines) if line.startswith(header)) + 1
    return lines[start:lines.index("", start)]


def _help(monkeypatch, capsys, flag="--help") -> str:
    monkeypatch.setattr(sys, "argv", ["hsmm-study", flag])
    assert cli.main() == 0
    return capsys.readouterr().out


def test_cli_finds_the_config_folder_of_the_schemas():
    assert cli.CONF_DIR == CONF_DIR


def test_help_is_one_screen_with_commands_experiments_groups_and_the_full_config(
        monkeypatch, capsys):
    text = _help(monkeypatch, capsys)
    lines = text.splitlines()
    assert len(lines) <= 40
    assert _help(monkeypatch, capsys, "-h") == text
    commands = _section(lines, "commands:")
    assert sorted(line.split()[0] for line in commands) == sorted(
        ["collect", "report", "study", "reproduce"])
    words = set(re.findall(r"[\w/]+", text))
    for name in _names("experiment"):
        assert name in words, name
    groups = _section(lines, "config groups")
    for group in GROUPS:
        (line,) = [line for line in groups if line.startswith(f"  {group} ")]
        for name in _names(group):
            assert re.search(rf"\b{name}\b", line), (group, name)
    assert "schema" not in text
    assert "hsmm-study [OVERRIDES] --cfg job" in text and "--hydra-help" in text
    # no config dump (Hydra's --help printed every key as ``key: value``)
    assert not [f.name for f in dataclasses.fields(ModelConfig) if f"{f.name}:" in text]


def test_help_reads_the_conf_folder_and_hides_schemas(monkeypatch, capsys, tmp_path):
    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "experiment" / "toy_experiment.yaml").write_text("# @package _global_\n")
    (conf / "dataset" / "toy_dataset.yaml").write_text("name: toy\n")
    (conf / "dataset" / "toy_schema.yaml").write_text("name: toy\n")
    (conf / "schema" / "experiment").mkdir(parents=True)
    (conf / "schema" / "experiment" / "toy_experiment.yaml").write_text("name: toy\n")
    monkeypatch.setattr(cli, "CONF_DIR", conf)
    text = _help(monkeypatch, capsys)
    assert "toy_experiment" in text and "toy_dataset" in text
    assert "schema" not in text


def test_main_freezes_the_start_up_objects(monkeypatch, capsys):
    """The console script moves what start-up made out of the cyclic collector's full
    passes (``gc.freeze``; this session's conftest froze its own objects already)."""
    gc.unfreeze()
    try:
        assert gc.get_freeze_count() == 0
        _help(monkeypatch, capsys)
        assert gc.get_freeze_count() > 0
    finally:
        gc.freeze()


def test_help_imports_no_numpy_pandas_or_experiments():
    code = ("import sys; from hsmm_study.cli import main; main(['--help']); "
            "print([m for m in ('numpy', 'pandas', 'hsmm_study.experiments', 'hsmm_study.config')"
            " if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.splitlines()[-1] == "[]"


@pytest.mark.parametrize("args, pattern", [
    (["model.regg=1"], r"config key model\.regg is not in the config \(did you mean "
                       r"model\.reg\?\); valid keys under model: "),
    (["model.kind=hssm"],
     r"config key model\.kind must be one of \['hsmm', 'hmm'\], found 'hssm'$"),
    (["model.n_states=many"],
     r"config key model\.n_states must be an integer or null, found 'many'$"),
    (["model.censor_final_segment=maybe"],
     r"config key model\.censor_final_segment must be true or false, found 'maybe'$"),
    (["repeat=5"], r"config key repeat is not in the config \(did you mean repeats\?\); "
                   r"valid keys at the top level: .*\bn_jobs\b"),
    (["experiment=pepper_trials", "sim.controllers=[hsmm,magic]"],
     r"config key sim\.controllers\[1\] must be one of \['hard_coded', 'hsmm', 'hsmm_ik'\], "
     r"found 'magic'$"),
    (["experiment=pepper_trials", "sim.controlrate=10"],
     r"config key sim\.controlrate is not in the config.*valid keys under sim: .*"
     r"\bcontrol_rate_hz\b"),
    (["experiment=pepper_trials", "sim.contact_states={rocket: [1]}"],
     r"config key sim\.contact_states keys must be one of \['hand_wave', 'handshake', .*\], "
     r"found 'rocket'$"),
    (["hydra/launcher=jobib"], r"config group hydra/launcher has no option 'jobib' "
                               r"\(did you mean joblib\?\)"),
])
def test_a_bad_override_is_one_error_line(args, pattern):
    """The line for each kind of bad override, from one composition; the console script's
    path from such an error to this line and exit code 2 runs in the next tests."""
    (line,) = composition_error(*args)
    assert line.startswith("error: ") and re.search(pattern, line), line


def test_an_unknown_key_lists_every_key_of_its_schema(monkeypatch, capsys):
    code, (line,) = run_cli(monkeypatch, capsys, "model.regg=1")
    assert code == 2
    assert line == composition_error("model.regg=1")[0]
    listed = line.split("valid keys under model: ")[1].split(", ")
    assert listed == sorted(f.name for f in dataclasses.fields(ModelConfig))


@pytest.mark.parametrize("group, option, close", [
    ("experiment", "nonexistent", None), ("dataset", "nusi", "nuisi"),
    ("model", "hsm", "hsmm")])
def test_a_misspelt_group_option_names_the_nearest_and_the_real_options(
        group, option, close, monkeypatch, capsys):
    code, err = run_cli(monkeypatch, capsys, f"{group}={option}")
    assert code == 2
    (line,) = err
    assert line.startswith(f"error: config group {group} has no option {option!r}")
    if close:
        assert re.search(rf"did you mean [^;]*\b{close}\b", line), line
    options = line.split("; options: ")[1].split(", ")
    assert set(_names(group)) <= set(options)
    assert not [o for o in options if "schema" in o]


def test_the_users_hydra_full_error_keeps_hydras_exception(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["hsmm-study", "dataset=nusi"])
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    try:
        with pytest.raises(MissingConfigException, match="dataset/nusi"):
            cli.main()
    finally:
        from hydra.core.global_hydra import GlobalHydra

        GlobalHydra.instance().clear()
    assert os.environ["HYDRA_FULL_ERROR"] == "1"


def test_one_line_errors_leave_the_environment_as_it_was(monkeypatch, capsys):
    run_cli(monkeypatch, capsys, "dataset=nusi")
    assert "HYDRA_FULL_ERROR" not in os.environ
    assert cli._one_line_errors is False


def test_debug_points_to_hydra_full_error(monkeypatch, capsys):
    code, err = run_cli(monkeypatch, capsys, "--debug", "model.tol=-1")
    assert code == 2 and len(err) == 2
    assert err[0] == "error: --debug is not an option"
    assert err[1].startswith("hint: HYDRA_FULL_ERROR=1 hsmm-study")


def test_main_with_its_own_argv_runs_only_subcommands(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(sys, "argv", ["hsmm-study"])
    with pytest.raises(ValueError, match=r"reads the overrides from sys\.argv"):
        cli.main(["model.reg=1e-3"])
    assert cli.main(["collect", str(tmp_path / "absent")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert cli.main(["--help"]) == 0


def test_an_error_without_its_facts_is_still_one_line():
    from omegaconf.errors import ValidationError

    assert describe_validation_error(ValidationError("bad\nsecond line")) == "config: bad"
    assert cli.error_lines(ValueError("first\n  second"))[0] == "error: first; second"


def _assignments_to_sys_argv(tree: ast.Module) -> list[int]:
    def is_argv(node) -> bool:
        return (isinstance(node, ast.Attribute) and node.attr == "argv"
                and isinstance(node.value, ast.Name) and node.value.id == "sys")

    found = []
    for node in ast.walk(tree):
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AugAssign | ast.AnnAssign) else [])
        found += [node.lineno for t in targets if is_argv(t)]
        if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setattr"
                and node.args and getattr(node.args[0], "id", None) == "sys"):
            found.append(node.lineno)
    return found


def test_the_package_uses_public_hydra_and_never_rewrites_sys_argv():
    # the check bites
    assert _assignments_to_sys_argv(ast.parse("import sys\nsys.argv = ['x']\n")) == [2]
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        if "hydra._internal" in source or re.search(r"sys\.argv\s*=(?!=)", source):
            bad.append(str(path))
        bad += [f"{path}:{line}" for line in _assignments_to_sys_argv(syntax_tree(path))]
    assert not bad


_SWEEP = ["-m", "experiment=model_inspection", "dataset=synthetic,tidy",
          "dataset.n_demos_per_interaction=3"]


def _swept_bad_key_refused(code: int, err: list[str], sweep: Path) -> None:
    """Exit code 2, one line naming the key the tidy choice lacks, no job's folder."""
    from hsmm_study.data import TidyDatasetConfig

    assert code == 2, err
    (line,) = err
    assert line.startswith("error: config key dataset.n_demos_per_interaction is not in the "
                           "config; valid keys under dataset: ")
    assert line.endswith(", ".join(sorted(f.name for f in dataclasses.fields(TidyDatasetConfig))))
    assert not list(sweep.glob("*/.hydra"))


def test_a_swept_bad_key_is_one_line_before_any_job(tmp_path, monkeypatch, capsys):
    """Hydra composes every job of a sweep before launching one, so a key that one choice
    lacks is one line and no job runs (the console script's path, in this process)."""
    monkeypatch.chdir(tmp_path)
    sweep = tmp_path / "sweep"
    code, err = run_cli(monkeypatch, capsys, *_SWEEP, f"hydra.sweep.dir={sweep}")
    _swept_bad_key_refused(code, err, sweep)


def test_the_installed_script_runs_and_prints_the_one_screen_help():
    """The installed ``hsmm-study`` (its entry point; the help's content: the tests above)."""
    script = Path(sys.executable).with_name("hsmm-study")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    shown = subprocess.run([str(script), "--help"], env=env, capture_output=True, text=True,
                           timeout=60, check=True)
    assert len(shown.stdout.splitlines()) <= 40 and "collect" in shown.stdout


@pytest.mark.slow
def test_the_console_script_reports_a_swept_bad_key_before_any_job(tmp_path):
    """The installed ``hsmm-study`` in a child process: the sweep test above, from a shell."""
    script = Path(sys.executable).with_name("hsmm-study")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    sweep = tmp_path / "sweep"
    out = subprocess.run([str(script), *_SWEEP, f"hydra.sweep.dir={sweep}"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=300, check=False)
    _swept_bad_key_refused(out.returncode, out.stderr.splitlines(), sweep)
