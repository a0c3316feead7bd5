"""Every remaining validation error of the data layer, triggered on purpose.

The reader-specific tests cover the common cases; this file covers the rest so that each
``raise`` of the public data API is exercised and its message names the file, line, demo
or value.
"""

import dataclasses
import re

import numpy as np
import pytest

from hsmm_study.data import pepper
from hsmm_study.data.buetepage import (
    hh_files,
    read_buetepage_hh,
    read_buetepage_hr,
    read_hh_csv,
    read_hh_segmentation,
)
from hsmm_study.data.core import Dataset, Demonstration, arm_columns, normalise_interaction
from hsmm_study.data.features import (
    FeatureSpec,
    feature_sequences,
    filter_glitches,
    pepper_angles,
    resample,
    sample_batch,
    split_per_interaction,
    velocities,
)
from hsmm_study.data.loading import as_dataset_config
from hsmm_study.data.nuisi import read_nuisi_npz, read_nuitrack_raw
from hsmm_study.data.retarget import arm_positions
from hsmm_study.data.synthetic import generate_synthetic, synthetic_demo
from hsmm_study.data.tidy import read_tidy, to_tidy_frame
from tests.data.test_buetepage import _header, _write_hh, _write_segmentation
from tests.data.test_core import make_demo

LEADER = ["leader_x"]


# --------------------------------------------------------------------------- core
def _demo(**changes):
    fields = dict(leader=np.zeros((3, 9)), follower=np.zeros((3, 9)), interaction="wave",
                  split="train", rate_hz=30.0, source_id="rocket-03",
                  leader_columns=arm_columns(), follower_columns=arm_columns())  # fmt: skip
    fields.update(changes)
    return Demonstration(**fields)


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"interaction": ["wave"]}, TypeError, "must be a str or an index, found list"),
        ({"leader": np.zeros(9)}, ValueError,
         r"demo 'rocket-03': leader must be a 2-D array .* found shape \(9,\)"),
        ({"rate_hz": 0.0}, ValueError, "demo 'rocket-03': rate_hz must be a positive number"),
        ({"rate_hz": float("nan")}, ValueError, "rate_hz must be a positive number, found nan"),
        ({"leader": np.zeros((0, 9)), "follower": None, "follower_columns": ()}, ValueError,
         "demo 'rocket-03' has no frames"),
        ({"follower_columns": arm_columns()[:8]}, ValueError,
         "demo 'rocket-03': 8 follower_columns for 9 follower values per frame"),
        ({"follower": None}, ValueError,
         "demo 'rocket-03': follower_columns given without follower frames"),
    ],
)  # fmt: skip
def test_demonstration_errors_name_the_demo(changes, error, match):
    with pytest.raises(error, match=match):
        _demo(**changes)


def test_dataset_rejects_other_objects():
    with pytest.raises(TypeError, match="dataset 'x': demos must be Demonstration objects, "
                                        "found dict"):
        Dataset("x", (make_demo(), {"leader": []}))


# --------------------------------------------------------------------------- Bütepage hr
def _hr_npz(path, data_shape=(4, 16), label_shape=(4, 5), n_labels=1, drop=None):
    data = np.empty(1, dtype=object)
    data[0] = np.zeros(data_shape)
    labels = np.empty(n_labels, dtype=object)
    for i in range(n_labels):
        onehot = np.zeros(label_shape)
        onehot[:, 0] = 1.0
        labels[i] = onehot
    arrays = {"train_data": data, "train_labels": labels, "test_data": data,
              "test_labels": labels}  # fmt: skip
    if drop:
        del arrays[drop]
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"drop": "test_labels"}, r"missing keys \['test_labels'\]"),
        ({"n_labels": 2}, "train_data has 1 trajectories but train_labels has 2 labels"),
        ({"data_shape": (4, 15)}, r"train\[0\]: data has shape \(4, 15\); expected \(T, 16\)"),
        ({"label_shape": (3, 5)}, r"train\[0\]: labels have shape \(3, 5\); expected \(4, 5\)"),
    ],
)
def test_buetepage_hr_malformed(tmp_path, kwargs, match):
    path = _hr_npz(tmp_path / "hr.npz", **kwargs)
    with pytest.raises(ValueError, match=match):
        read_buetepage_hr(path)


