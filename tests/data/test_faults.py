"""Issue 22, the data side: hostile and careless inputs to the readers (special files,
damaged archives, short rows, odd values, bad segments) are refused with one-line
ValueErrors naming the file and the line, column, member or key."""

import io
import os
import struct
import subprocess
import sys
import tracemalloc
import zipfile

import numpy as np
import pytest

from hsmm_study.data.safe_npz import load_npz


def _one_line(error: pytest.ExceptionInfo) -> str:
    message = str(error.value)
    assert isinstance(error.value, ValueError) and "\n" not in message
    return message


# --------------------------------------------------------------------------- special files
_LOAD_IN_CHILD = """
import sys
from hsmm_study.data.safe_npz import load_npz
for path in sys.argv[1:]:
    try:
        load_npz(path)
    except ValueError as error:
        print(error)
    else:
        print("loaded")
"""


@pytest.fixture(scope="module")
def special_file_errors(tmp_path_factory) -> dict[str, str]:
    """The error of ``load_npz`` on each special file (a symlink to /dev/zero, a FIFO),
    from one child process (a hang or a memory blow-up there ends with the timeout
    instead of taking the test run with it): {kind: (path, printed line)}."""
    folder = tmp_path_factory.mktemp("special")
    paths = {}
    if os.path.exists("/dev/zero"):
        paths["dev_zero"] = folder / "zero" / "traj_data.npz"
        paths["dev_zero"].parent.mkdir()
        paths["dev_zero"].symlink_to("/dev/zero")
    if hasattr(os, "mkfifo"):
        paths["fifo"] = folder / "fifo" / "traj_data.npz"
        paths["fifo"].parent.mkdir()
        os.mkfifo(paths["fifo"])
    out = subprocess.run([sys.executable, "-c", _LOAD_IN_CHILD, *map(str, paths.values())],
                         timeout=60, capture_output=True, text=True, check=True)
    return dict(zip(paths, zip(paths.values(), out.stdout.splitlines(), strict=True),
                    strict=True))


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_npz_symlink_to_dev_zero_is_refused(special_file_errors):
    link, error = special_file_errors["dev_zero"]
    assert f"{link} is a character device" in error


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_npz_fifo_is_refused_without_blocking(special_file_errors):
    fifo, error = special_file_errors["fifo"]
    assert f"{fifo} is a FIFO" in error


# --------------------------------------------------------------------------- damaged archives
def _npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _set_declared_size(path, size: int) -> None:
    """Forge the uncompressed size of the archive's one member in its local header and its
    central-directory entry."""
    data = bytearray(path.read_bytes())
    local = data.index(b"PK\x03\x04")
    data[local + 22: local + 26] = struct.pack("<I", size)
    central = data.index(b"PK\x01\x02")
    data[central + 24: central + 28] = struct.pack("<I", size)
    path.write_bytes(bytes(data))


def test_member_with_a_forged_size_is_refused_without_inflating_it(tmp_path):
    path = tmp_path / "forged.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("train_data.npy", _npy_bytes(np.zeros(8 * 2**20)))  # 64 MiB
    _set_declared_size(path, 8192)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as error:
            load_npz(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert f"file {path} is corrupt (member 'train_data.npy')" in _one_line(error)
    assert peak < 16 * 2**20  # the 64 MiB it would inflate to are never held


def test_member_inflation_stops_at_the_limit_whatever_the_header_says(tmp_path):
    from hsmm_study.data.safe_npz import _inflate

    path = tmp_path / "big.npz"
    np.savez_compressed(path, x=np.zeros(2**20))  # 8 MiB inflated
    with zipfile.ZipFile(path) as archive, pytest.raises(ValueError) as error:
        _inflate(archive, "x.npy", 2**20, path)  # the reader itself, past the header check
    assert "member 'x.npy': more than 1048576 bytes uncompressed" in _one_line(error)


def test_corrupt_deflate_data_names_the_file_and_member(tmp_path):
    path = tmp_path / "bad.npz"
    np.savez_compressed(path, train_data=np.random.default_rng(0).normal(size=5000))
    data = bytearray(path.read_bytes())
    start = data.index(b"PK\x03\x04") + 30 + len("train_data.npy")
    data[start + 100: start + 400] = bytes(300)  # wipe part of the deflate stream
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError) as error:
        load_npz(path)
    assert f"file {path} is corrupt (member 'train_data.npy')" in _one_line(error)


