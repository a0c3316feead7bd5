import numpy as np
import pytest

from hsmm_study.data.features import filter_dataset_glitches
from hsmm_study.data.nuisi import (
    ROCKET_SEGMENTS,
    body_frame_arm,
    read_nuisi_npz,
    read_nuitrack_raw,
    rebuild_segments,
)
from tests.conftest import shared_path


# --------------------------------------------------------------------------- real data
@pytest.fixture(scope="module")
def nuisi():
    return read_nuisi_npz(shared_path("nuisi", "traj_data.npz"))


def test_npz_counts(nuisi):
    counts = nuisi.counts()
    names = ("hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump")
    assert [counts[(n, "train")] for n in names] == [9, 8, 9, 7]
    assert [counts[(n, "test")] for n in names] == [3, 3, 3, 2]
    assert len(nuisi.split("train")) == 33 and len(nuisi.split("test")) == 11
    assert all(d.leader.shape[1] == d.follower.shape[1] == 9 for d in nuisi)


def test_raw_rocket_rebuild_matches_npz(nuisi):
    p1 = read_nuitrack_raw(shared_path("nuisi", "raw", "Rocket_p1.txt"))
    p2 = read_nuitrack_raw(shared_path("nuisi", "raw", "Rocket_p2.txt"))
    rebuilt = rebuild_segments(p1, p2, ROCKET_SEGMENTS, "rocket")
    reference = nuisi.by_interaction()["rocket_fist_bump"]
    assert len(rebuilt) == len(reference) == 12
    for ours, theirs in zip(rebuilt, reference, strict=True):
        assert ours.split == theirs.split
        np.testing.assert_allclose(ours.leader, theirs.leader, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.follower, theirs.follower, rtol=0, atol=1e-9)


def _max_wrist_step(demo):
    return max(
        np.linalg.norm(np.diff(arm[:, 6:9], axis=0), axis=1).max()
        for arm in (demo.leader, demo.follower)
    )


def test_glitch_filter_on_nuisi(nuisi):
    glitched = [d for d in nuisi if _max_wrist_step(d) > 0.2]
    assert len(glitched) == 9  # the data README's count
    assert not [d for d in glitched if d.interaction == "handshake"]
    filtered, n_frames = filter_dataset_glitches(nuisi, max_jump=0.2)
    assert n_frames > 0
    assert all(_max_wrist_step(d) <= 0.2 + 1e-12 for d in filtered)
    untouched = [a for a, b in zip(nuisi, filtered, strict=True) if _max_wrist_step(a) <= 0.2]
    for demo in untouched:
        twin = next(d for d in filtered if d.source_id == demo.source_id)
        np.testing.assert_array_equal(twin.leader, demo.leader)


# --------------------------------------------------------------------------- raw format
def _line(index, time_ms, joints_mm=None):
    if joints_mm is None:
        return f"{index},{time_ms},0"
    values = []
    for j, (x, y, z) in enumerate(joints_mm):
        values += [j, 0.75, 0.5, 0.5, z, x, y, z]
    return f"{index},{time_ms},25," + ",".join(f"{v:.6g}" for v in values)


def _skeleton(rng, shift=0.0):
    joints = rng.normal(0, 50, size=(25, 3))
    joints[6] = [200, 400, 2000]  # left shoulder (camera x, y, z in mm)
    joints[12] = [-200, 400, 2000]  # right shoulder
    joints[4] = [0, -100, 2000]  # waist
    joints[11] = [-100, 450, 2000]  # right collar
    joints[13] = [-250, 100, 1950 - shift]
    joints[14] = [-250, -150, 1800 - shift]
    return joints


def _write(path, lines, newline_at_end=True):
    path.write_text("\n".join(lines) + ("\n" if newline_at_end else ""))
    return path


@pytest.fixture
def raw_lines(rng):
    lines = [_line(0, 1000)]
    lines += [_line(i, 1000 + 33 * i, _skeleton(rng, 10 * i)) for i in range(1, 8)]
    return lines


