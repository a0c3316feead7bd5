from collections import Counter

import numpy as np
import pytest

from hsmm_study.data.buetepage import (
    HH_ACTIONS,
    HH_JOINTS,
    YUMI_COLUMNS,
    hh_files,
    read_buetepage_hh,
    read_buetepage_hr,
    read_hh_csv,
    read_hh_segmentation,
)
from tests.conftest import shared_path

NAMES = ("hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump")


# --------------------------------------------------------------------------- real data
def test_hr_counts_and_one_hot_labels():
    dataset = read_buetepage_hr(shared_path("buetepage_hr", "traj_data.npz"))
    counts = dataset.counts()
    assert len(dataset.split("train")) == 32 and len(dataset.split("test")) == 9
    assert [counts[(n, "train")] for n in NAMES] == [8, 8, 8, 8]
    assert [counts[(n, "test")] for n in NAMES] == [2, 2, 2, 3]
    for demo in dataset:
        assert demo.leader.shape[1] == 9 and demo.follower_columns == YUMI_COLUMNS
        labels = demo.frame_labels
        assert labels.shape == (demo.n_frames,) and set(np.unique(labels)) <= {0, 1}
        assert labels[0] == 0 and labels[-1] == 1  # "not active" at the end
        assert np.all(np.diff(labels) >= 0)


def test_hr_trim_inactive_keeps_active_frames():
    path = shared_path("buetepage_hr", "traj_data.npz")
    full = read_buetepage_hr(path)
    trimmed = read_buetepage_hr(path, trim_inactive=True)
    for a, b in zip(full, trimmed, strict=True):
        assert b.n_frames == int((a.frame_labels == 0).sum())
        np.testing.assert_array_equal(b.leader, a.leader[: b.n_frames])


def test_hh_segmentation_split_counts():
    segments = read_hh_segmentation(shared_path("buetepage_hh", "segmentation"))
    splits = Counter(s.split for s in segments)
    assert splits == {"train": 149, "test": 39}
    test = Counter(s.interaction for s in segments if s.split == "test")
    assert [test[n] for n in NAMES] == [7, 8, 14, 10]
    totals = Counter(s.interaction for s in segments)
    assert [totals[n] for n in NAMES] == [31, 38, 70, 49]
    for name in NAMES:
        ordered = [s.split for s in segments if s.interaction == name]
        assert ordered == sorted(ordered, key=lambda x: x == "test")  # train first


# --------------------------------------------------------------------------- hh CSV format
def _header():
    names = ["time"]
    for joint in HH_JOINTS:
        names += [f"{joint}_P_{axis}" for axis in "XYZ"]
        names += [f"{joint}_Q_{axis}" for axis in "WXYZ"]
    return names


def _write_hh(path, n_frames, rng, offset=0.0, newline_at_end=True):
    header = _header()
    rows = []
    for t in range(n_frames):
        row = [t / 120.0]
        for j in range(len(HH_JOINTS)):
            row += list(np.array([j, 1.0 + 0.01 * t, offset + 0.001 * j]) + rng.normal(0, 1e-3, 3))
            row += [1.0, 0.0, 0.0, 0.0]
        rows.append(",".join(f"{v:.6f}" for v in row))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + ("\n" if newline_at_end else ""))
    return path


def test_hh_csv_reader_axes_and_joint_order(tmp_path, rng):
    path = _write_hh(tmp_path / "a.csv", 5, rng)
    recording = read_hh_csv(path)
    assert recording.positions.shape == (5, 26, 3)
    raw = np.loadtxt(path, delimiter=",", skiprows=1)
    right_hand = HH_JOINTS.index("RightHand")
    x, y, z = raw[:, 1 + 7 * right_hand : 4 + 7 * right_hand].T
    np.testing.assert_allclose(recording.positions[:, right_hand], np.column_stack([z, -x, y]))
    arm = recording.arm()
    np.testing.assert_allclose(arm[:, 6:9], recording.positions[:, right_hand])