def test_flipped_bit_in_a_stored_member_is_a_crc_error(tmp_path):
    path = tmp_path / "flip.npz"
    np.savez(path, train_data=np.arange(1000.0))
    data = bytearray(path.read_bytes())
    data[data.index(b"PK\x03\x04") + 30 + len("train_data.npy") + 500] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError) as error:
        load_npz(path)
    message = _one_line(error)
    assert f"file {path} is corrupt (member 'train_data.npy')" in message and "CRC" in message


# --------------------------------------------------------------------------- tidy rows
TIDY_HEADER = "demo_id,interaction,split,frame,leader_x,follower_x,note,extra\n"


def _tidy_rows(n_frames: int = 4) -> list[str]:
    return [f"a,wave,train,{f},{0.1 * f:.1f},{0.2 * f:.1f},n,e" for f in range(n_frames)]


def _tidy_error(tmp_path, body: str, header: str = TIDY_HEADER, **kwargs) -> str:
    from hsmm_study.data.tidy import read_tidy

    path = tmp_path / "t.csv"
    path.write_text(header + body)
    with pytest.raises(ValueError) as error:
        read_tidy(path, ["leader_x"], ["follower_x"], ignore=["note", "extra"], **kwargs)
    return _one_line(error)


def test_cut_last_line_missing_ignored_columns_is_an_error(tmp_path):
    rows = _tidy_rows()
    rows[-1] = rows[-1][: rows[-1].rindex(",n,e")]  # 6 of 8 fields, no newline: a cut write
    message = _tidy_error(tmp_path, "\n".join(rows))
    assert message.endswith("t.csv line 5: 6 fields; the header has 8 (truncated last line: "
                            "the file ends without a newline)")


def test_short_row_in_the_middle_is_an_error(tmp_path):
    rows = _tidy_rows()
    rows[1] = rows[1][: rows[1].rindex(",e")]  # only the last ignored column missing
    assert _tidy_error(tmp_path, "\n".join(rows) + "\n").endswith(
        "t.csv line 3: 7 fields; the header has 8")


def test_split_in_ignore_is_honoured(tmp_path):
    from hsmm_study.data.tidy import read_tidy

    path = tmp_path / "t.csv"
    path.write_text(TIDY_HEADER + "\n".join(_tidy_rows()) + "\n")
    kept = read_tidy(path, ["leader_x"], ["follower_x"], ignore=["note", "extra"])
    ignored = read_tidy(path, ["leader_x"], ["follower_x"], ignore=["note", "extra", "split"])
    assert [d.split for d in kept] == ["train"] and [d.split for d in ignored] == [None]


@pytest.mark.parametrize("value, problem", [
    ("1e300", "absurd value '1e300'"), ("-2e12", "absurd value '-2e12'"),
    ("inf", "non-finite value 'inf'"), ("nan", "non-finite value 'nan'"),
    ("", "missing value"), ("abc", "non-numeric value 'abc'"),
])  # fmt: skip
def test_odd_values_name_file_line_and_column(tmp_path, value, problem):
    rows = _tidy_rows()
    rows[2] = rows[2].replace(",0.4,", f",{value},")  # follower_x of frame 2
    message = _tidy_error(tmp_path, "\n".join(rows) + "\n")
    assert f"t.csv line 4: {problem} in column 'follower_x'" in message