def test_raw_reader_parses_frames_and_missing_skeletons(tmp_path, raw_lines):
    recording = read_nuitrack_raw(_write(tmp_path / "p1.txt", raw_lines))
    assert recording.joints.shape == (8, 25, 8)
    assert recording.has_skeleton.tolist() == [False] + [True] * 7
    assert np.isnan(recording.joints[0]).all()
    positions = recording.real_positions_m(1, 8)
    # (z, -x, y) / 1000 of the right wrist at frame 1
    np.testing.assert_allclose(positions[0, 14], [1.79, 0.25, -0.15], atol=1e-9)


def test_body_frame_axes():
    positions = np.zeros((2, 25, 3))
    positions[:, 6] = [0, 0.2, 0]  # left shoulder
    positions[:, 12] = [0, -0.2, 0]  # right shoulder
    positions[:, 4] = [0, 0, -0.5]  # waist below
    positions[:, 11] = [0, -0.1, 0.05]  # right collar
    positions[:, 14] = [0.3, -0.2, -0.4]  # right wrist: forward, right, down
    arm = body_frame_arm(positions)
    np.testing.assert_allclose(arm[0, 6:9], [0.3, -0.1, -0.45], atol=1e-12)


def test_truncated_last_line_is_repaired_with_warning(tmp_path, raw_lines, caplog):
    cut = raw_lines[-1][: len(raw_lines[-1]) // 2]
    path = _write(tmp_path / "cut.txt", [*raw_lines[:-1], cut], newline_at_end=False)
    recording = read_nuitrack_raw(path)
    assert len(recording.frame_index) == 7
    assert "line 8 is truncated" in caplog.text and "dropped 1" in caplog.text
    with pytest.raises(ValueError, match=r"cut\.txt line 8: .*fields"):
        read_nuitrack_raw(path, repair_truncated=False)


def test_short_line_in_the_middle_is_an_error(tmp_path, raw_lines):
    lines = list(raw_lines)
    lines[3] = lines[3][:200]
    with pytest.raises(ValueError, match=r"line 4: \d+ fields for joint count 25"):
        read_nuitrack_raw(_write(tmp_path / "mid.txt", lines))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace(",0.75,", ",abc,", 1), "line 3: non-numeric"),
        (lambda s: s.replace(",0.75,", ",nan,", 1), "line 3: non-finite"),
        (lambda s: "2,1066,7" + s[s.index(",25,") + 3 :], "line 3: joint count 7"),
        (lambda s: "9" + s[1:], "line 3: frame index 9, expected 2"),
        (lambda s: s.replace(",3,0.75,", ",5,0.75,", 1), "line 3: joint slot 3 has joint type 5"),
    ],
)
def test_malformed_raw_lines(tmp_path, raw_lines, edit, message):
    lines = list(raw_lines)
    lines[2] = edit(lines[2])
    with pytest.raises(ValueError, match=message):
        read_nuitrack_raw(_write(tmp_path / "bad.txt", lines))


def test_segments_with_missing_skeleton_or_out_of_range(tmp_path, raw_lines):
    p1 = read_nuitrack_raw(_write(tmp_path / "p1.txt", raw_lines))
    p2 = read_nuitrack_raw(_write(tmp_path / "p2.txt", raw_lines))
    demos = rebuild_segments(p1, p2, [(1, 5), (5, 8)], "rocket", train_fraction=0.5)
    assert [d.split for d in demos] == ["train", "test"]
    assert demos[0].n_frames == 4
    with pytest.raises(
        ValueError, match=r"p1\.txt line 1: segment 0 \[0, 4\) has 1 frames without"
    ):
        rebuild_segments(p1, p2, [(0, 4)], "rocket")
    with pytest.raises(ValueError, match="outside the 8 frames"):
        rebuild_segments(p1, p2, [(5, 9)], "rocket")
    shifted = [_line(i, 5 + int(s.split(",")[1]), None) for i, s in enumerate(raw_lines)]
    p3 = read_nuitrack_raw(_write(tmp_path / "p3.txt", shifted))
    with pytest.raises(ValueError, match="not synchronous"):
        rebuild_segments(p1, p3, [(1, 5)], "rocket")


