import re

import numpy as np
import pandas as pd
import pytest

from hsmm_study.data.synthetic import generate_synthetic
from hsmm_study.data.tidy import read_tidy, to_tidy_frame, write_tidy

LEADER = ["leader_right_wrist_x", "leader_right_wrist_y", "leader_right_wrist_z"]
FOLLOWER = ["follower_right_wrist_x", "follower_right_wrist_y", "follower_right_wrist_z"]


def _small_table(n_frames=4):
    rows = []
    for demo, interaction in (("a", "wave"), ("b", "Rocket")):
        for frame in range(n_frames):
            rows.append(
                {"demo_id": demo, "interaction": interaction, "split": "train", "frame": frame,
                 **{c: 0.1 * frame + i for i, c in enumerate(LEADER + FOLLOWER)}}
            )  # fmt: skip
    return pd.DataFrame(rows)


def _csv(tmp_path, table, name="data.csv"):
    path = tmp_path / name
    table.to_csv(path, index=False)
    return path


def test_round_trip_through_write_tidy(tmp_path):
    dataset = generate_synthetic(2, random_state=4)
    path = write_tidy(dataset, tmp_path / "out" / "tidy.csv")
    frame = to_tidy_frame(dataset)
    leader = [c for c in frame.columns if c.startswith("leader_")]
    follower = [c for c in frame.columns if c.startswith("follower_")]
    back = read_tidy(path, leader, follower, rate_hz=30.0)
    assert [d.source_id for d in back] == [d.source_id for d in dataset]
    for a, b in zip(dataset, back, strict=True):
        assert (a.interaction, a.split) == (b.interaction, b.split)
        assert b.leader_columns == a.leader_columns
        np.testing.assert_allclose(b.leader, a.leader, atol=1e-6)
        np.testing.assert_allclose(b.follower, a.follower, atol=1e-6)
    assert not list((tmp_path / "out").glob("*.tmp"))


def test_rows_in_any_order_and_leader_only(tmp_path):
    table = _small_table().sample(frac=1.0, random_state=0).drop(columns=FOLLOWER + ["split"])
    dataset = read_tidy(_csv(tmp_path, table), LEADER, rate_hz=25.0)
    first_seen = list(dict.fromkeys(table["demo_id"]))
    assert [d.source_id for d in dataset] == first_seen
    assert sorted(d.interaction for d in dataset) == ["hand_wave", "rocket_fist_bump"]
    for demo in dataset:
        assert demo.follower is None and demo.split is None and demo.rate_hz == 25.0
        np.testing.assert_allclose(demo.leader[:, 0], 0.1 * np.arange(4))


def test_interaction_indices_in_the_file_are_accepted(tmp_path):
    # docs/data.md: the indices 0-3 are aliases; a CSV holds them as text ("3").
    table = _small_table()
    table["interaction"] = table["demo_id"].map({"a": "3", "b": "0"})
    dataset = read_tidy(_csv(tmp_path, table), LEADER, FOLLOWER, rate_hz=30.0)
    assert [d.interaction for d in dataset] == ["parachute_fist_bump", "hand_wave"]
    table["interaction"] = "4"
    with pytest.raises(ValueError, match="line 2: .*unknown interaction '4'"):
        read_tidy(_csv(tmp_path, table, "four.csv"), LEADER, FOLLOWER, rate_hz=30.0)


def test_a_byte_order_mark_is_not_part_of_the_first_column(tmp_path):
    # Spreadsheet programs save "CSV UTF-8" with a BOM before the header.
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _small_table().to_csv(index=False).encode())
    dataset = read_tidy(path, LEADER, FOLLOWER, rate_hz=30.0)
    assert [d.source_id for d in dataset] == ["a", "b"]


def test_example_file_is_readable():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "tidy" / "interactions.csv"
    header = path.read_text().split("\n", 1)[0].split(",")
    leader = [c for c in header if c.startswith("leader_")]
    follower = [c for c in header if c.startswith("follower_")]
    dataset = read_tidy(path, leader, follower, rate_hz=30.0)
    assert len(dataset.interactions) == 4
    assert {d.split for d in dataset} == {"train", "test"}