def test_semicolon_file_gets_a_hint_and_reads_with_sep_and_decimal(tmp_path):
    from hsmm_study.data.tidy import read_tidy

    header = TIDY_HEADER.replace(",", ";")
    body = "".join(row.replace(",", ";").replace(".", ",") + "\n" for row in _tidy_rows())
    message = _tidy_error(tmp_path, body, header=header)
    assert "missing required columns" in message
    assert """pass "dataset.sep=';'" (and "dataset.decimal=','" if""" in message  # shell-safe
    dataset = read_tidy(tmp_path / "t.csv", ["leader_x"], ["follower_x"],
                        ignore=["note", "extra"], sep=";", decimal=",")
    np.testing.assert_allclose(dataset[0].follower[:, 0], [0.0, 0.2, 0.4, 0.6])
    rows = body.splitlines()
    rows[1] = rows[1].replace(";0,2;", ";0,2,5;")
    message = _tidy_error(tmp_path, "\n".join(rows) + "\n", header=header, sep=";",
                          decimal=",")
    assert message.endswith("t.csv line 3: non-numeric value '0,2,5' in column 'follower_x'")


def test_sep_and_decimal_are_checked(tmp_path):
    for kwargs, key in (({"sep": ";;"}, "dataset.sep"), ({"decimal": ""}, "dataset.decimal"),
                        ({"sep": ",", "decimal": ","}, "dataset.sep and dataset.decimal")):
        assert key in _tidy_error(tmp_path, "\n".join(_tidy_rows()) + "\n", **kwargs)


def test_wrong_encoding_without_a_byte_order_mark_names_the_file(tmp_path):
    message = _tidy_error(tmp_path, "\n".join(_tidy_rows()) + "\n", encoding="utf-16")
    assert message.startswith(f"{tmp_path / 't.csv'}: not valid utf-16 text")
    assert "dataset.encoding" in message


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_tidy_fifo_is_refused(tmp_path):
    from hsmm_study.data.tidy import read_tidy

    fifo = tmp_path / "t.csv"
    os.mkfifo(fifo)
    with pytest.raises(ValueError) as error:
        read_tidy(fifo, ["leader_x"])
    assert f"{fifo} is a FIFO" in _one_line(error)


# --------------------------------------------------------------------------- published files
def test_nan_inside_an_npz_trajectory_names_the_file(tmp_path):
    from hsmm_study.data.nuisi import read_nuisi_npz

    data = np.empty(2, dtype=object)
    data[0], data[1] = np.zeros((5, 18)), np.ones((6, 18))
    data[1][3, 4] = np.nan
    path = tmp_path / "traj_data.npz"
    np.savez(path, train_data=data, train_labels=np.array([0.0, 1.0]),
             test_data=data[:1], test_labels=np.array([2.0]))
    with pytest.raises(ValueError) as error:
        read_nuisi_npz(path)
    assert _one_line(error).startswith(
        f"{path} member train_data[1] row 3 column 4: non-finite value nan")


# --------------------------------------------------------------------------- raw NuiSI
def _nuitrack_line(frame: int, zero: bool = False) -> str:
    joints = []
    for j in range(25):
        xyz = (0.0, 0.0, 0.0) if zero else (100.0 + 7 * j + frame, 50.0 * (j % 3), 2000.0 - j)
        joints += [j, 0.9, 0.5, 0.5, 1.0, *xyz]
    return ",".join(str(v) for v in [frame, 1000 + 33 * frame, 25, *joints])


def _raw_pair(tmp_path, n_frames=40, zero_frame=None):
    for name in ("p1.txt", "p2.txt"):
        lines = [_nuitrack_line(f, zero=(f == zero_frame and name == "p2.txt"))
                 for f in range(n_frames)]
        (tmp_path / name).write_text("\n".join(lines) + "\n")
    return {"name": "nuisi_raw", "root": str(tmp_path), "leader_file": "p1.txt",
            "follower_file": "p2.txt"}


