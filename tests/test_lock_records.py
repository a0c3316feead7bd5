"""The run lock's private holder records (``results._create_lock``): none is left behind,
and one that disappears before it is linked leaves its run refused, not crashed."""

import os

import pytest

from hsmm_study import results as R


def test_a_record_a_killed_run_left_is_removed_by_the_next_holder(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    left = folder / f"{R.LOCK_FILE}.k1ll3d.tmp"  # killed between writing and linking
    left.write_text('{"pid": 1}\n')
    other = folder / "results.csv"
    other.write_text("x\n")
    with R.run_lock(folder):
        assert not left.exists()
    assert sorted(p.name for p in folder.iterdir()) == ["results.csv"]


def test_a_run_whose_record_is_removed_before_linking_is_refused_naming_the_holder(
        tmp_path, monkeypatch):
    folder = tmp_path / "run"
    real_chmod = os.chmod

    def record_removed_first(path, mode, *args, **kwargs):
        os.unlink(path)  # what the holder's clean-up does to a record not yet linked
        return real_chmod(path, mode, *args, **kwargs)

    with R.run_lock(folder):
        monkeypatch.setattr(R.os, "chmod", record_removed_first)
        with pytest.raises(R.RunFolderLocked, match=str(os.getpid())):
            with R.run_lock(folder):
                pass
        monkeypatch.undo()
    assert not list(folder.iterdir())


def test_a_record_removed_after_the_holder_left_lets_the_run_take_the_folder(
        tmp_path, monkeypatch):
    folder = tmp_path / "run"
    real_chmod = os.chmod

    def record_removed_first(path, mode, *args, **kwargs):
        os.unlink(path)
        return real_chmod(path, mode, *args, **kwargs)

    monkeypatch.setattr(R.os, "chmod", record_removed_first)
    with R.run_lock(folder) as lock:
        monkeypatch.undo()
        assert R.lock_holder(lock)["pid"] == os.getpid()
    assert not list(folder.iterdir())