def test_hh_csv_truncated_last_line(tmp_path, rng, caplog):
    path = _write_hh(tmp_path / "cut.csv", 4, rng)
    text = path.read_text()
    path.write_text(text[: len(text) - 300])
    recording = read_hh_csv(path)
    assert len(recording.time) == 3
    assert "line 5 is truncated" in caplog.text
    with pytest.raises(ValueError, match=r"cut\.csv line 5: \d+ fields; the header has 183"):
        read_hh_csv(path, repair_truncated=False)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda lines: lines.__setitem__(2, lines[2] + ",1.0"), "line 3: 184 fields"),
        (
            lambda lines: lines.__setitem__(2, lines[2].replace("1.0", "x", 1)),
            "line 3: non-numeric",
        ),
        (lambda lines: lines.__setitem__(2, "nan" + lines[2][8:]), "line 3: non-finite"),
        (
            lambda lines: lines.__setitem__(0, lines[0].replace("Root_P_X", "Root_W_X")),
            "line 1: unknown column 1 'Root_W_X'",
        ),  # fmt: skip
        (
            lambda lines: lines.__setitem__(0, lines[0].replace("Hips_P_Y", "Hips_P_Z", 1)),
            "position columns of joint Hips end in 'XZZ'",
        ),  # fmt: skip
    ],
)
def test_hh_csv_malformed(tmp_path, rng, edit, message):
    path = _write_hh(tmp_path / "bad.csv", 4, rng)
    lines = path.read_text().split("\n")
    edit(lines)
    path.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=message):
        read_hh_csv(path)


def _write_segmentation(folder, n_segments=5, length=6):
    folder.mkdir(parents=True, exist_ok=True)
    for action in HH_ACTIONS:
        for trial in (1, 2):
            starts = np.arange(n_segments) * (length + 2)
            np.save(folder / f"{action}_{trial}.npy", np.column_stack([starts, starts + length]))


def test_read_buetepage_hh_end_to_end(tmp_path, rng):
    _write_segmentation(tmp_path / "segmentation", n_segments=5)
    for p1, p2 in hh_files(tmp_path).values():
        _write_hh(p1, 40, rng)
        _write_hh(p2, 40, rng, offset=0.5)
    dataset = read_buetepage_hh(tmp_path, rate_hz=120.0, downsample=2)
    assert len(dataset) == 4 * 10
    counts = dataset.counts()
    assert all(counts[(n, "train")] == 8 and counts[(n, "test")] == 2 for n in NAMES)
    demo = dataset[0]
    assert demo.n_frames == 3 and demo.rate_hz == 60.0
    np.testing.assert_allclose(demo.leader[0, :3], 0.0)  # relative to the first shoulder


def test_read_buetepage_hh_errors(tmp_path, rng):
    with pytest.raises(ValueError, match="segmentation folder .* lacks"):
        read_buetepage_hh(tmp_path, rate_hz=120.0)
    _write_segmentation(tmp_path / "segmentation", n_segments=5)
    with pytest.raises(ValueError, match=r"CSVs missing under .*: 16 of 16 files"):
        read_buetepage_hh(tmp_path, rate_hz=120.0)
    for p1, p2 in hh_files(tmp_path).values():
        _write_hh(p1, 20, rng)
        _write_hh(p2, 20, rng)
    with pytest.raises(ValueError, match=r"ends after the 20 frames"):
        read_buetepage_hh(tmp_path, rate_hz=120.0)
    np.save(tmp_path / "segmentation" / "rocket_1.npy", np.array([[5, 9], [8, 12]]))
    with pytest.raises(ValueError, match=r"rocket_1\.npy row 1: segment \[8, 12\)"):
        read_hh_segmentation(tmp_path / "segmentation")


def test_hr_labels_that_do_not_match(tmp_path):
    data = np.empty(1, dtype=object)
    data[0] = np.zeros((4, 16))
    labels = np.empty(1, dtype=object)
    labels[0] = np.array(
        [[1, 0, 0, 0, 0], [0, 1, 0, 0, 0], [0, 0, 0, 0, 1], [0, 0, 0, 0, 1]], float
    )
    np.savez(tmp_path / "two.npz", train_data=data, train_labels=labels, test_data=data,
             test_labels=labels)  # fmt: skip
    with pytest.raises(ValueError, match=r"train\[0\]: labels name 2 interactions"):
        read_buetepage_hr(tmp_path / "two.npz")
    labels[0] = np.array([[1, 1, 0, 0, 0]] * 4, float)
    np.savez(tmp_path / "hot.npz", train_data=data, train_labels=labels, test_data=data,
             test_labels=labels)  # fmt: skip
    with pytest.raises(ValueError, match="label row 0 is not one-hot"):
        read_buetepage_hr(tmp_path / "hot.npz")


def test_pickled_segmentation_file_is_refused_naming_the_file(tmp_path):
    """Issue 12: a segmentation .npy holding a pickle was refused without the file name."""
    folder = tmp_path / "segmentation"
    _write_segmentation(folder)
    pickled = np.empty(1, dtype=object)
    pickled[0] = [1, 2]
    np.save(folder / "rocket_2.npy", pickled, allow_pickle=True)
    with pytest.raises(ValueError, match=r"rocket_2\.npy: holds pickled objects .*pickles are "
                                         r"never loaded"):
        read_hh_segmentation(folder)