@pytest.mark.parametrize("segments, problem", [
    ([[10, 10]], "dataset.segments[0] [10, 10] is empty: start equals stop"),
    ([[30, 11]], "dataset.segments[0] [30, 11] is reversed: start 30 is after stop 11"),
    ([[0, 10], [12, 20], [0, 10]], "dataset.segments[2] [0, 10] repeats dataset.segments[0]"),
])  # fmt: skip
def test_empty_reversed_and_repeated_segments_are_refused(tmp_path, segments, problem):
    from hsmm_study.data import load_dataset

    cfg = _raw_pair(tmp_path) | {"segments": segments}
    with pytest.raises(ValueError) as error:
        load_dataset(cfg)
    assert _one_line(error).startswith(problem)


def test_all_zero_skeleton_frame_names_the_file_and_line(tmp_path):
    from hsmm_study.data import load_dataset

    cfg = _raw_pair(tmp_path, zero_frame=15) | {"segments": [[0, 10], [12, 20]]}
    with pytest.raises(ValueError) as error:
        load_dataset(cfg)
    assert _one_line(error).startswith(
        f"{tmp_path / 'p2.txt'} line 16: segment 1 [12, 20) has 1 frames without a skeleton "
        "(joint count 0 or every joint at 0, 0, 0)")
    assert len(load_dataset(cfg | {"segments": [[0, 10], [20, 30]]})) == 2


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_text_and_segmentation_readers_refuse_fifos(tmp_path):
    from hsmm_study.data.buetepage import read_hh_csv, read_hh_segmentation
    from hsmm_study.data.nuisi import read_nuitrack_raw

    fifo = tmp_path / "p.txt"
    os.mkfifo(fifo)
    for read in (read_nuitrack_raw, read_hh_csv):
        with pytest.raises(ValueError) as error:
            read(fifo)
        assert f"{fifo} is a FIFO" in _one_line(error)
    folder = tmp_path / "segmentation"
    folder.mkdir()
    for action in ("hand_wave", "hand_shake", "rocket", "parachute"):
        for trial in (1, 2):
            np.save(folder / f"{action}_{trial}.npy", np.array([[0, 5]]))
    (folder / "rocket_2.npy").unlink()
    os.mkfifo(folder / "rocket_2.npy")
    with pytest.raises(ValueError) as error:
        read_hh_segmentation(folder)
    assert f"{folder / 'rocket_2.npy'} is a FIFO" in _one_line(error)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_tidy_symlink_to_a_device_is_refused(tmp_path):
    from hsmm_study.data.tidy import read_tidy

    link = tmp_path / "t.csv"
    link.symlink_to("/dev/zero")
    with pytest.raises(ValueError) as error:
        read_tidy(link, ["leader_x"])
    assert f"{link} is a character device" in _one_line(error)


def test_quoted_fields_are_counted_row_by_row(tmp_path):
    """A quote character can hide separators and newlines from the byte count: such a file
    is checked row by row, and lines are still named right."""
    from hsmm_study.data.tidy import read_tidy

    rows = _tidy_rows()
    rows[0] = rows[0].replace(",n,e", ',"a note, with a comma\nand a newline",e')
    path = tmp_path / "t.csv"
    path.write_text(TIDY_HEADER + "\n".join(rows) + "\n")
    dataset = read_tidy(path, ["leader_x"], ["follower_x"], ignore=["note", "extra"])
    np.testing.assert_allclose(dataset[0].follower[:, 0], [0.0, 0.2, 0.4, 0.6])
    rows[2] = rows[2][: rows[2].rindex(",e")]  # a short row after the quoted newline
    assert _tidy_error(tmp_path, "\n".join(rows) + "\n").endswith(
        "t.csv line 5: 7 fields; the header has 8")
    rows = _tidy_rows()
    rows[0] = rows[0].replace(",n,e", ',"a note, with a comma\nand a newline",e')
    rows[3] = rows[3].replace(",0.6,", ",abc,")
    assert _tidy_error(tmp_path, "\n".join(rows) + "\n").endswith(
        "t.csv line 6: non-numeric value 'abc' in column 'follower_x'")
    rows[3] = rows[3].replace(",0.3,abc,", ",0.3,0.6,").replace(",3,", ",4,")
    assert "t.csv line 6: demo 'a' frames are not contiguous" in _tidy_error(
        tmp_path, "\n".join(rows) + "\n")