def test_buetepage_hr_nan_frame_names_the_file_trajectory_and_row(tmp_path):
    path = _hr_npz(tmp_path / "hr.npz")
    arrays = dict(np.load(path, allow_pickle=True))  # the test's own file
    arrays["test_data"][0][2, 11] = np.nan
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=re.escape(
            f"{path} member test_data[0] row 2 column 11: non-finite value nan (1 in all)")):
        read_buetepage_hr(path)


def test_buetepage_hr_short_demo_names_its_source_id(tmp_path):
    path = _hr_npz(tmp_path / "hr.npz")
    with pytest.raises(ValueError, match=r"demo 'buetepage_hr-train-000' has 4 frames; "
                                         r"min_length=8 needs at least 8"):
        read_buetepage_hr(path, min_length=8)


# --------------------------------------------------------------------------- Bütepage hh
def test_segmentation_file_of_the_wrong_kind(tmp_path):
    folder = tmp_path / "segmentation"
    _write_segmentation(folder)
    np.save(folder / "parachute_2.npy", np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"parachute_2\.npy: expected an integer array \(n, 2\)"
                                         r".*found float64 \(3, 2\)"):
        read_hh_segmentation(folder)


def test_hh_csv_file_level_errors(tmp_path, rng):
    with pytest.raises(ValueError, match="human-human CSV not found: .*absent.csv"):
        read_hh_csv(tmp_path / "absent.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match=r"empty\.csv: empty file; expected a header row"):
        read_hh_csv(tmp_path / "empty.csv")
    (tmp_path / "header.csv").write_text(",".join(_header()) + "\n")
    with pytest.raises(ValueError, match=r"header\.csv: no frames after the header"):
        read_hh_csv(tmp_path / "header.csv")
    few = [name for name in _header() if not name.startswith("RightHand_P")]
    (tmp_path / "few.csv").write_text(",".join(few) + "\n")
    with pytest.raises(ValueError, match=r"few\.csv line 1: 75 position columns; expected 78"):
        read_hh_csv(tmp_path / "few.csv")


def test_hh_dataset_errors(tmp_path, rng):
    with pytest.raises(ValueError, match="downsample must be >= 1, found 0"):
        read_buetepage_hh(tmp_path, rate_hz=120.0, downsample=0)
    _write_segmentation(tmp_path / "segmentation", n_segments=2, length=4)
    for p1, p2 in hh_files(tmp_path).values():
        _write_hh(p1, 20, rng)
        _write_hh(p2, 20, rng)
    p1, p2 = hh_files(tmp_path)[("rocket", 2)]
    _write_hh(p2, 19, rng)
    with pytest.raises(ValueError, match=r"rocket_s1_2\.csv has 20 frames but .*rocket_s2_2\.csv "
                                         r"has 19"):
        read_buetepage_hh(tmp_path, rate_hz=120.0)
    _write_hh(p2, 20, rng)
    with pytest.raises(ValueError, match=r"demo 'buetepage_hh-hand_wave-1-000' has 4 frames; "
                                         r"min_length=5"):
        read_buetepage_hh(tmp_path, rate_hz=120.0, min_length=5)


def test_hh_csv_cut_mid_line_without_newline_is_repaired_or_refused(tmp_path, rng, caplog):
    path = _write_hh(tmp_path / "cut.csv", 3, rng, newline_at_end=False)
    text = path.read_text()
    path.write_text(text[: text.rindex(",") - 2])  # cut inside a number of the last row
    assert len(read_hh_csv(path).time) == 2
    assert "cut.csv line 4 is truncated" in caplog.text
    with pytest.raises(ValueError, match=r"cut\.csv line 4: \d+ fields; the header has 183"):
        read_hh_csv(path, repair_truncated=False)
    # a short last line that does end with a newline was written whole: never repaired
    path.write_text(text[: text.rindex(",") - 2] + "\n")
    with pytest.raises(ValueError, match=r"cut\.csv line 4: \d+ fields"):
        read_hh_csv(path)


# --------------------------------------------------------------------------- NuiSI
def test_nuisi_npz_missing_keys(tmp_path):
    np.savez(tmp_path / "k.npz", train_data=np.zeros(2), train_labels=np.zeros(2))
    with pytest.raises(ValueError, match=r"k\.npz: missing keys \['test_data', 'test_labels'\]"):
        read_nuisi_npz(tmp_path / "k.npz")


def test_nuitrack_file_missing_or_without_frames(tmp_path, caplog):
    with pytest.raises(ValueError, match="raw Nuitrack file not found: .*none.txt"):
        read_nuitrack_raw(tmp_path / "none.txt")
    (tmp_path / "cut.txt").write_text("0,10")  # the only line, cut off
    with pytest.raises(ValueError, match=r"cut\.txt: no frames"):
        read_nuitrack_raw(tmp_path / "cut.txt")
    assert "cut.txt line 1 is truncated" in caplog.text
    with pytest.raises(ValueError, match=r"cut\.txt line 1: 2 fields, expected 3 or 203"):
        read_nuitrack_raw(tmp_path / "cut.txt", repair_truncated=False)


# --------------------------------------------------------------------------- tidy
def _tidy_error(tmp_path, text, match, leader=LEADER):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_tidy(path, leader)


HEADER = "demo_id,interaction,frame,leader_x\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"t\.csv: empty file; expected a header"),
        (HEADER, r"t\.csv: no rows after the header"),
        ("demo_id,interaction,frame,leader_x,leader_x\n", r"line 1: duplicate column names "
                                                          r"\['leader_x'\]"),
        (HEADER + "a,wave,0,1.0\n\na,wave,1,2.0\n", r"t\.csv line 3: empty line"),
        (HEADER + "a,wave,0,1.0\n ,wave,1,2.0\n", r"t\.csv line 3: empty demo_id"),
    ],
)  # fmt: skip
def test_tidy_file_level_errors(tmp_path, text, match):
    _tidy_error(tmp_path, text, match)


