"""Tidy results, manifest, completion marker and collect."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from hsmm_study import results as R


def _table(n=3, **extra):
    data = {
        "run_id": ["r"] * n,
        "seed": [7] * n,
        "dataset": ["synthetic"] * n,
        "interaction": ["handshake"] * n,
        "metric": ["mse_position"] * n,
        "value": np.arange(n, dtype=float),
    }
    data.update(extra)
    return pd.DataFrame(data)


def test_write_results_puts_standard_columns_first(tmp_path):
    table = _table(repeat=[0, 1, 2])
    table = table[["repeat", *R.RESULT_COLUMNS]]
    R.write_results(table, tmp_path)
    back = pd.read_csv(tmp_path / R.RESULTS_FILE)
    assert list(back.columns) == [*R.RESULT_COLUMNS, "repeat"]
    np.testing.assert_allclose(back["value"], [0.0, 1.0, 2.0])


def test_write_results_rejects_missing_columns_and_text_values(tmp_path):
    with pytest.raises(ValueError, match="lacks columns \\['metric'\\]"):
        R.write_results(_table().drop(columns="metric"), tmp_path)
    with pytest.raises(ValueError, match="must be numeric"):
        R.write_results(_table().assign(value="x"), tmp_path)
    with pytest.raises(TypeError, match="DataFrame"):
        R.write_results({"value": [1]}, tmp_path)
    assert not (tmp_path / R.RESULTS_FILE).exists()


def test_atomic_write_leaves_no_temporary_file_and_keeps_old_on_failure(tmp_path):
    path = tmp_path / "a.txt"
    R.atomic_write_text(path, "old")

    with pytest.raises(TypeError):
        R.atomic_write_bytes(path, object())  # not bytes: the write fails midway
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_manifest_records_config_versions_commit_and_marks_complete(tmp_path):
    R.write_results(_table(), tmp_path)
    assert not R.is_complete(tmp_path)  # results without a manifest: interrupted
    R.write_manifest(tmp_path, {"seed": 7, "repeats": 2}, seed=7, wall_time=1.5)
    manifest = json.loads((tmp_path / R.MANIFEST_FILE).read_text())
    assert manifest["seed"] == 7 and manifest["wall_time_s"] == 1.5
    assert manifest["config"] == {"seed": 7, "repeats": 2}
    assert manifest["versions"]["numpy"] == np.__version__
    assert manifest["git_commit"] == "unknown" or len(manifest["git_commit"]) == 40
    assert manifest["git_note"]
    assert R.is_complete(tmp_path)
    # A results file changed after the manifest no longer counts as complete.
    (tmp_path / R.RESULTS_FILE).write_text("run_id\n")
    assert not R.is_complete(tmp_path)


def test_git_commit_outside_a_checkout_is_unknown_with_reason(tmp_path):
    commit, note = R.git_commit(tmp_path)
    assert commit == "unknown"
    assert "not inside a git checkout" in note


def test_write_manifest_needs_results_first(tmp_path):
    with pytest.raises(ValueError, match="write_results first"):
        R.write_manifest(tmp_path, {}, seed=0, wall_time=0.0)


def _job(root, name, overrides, values, complete=True):
    job = root / name
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    R.write_results(_table(len(values)).assign(value=values), job)
    if complete:
        R.write_manifest(job, {}, seed=0, wall_time=0.1)
    return job


def test_collect_merges_complete_jobs_with_their_overrides(tmp_path, caplog):
    _job(tmp_path, "model.reg=0.01", ["model.reg=0.01", "seed=1"], [1.0, 2.0])
    _job(tmp_path, "model.reg=0.001", ["model.reg=0.001", "seed=1"], [3.0])
    _job(tmp_path, "model.reg=1e-06", ["model.reg=1e-06", "seed=1"], [9.0], complete=False)
    table = R.collect(tmp_path)
    assert len(table) == 3
    by_reg = table.groupby("model.reg")["value"].sum().to_dict()
    assert by_reg == {"0.001": 3.0, "0.01": 3.0}
    assert set(table["job"]) == {"model.reg=0.01", "model.reg=0.001"}
    # 'seed' is a results column already: the override goes to 'override.seed'
    assert set(table["override.seed"]) == {"1"}
    assert "skipped 1 incomplete" in caplog.text


def test_collect_without_complete_jobs_fails(tmp_path):
    with pytest.raises(ValueError, match="no complete job"):
        R.collect(tmp_path)
    with pytest.raises(ValueError, match="is not a folder"):
        R.collect(tmp_path / "absent")


def test_tables_with_a_renamed_column_are_refused_with_its_new_name(tmp_path):
    with pytest.raises(ValueError, match="'model' is now 'approach'"):
        R.write_results(_table(model=["hsmm"] * 3), tmp_path)
    # an old run's folder: complete, its results.csv written before the rename
    job = _job(tmp_path, "old", [], [1.0, 2.0])
    old = pd.read_csv(job / R.RESULTS_FILE).assign(model="hsmm")
    R.atomic_write_csv(old, job / R.RESULTS_FILE)
    R.write_manifest(job, {}, seed=0, wall_time=0.1)
    with pytest.raises(ValueError, match=r"old/results.csv has the column\(s\) \['model'\]"):
        R.collect(tmp_path)


def test_atomic_writes_get_the_usual_permissions(tmp_path):
    import os
    import stat

    from hsmm_study.results import atomic_write_text

    umask = os.umask(0o022)
    try:
        path = atomic_write_text(tmp_path / "table.csv", "a,b\n1,2\n")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert path.read_text() == "a,b\n1,2\n"
    assert [p.name for p in tmp_path.iterdir()] == ["table.csv"]  # no temporary left
