import io
import os
import pickle
import zipfile

import numpy as np
import pytest

from hsmm_study.data.safe_npz import UnsafePickleError, load_npz


class _RunsCode:
    def __reduce__(self):
        return (os.system, ("echo pwned > pwned.txt",))


def _npz_with_member(path, member, payload: bytes, dtype=None, shape=(1,)):
    dtype = np.dtype("O") if dtype is None else dtype
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header,
        {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape},
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(member, header.getvalue() + payload)


def test_object_arrays_round_trip(tmp_path):
    ragged = np.empty(2, dtype=object)
    ragged[0], ragged[1] = np.arange(6.0).reshape(2, 3), np.ones((4, 3))
    path = tmp_path / "ok.npz"
    np.savez(path, data=ragged, labels=np.array([0.0, 2.0]))
    loaded = load_npz(path)
    assert set(loaded) == {"data", "labels"}
    np.testing.assert_array_equal(loaded["labels"], [0.0, 2.0])
    for got, want in zip(loaded["data"], ragged, strict=True):
        np.testing.assert_array_equal(got, want)


def test_crafted_pickle_is_refused_and_not_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "evil.npz"
    _npz_with_member(path, "train_data.npy", pickle.dumps(_RunsCode(), protocol=3))
    with pytest.raises(
        UnsafePickleError, match=r"evil\.npz.*train_data\.npy.*refusing to unpickle global .*system"
    ):
        load_npz(path)
    assert not (tmp_path / "pwned.txt").exists()


def test_builtins_eval_is_refused(tmp_path):
    payload = b"cbuiltins\neval\n(S'1+1'\ntR."
    path = tmp_path / "eval.npz"
    _npz_with_member(path, "x.npy", payload)
    with pytest.raises(ValueError, match="refusing to unpickle global builtins.eval"):
        load_npz(path)


def test_truncated_and_non_zip_files(tmp_path):
    path = tmp_path / "short.npz"
    _npz_with_member(path, "x.npy", b"\x00" * 8, dtype=np.dtype("<f8"), shape=(3,))
    with pytest.raises(ValueError, match="truncated array data"):
        load_npz(path)
    text = tmp_path / "plain.npz"
    text.write_text("not a zip")
    with pytest.raises(ValueError, match="cannot open"):
        load_npz(text)