def test_example_file_is_what_the_script_writes(tmp_path):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "examples" / "tidy" / "make_example.py"
    spec = importlib.util.spec_from_file_location("make_example", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.main(tmp_path / "interactions.csv")
    assert written.read_text() == script.with_name("interactions.csv").read_text()


def _error(tmp_path, table_or_text, match, leader=LEADER, follower=FOLLOWER):
    path = tmp_path / "bad.csv"
    if isinstance(table_or_text, str):
        path.write_text(table_or_text)
    else:
        table_or_text.to_csv(path, index=False)
    with pytest.raises(ValueError, match=match):
        read_tidy(path, leader, follower, rate_hz=30.0)


def test_unknown_and_missing_columns(tmp_path):
    table = _small_table()
    _error(tmp_path, table.assign(extra=1.0), r"unknown columns \['extra'\]")
    _error(tmp_path, table.drop(columns=["frame"]), r"missing required columns \['frame'\]")
    _error(tmp_path, table.drop(columns=[LEADER[0]]), r"missing required columns \['leader_right")


def test_ignored_columns_allow_leader_only_reading_and_are_checked(tmp_path):
    path = tmp_path / "both.csv"
    _small_table().to_csv(path, index=False)
    _error(tmp_path, _small_table(), r"unknown columns \['follower_", follower=[])
    dataset = read_tidy(path, LEADER, [], rate_hz=30.0, ignore=FOLLOWER)
    assert all(demo.follower is None for demo in dataset)
    assert dataset.demos[0].leader.shape[1] == len(LEADER)
    with pytest.raises(ValueError, match=r"ignore names columns \['nope'\] that the file lacks"):
        read_tidy(path, LEADER, [], rate_hz=30.0, ignore=["nope"])
    with pytest.raises(ValueError, match="ignore names columns .* leader or follower"):
        read_tidy(path, LEADER, FOLLOWER, rate_hz=30.0, ignore=FOLLOWER[:1])


def test_non_numeric_and_nan_values_name_the_line(tmp_path):
    table = _small_table().astype({LEADER[1]: object})
    table.loc[5, LEADER[1]] = "abc"
    _error(tmp_path, table, r"bad\.csv line 7: non-numeric value 'abc' in column 'leader_right_wri")
    table = _small_table()
    table.loc[2, FOLLOWER[0]] = np.nan
    _error(tmp_path, table, r"line 4: missing value in column 'follower_right_wrist_x'")
    table = _small_table().astype({LEADER[0]: object})
    table.loc[3, LEADER[0]] = "inf"
    _error(tmp_path, table, r"line 5: non-finite value")


def test_duplicate_and_non_contiguous_frames(tmp_path):
    table = _small_table()
    table.loc[3, "frame"] = 2
    _error(tmp_path, table, r"line 5: duplicate row for demo_id 'a' frame 2 \(first at line 4\)")
    table = _small_table()
    table.loc[3, "frame"] = 7
    _error(tmp_path, table, r"line 5: demo 'a' frames are not contiguous from 0: found frame 7")
    table = _small_table()
    table = table.astype({"frame": float})
    table.loc[2, "frame"] = 1.5
    _error(tmp_path, table, r"line 4: frame 1.5 is not an integer")


def test_labels_that_do_not_match(tmp_path):
    table = _small_table()
    table.loc[2, "interaction"] = "handshake"
    _error(tmp_path, table, r"line 4: demo 'a' has interaction 'handshake' but 'wave'")
    table = _small_table()
    table.loc[6, "split"] = "test"
    _error(tmp_path, table, r"line 8: demo 'b' has split 'test' but 'train'")
    table = _small_table()
    table["interaction"] = "clap"
    _error(tmp_path, table, r"line 2: demo 'a': unknown interaction 'clap'")
    table = _small_table()
    table["split"] = "validation"
    _error(tmp_path, table, r"line 2: demo 'a' split 'validation'")


def test_wrong_field_count_and_truncated_last_line(tmp_path):
    text = _small_table().to_csv(index=False)
    lines = text.strip("\n").split("\n")
    lines[3] += ",9.9"
    _error(tmp_path, "\n".join(lines) + "\n", r"line 4: 11 fields; the header has 10$")
    truncated = text.rstrip("\n")
    truncated = truncated[: truncated.rindex(",")]
    _error(tmp_path, truncated, r"line 9: 9 fields; the header has 10 \(truncated last line")


def test_short_demo_and_bad_config(tmp_path):
    path = _csv(tmp_path, _small_table(3))
    with pytest.raises(ValueError, match=r"demo 'a' has 3 frames; min_length=5"):
        read_tidy(path, LEADER, FOLLOWER, rate_hz=30.0, min_length=5)
    with pytest.raises(ValueError, match="both leader and follower"):
        read_tidy(path, LEADER, LEADER[:1], rate_hz=30.0)
    with pytest.raises(ValueError, match=r"tidy file not found: .*nope\.csv"):
        read_tidy(tmp_path / "nope.csv", LEADER, rate_hz=30.0)


def test_parquet_without_engine_is_a_clear_error(tmp_path):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        path = tmp_path / "data.parquet"
        path.write_bytes(b"PAR1")
        with pytest.raises(ValueError, match="Parquet needs pyarrow or fastparquet"):
            read_tidy(path, LEADER, rate_hz=30.0)
    else:
        path = tmp_path / "data.parquet"
        _small_table().to_parquet(path)
        dataset = read_tidy(path, LEADER, FOLLOWER, rate_hz=30.0)
        assert len(dataset) == 2


# --- issue 12: a linear reader, encodings ------------------------------------------------

def _many_demos(tmp_path, n_demos=300, n_frames=3, shuffle=True):
    rows = []
    for d in range(n_demos):
        for frame in range(n_frames):
            rows.append({"demo_id": f"d{d:04d}", "interaction": ("wave", "rocket")[d % 2],
                         "split": ("train", "test", "")[d % 3], "frame": frame,
                         **{c: d + 0.1 * frame + i for i, c in enumerate(LEADER + FOLLOWER)}})
    table = pd.DataFrame(rows)
    if shuffle:
        table = table.sample(frac=1.0, random_state=0)
    return _csv(tmp_path, table)


def test_reader_does_not_scan_the_table_once_per_demo(tmp_path, monkeypatch):
    """2 M rows / 8000 demos took 570 s: one full ``flatnonzero`` scan per demo. Count the
    full-table scans of a 300-demo file (no timing): a bounded number, not one per demo."""
    path = _many_demos(tmp_path)
    n_rows = 300 * 3
    scans = []
    real = np.flatnonzero

    def counting(a):
        if np.size(a) == n_rows:
            scans.append(1)
        return real(a)

    monkeypatch.setattr(np, "flatnonzero", counting)
    dataset = read_tidy(path, LEADER, FOLLOWER)
    assert len(dataset) == 300
    assert len(scans) < 10


def test_fast_and_strict_readers_agree(tmp_path, monkeypatch):
    from hsmm_study.data import tidy

    path = _many_demos(tmp_path, n_demos=12, n_frames=5)
    fast = read_tidy(path, LEADER, FOLLOWER)
    monkeypatch.setattr(tidy, "_read_csv_fast", lambda *args: None)
    strict = read_tidy(path, LEADER, FOLLOWER)
    assert [d.source_id for d in fast] == [d.source_id for d in strict] == [
        f"d{i:04d}" for i in pd.read_csv(path)["demo_id"].str[1:].astype(int).unique()]
    for a, b in zip(fast, strict, strict=True):
        assert (a.interaction, a.split) == (b.interaction, b.split)
        np.testing.assert_array_equal(a.leader, b.leader)
        np.testing.assert_array_equal(a.follower, b.follower)


def test_demo_ids_stay_text(tmp_path):
    table = _small_table().assign(demo_id=lambda t: t["demo_id"].map({"a": "007", "b": "8"}))
    dataset = read_tidy(_csv(tmp_path, table), LEADER, FOLLOWER)
    assert [d.source_id for d in dataset] == ["007", "8"]


@pytest.mark.parametrize("encoding, hint", [("latin-1", "dataset.encoding=latin-1"),
                                            ("utf-16", "dataset.encoding=utf-16")])
def test_other_encodings_name_the_file_line_and_option(tmp_path, encoding, hint):
    table = _small_table().assign(interaction="wave")
    table.loc[5, "demo_id"] = "b\u00e9"  # é: one byte in Latin-1, not valid UTF-8
    table.loc[table["demo_id"] == "b", "demo_id"] = "b\u00e9"
    path = tmp_path / "data.csv"
    path.write_bytes(table.to_csv(index=False).encode(encoding))
    with pytest.raises(ValueError, match=re.escape(hint)) as error:
        read_tidy(path, LEADER, FOLLOWER)
    assert str(path) in str(error.value) and " line " in str(error.value)
    if encoding == "latin-1":
        assert f"{path} line 6:" in str(error.value)
    dataset = read_tidy(path, LEADER, FOLLOWER, encoding=encoding)
    assert [d.source_id for d in dataset] == ["a", "b\u00e9"]