def test_tidy_last_line_cut_inside_its_last_number_is_reported(tmp_path, caplog):
    # the field count survives such a cut, so the row is read as written and a warning
    # names the file and line (the error for a cut that loses fields is in test_tidy.py)
    path = tmp_path / "t.csv"
    path.write_text(HEADER + "a,wave,0,1.0\na,wave,1,2.5\na,wave,2,3.2")
    dataset = read_tidy(path, LEADER)
    assert dataset[0].n_frames == 3
    assert "t.csv line 4: the file ends without a newline" in caplog.text
    caplog.clear()
    path.write_text(HEADER + "a,wave,0,1.0\na,wave,1,2.5\n")
    read_tidy(path, LEADER)
    assert "without a newline" not in caplog.text


def test_tidy_needs_a_leader_and_demos_to_write(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(HEADER + "a,wave,0,1.0\na,wave,1,2.0\n")
    with pytest.raises(ValueError, match=r"leader must name at least one column, found \[\]"):
        read_tidy(path, [])
    with pytest.raises(ValueError, match="dataset 'empty' has no demonstrations to write"):
        to_tidy_frame(Dataset("empty", ()))


# --------------------------------------------------------------------------- features
def test_feature_function_errors():
    with pytest.raises(ValueError, match=r"resample needs \(T >= 2, d\) values, found shape "
                                         r"\(1, 3\)"):
        resample(np.zeros((1, 3)), 10)
    with pytest.raises(ValueError, match="n_steps must be >= 2, found 1"):
        resample(np.zeros((4, 3)), 1)
    with pytest.raises(ValueError, match=r"velocities need \(T >= 1, d\) values, found shape "
                                         r"\(0, 2\)"):
        velocities(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="leader_joints must name at least one joint"):
        FeatureSpec(leader_joints=())
    with pytest.raises(ValueError, match="n_steps must be None or >= 2, found 1"):
        FeatureSpec(n_steps=1)
    with pytest.raises(ValueError, match="train_fraction must be in \\[0, 1\\], found 1.5"):
        split_per_interaction([make_demo()], train_fraction=1.5)
    with pytest.raises(ValueError, match="k must be >= 1, found 0"):
        sample_batch([make_demo()], k=0)
    columns = arm_columns()
    with pytest.raises(ValueError, match="max_jump must be positive, found 0"):
        filter_glitches(np.zeros((3, 9)), columns, max_jump=0)
    with pytest.raises(ValueError, match=r"glitch filtering needs xyz joints, found columns "
                                         r"\[0, 1\]"):
        filter_glitches(np.zeros((3, 9)), ["a", "b", *columns[2:]], joints=("a", "b"))


def test_features_name_the_demo():
    leader_only = make_demo(source_id="wave-07").replace(follower=None, follower_columns=())
    with pytest.raises(ValueError, match="demo 'wave-07' has no follower to retarget"):
        pepper_angles(leader_only)
    odd = make_demo(source_id="odd-01")
    odd = odd.replace(leader_columns=("right_shoulder", *(f"c{i}" for i in range(8))))
    spec = FeatureSpec(leader_joints=("right_shoulder",), follower_joints=())
    with pytest.raises(ValueError, match=r"demo 'odd-01' gives columns \('leader_right_shoulder'"
                                         r".*the first demo \('leader_right_shoulder_x'"):
        feature_sequences([make_demo(), odd], spec)


# --------------------------------------------------------------------------- others
def test_config_pepper_retarget_and_synthetic_errors():
    @dataclasses.dataclass
    class Foreign:
        name: str = "synthetic"

    with pytest.raises(TypeError, match="unknown dataset config class Foreign"):
        as_dataset_config(Foreign())
    with pytest.raises(ValueError, match=r"4 right-arm angles .* found shape \(2, 3\)"):
        pepper.clip_to_limits(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="segment lengths must be positive, found "
                                         "upper_arm_length=0.0"):
        arm_positions(np.zeros((2, 4)), upper_arm_length=0.0)
    with pytest.raises(ValueError, match="unknown interaction 'hand wave'"):
        synthetic_demo("hand wave")
    with pytest.raises(ValueError, match="max_lag_frames must be >= 0, found -1"):
        synthetic_demo("handshake", max_lag_frames=-1)
    with pytest.raises(ValueError, match="train_fraction must be in \\[0, 1\\], found -0.1"):
        generate_synthetic(2, train_fraction=-0.1)
    assert normalise_interaction(np.int64(2)) == "rocket_fist_bump"


def test_tidy_frame_round_trip_of_a_leader_only_dataset(tmp_path):
    demo = make_demo(source_id="solo").replace(follower=None, follower_columns=())
    frame = to_tidy_frame(Dataset("solo", (demo,)))
    assert list(frame.columns[:4]) == ["demo_id", "interaction", "split", "frame"]
    assert not any(c.startswith("follower_") for c in frame.columns)
    path = tmp_path / "solo.csv"
    frame.to_csv(path, index=False)
    leader = [c for c in frame.columns if c.startswith("leader_")]
    back = read_tidy(path, leader)
    assert back[0].follower is None
    np.testing.assert_allclose(back[0].leader, demo.leader, atol=1e-12)


def test_raw_readers_report_a_complete_looking_last_line_without_newline(tmp_path, rng,
                                                                         caplog):
    path = _write_hh(tmp_path / "whole.csv", 3, rng, newline_at_end=False)
    assert len(read_hh_csv(path).time) == 3
    assert "whole.csv line 4: the file ends without a newline" in caplog.text
    caplog.clear()
    _write_hh(path, 3, rng, newline_at_end=True)
    read_hh_csv(path)
    assert "without a newline" not in caplog.text
    raw = tmp_path / "raw.txt"
    raw.write_text("0,1000,0\n1,1033,0")
    assert len(read_nuitrack_raw(raw).frame_index) == 2
    assert "raw.txt line 2: the file ends without a newline" in caplog.text
