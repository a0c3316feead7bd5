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


def _refused(path, monkeypatch, tmp_path, payload, global_name):
    monkeypatch.chdir(tmp_path)
    _npz_with_member(path, "x.npy", payload)
    with pytest.raises(UnsafePickleError, match=f"refusing to unpickle global {global_name}"):
        load_npz(path)
    assert not (tmp_path / "pwned.txt").exists()


@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_every_pickle_protocol_is_refused(tmp_path, monkeypatch, protocol):
    # protocol 4+ names globals with STACK_GLOBAL instead of GLOBAL
    payload = pickle.dumps(_RunsCode(), protocol=protocol)
    _refused(tmp_path / "p.npz", monkeypatch, tmp_path, payload, r"(os|posix)\.system")


def test_code_nested_inside_a_legitimate_object_array_is_refused(tmp_path, monkeypatch):
    ragged = np.empty(2, dtype=object)
    ragged[0], ragged[1] = np.zeros((2, 3)), _RunsCode()
    payload = pickle.dumps(ragged, protocol=3)
    _refused(tmp_path / "n.npz", monkeypatch, tmp_path, payload, r"(os|posix)\.system")


def test_attribute_chain_from_an_allowed_module_is_refused(tmp_path, monkeypatch):
    # STACK_GLOBAL "numpy" "ndarray.__subclasses__" would resolve the chain in a plain load
    payload = (b"\x80\x04\x8c\x05numpy\x94\x8c\x16ndarray.__subclasses__\x94\x93)R.")
    _refused(tmp_path / "a.npz", monkeypatch, tmp_path, payload,
             r"numpy\.ndarray\.__subclasses__")


def test_copyreg_extension_codes_go_through_the_allow_list(tmp_path, monkeypatch):
    import copyreg

    code = 0x7A5E
    copyreg.add_extension("os", "system", code)
    try:
        # EXT2 <code> pushes the registered global; then os.system("true")
        payload = b"\x80\x02\x83" + code.to_bytes(2, "little") + b"X\x04\x00\x00\x00true\x85R."
        _refused(tmp_path / "e.npz", monkeypatch, tmp_path, payload, r"os\.system")
    finally:
        copyreg.remove_extension("os", "system", code)


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        (b"\x80\x02]q\x00.", "expected a pickled numpy array, found list"),  # a bare list
        (b"\x80\x02\x82\x05.", "corrupt pickled object array"),  # unregistered extension
        (b"\x80\x02q\x00.", "corrupt pickled object array"),  # memo put on an empty stack
        (b"\x80\x02", "corrupt pickled object array"),  # cut off
    ],
)
def test_malformed_pickles_name_the_file_and_member(tmp_path, payload, match):
    path = tmp_path / "bad.npz"
    _npz_with_member(path, "train_data.npy", payload)
    with pytest.raises(ValueError, match=rf"bad\.npz member 'train_data\.npy': {match}"):
        load_npz(path)


def test_member_that_is_not_an_npy_array(tmp_path):
    path = tmp_path / "junk.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("train_data.npy", b"definitely not numpy")
    with pytest.raises(ValueError, match=r"junk\.npz member 'train_data\.npy': not a \.npy"):
        load_npz(path)


def test_only_the_named_members_are_read_and_big_ones_are_refused(tmp_path, monkeypatch):
    """Issue 12: every member was read, also unused ones (a 1 GiB zero member cost 3.2 GB)."""
    from hsmm_study.data import safe_npz

    path = tmp_path / "big.npz"
    np.savez_compressed(path, small=np.arange(3.0), unused=np.zeros(2_000_000))
    read = []
    real = safe_npz._read_member
    monkeypatch.setattr(safe_npz, "_read_member", lambda data, where: read.append(where)
                        or real(data, where))
    arrays = load_npz(path, keys=["small"])
    assert list(arrays) == ["small"] and len(read) == 1
    np.testing.assert_array_equal(arrays["small"], np.arange(3.0))
    with pytest.raises(ValueError, match=r"big\.npz member 'unused\.npy': 16000128 bytes "
                                         r"uncompressed, above the limit of 1000000 bytes"):
        load_npz(path, max_member_bytes=1_000_000)
    with pytest.raises(ValueError, match=r"big\.npz: missing keys \['absent'\]"):
        load_npz(path, keys=["small", "absent"])