def test_npz_with_wrong_labels_or_shapes(tmp_path):
    data = np.empty(2, dtype=object)
    data[0], data[1] = np.zeros((5, 18)), np.zeros((6, 18))
    good = {"train_data": data, "test_data": data, "test_labels": np.array([0.0, 1.0])}
    np.savez(tmp_path / "labels.npz", train_labels=np.array([0.0, 7.0]), **good)
    with pytest.raises(ValueError, match=r"train_labels\[1\].*interaction index 7"):
        read_nuisi_npz(tmp_path / "labels.npz")
    np.savez(tmp_path / "count.npz", train_labels=np.array([0.0]), **good)
    with pytest.raises(ValueError, match="2 trajectories but train_labels has 1"):
        read_nuisi_npz(tmp_path / "count.npz")
    wide = np.empty(1, dtype=object)
    wide[0] = np.zeros((5, 17))
    np.savez(tmp_path / "wide.npz", train_data=wide, train_labels=np.array([0.0]),
             test_data=data, test_labels=np.array([0.0, 1.0]))  # fmt: skip
    with pytest.raises(ValueError, match=r"train_data\[0\] has shape \(5, 17\)"):
        read_nuisi_npz(tmp_path / "wide.npz")
    with pytest.raises(ValueError, match=r"demo 'nuisi-train-000' has 5 frames; min_length=6"):
        np.savez(tmp_path / "ok.npz", train_labels=np.array([0.0, 1.0]), **good)
        read_nuisi_npz(tmp_path / "ok.npz", min_length=6)
    nan = np.empty(1, dtype=object)
    nan[0] = np.zeros((5, 18))
    nan[0][3, 4] = np.nan
    np.savez(tmp_path / "nan.npz", train_data=nan, train_labels=np.array([0.0]),
             test_data=data, test_labels=np.array([0.0, 1.0]))  # fmt: skip
    with pytest.raises(ValueError, match=r"nan\.npz member train_data\[0\] row 3 column 4: "
                                         r"non-finite value nan"):  # the file named, issue 22
        read_nuisi_npz(tmp_path / "nan.npz")


def test_cut_pair_is_trimmed_to_the_common_frames_with_a_warning(tmp_path, raw_lines, caplog):
    """Issue 12: a cut p2 file (its last line dropped) could never be repaired: 'not
    synchronous: 7 and 8 frames'."""
    p1 = read_nuitrack_raw(_write(tmp_path / "p1.txt", raw_lines))
    cut = raw_lines[-1][: len(raw_lines[-1]) // 2]
    p2 = read_nuitrack_raw(_write(tmp_path / "p2.txt", [*raw_lines[:-1], cut],
                                  newline_at_end=False))
    with pytest.raises(ValueError, match="not synchronous: 8 and 7 frames"):
        rebuild_segments(p1, p2, [(1, 5)], "rocket")
    demos = rebuild_segments(p1, p2, [(1, 4), (4, 7)], "rocket", repair_truncated=True)
    assert [d.n_frames for d in demos] == [3, 3]
    assert f"{tmp_path / 'p1.txt'} has 8 frames and {tmp_path / 'p2.txt'} 7" in caplog.text
    with pytest.raises(ValueError, match="outside the 7 frames"):
        rebuild_segments(p1, p2, [(4, 8)], "rocket", repair_truncated=True)


def test_npz_member_of_strings_names_file_and_member(tmp_path):
    data = np.empty(1, dtype=object)
    data[0] = np.array([["a"] * 18] * 5)
    good = np.empty(1, dtype=object)
    good[0] = np.zeros((5, 18))
    np.savez(tmp_path / "strings.npz", train_data=data, train_labels=np.array([0.0]),
             test_data=good, test_labels=np.array([0.0]))
    with pytest.raises(ValueError, match=r"strings\.npz member train_data\[0\]: expected "
                                         r"numbers, found <U1 values"):
        read_nuisi_npz(tmp_path / "strings.npz")


def test_raw_file_in_another_encoding_names_file_and_line(tmp_path, raw_lines):
    path = tmp_path / "p1.txt"
    path.write_bytes(("\n".join(raw_lines[:3]) + "\n\u00e9\n").encode("latin-1"))
    with pytest.raises(ValueError, match=r"p1\.txt line 4: not valid utf-8 text"):
        read_nuitrack_raw(path)
