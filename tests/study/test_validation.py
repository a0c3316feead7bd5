"""Validation of the questionnaire CSVs: every problem reported at once, with file and line."""

from pathlib import Path

import pandas as pd
import pytest

from hsmm_study.study.simulate import simulate_study
from hsmm_study.study.validation import load_study, validate_study

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def tables():
    study = simulate_study(4, n_trials=2, items=("fun", "pleasantness"), n_excluded=1,
                           random_state=7)
    return {name: frame.astype(str) for name, frame in study._asdict().items()}


def write(tmp_path, tables):
    paths = {}
    for name, frame in tables.items():
        paths[name] = tmp_path / f"{name}.csv"
        frame.to_csv(paths[name], index=False)
    return paths


def load(tmp_path, tables, **design):
    paths = write(tmp_path, tables)
    return load_study(paths["ratings"], paths.get("repeat"), paths.get("participants"), **design)


def problems_of(excinfo) -> list[str]:
    return [line.strip() for line in str(excinfo.value).splitlines()[1:]]


def test_valid_study_loads_and_excludes(tmp_path, tables):
    study = load(tmp_path, tables)
    assert study.excluded == ("P05",)
    assert "P05" not in set(study.ratings["participant"])
    assert "P05" not in set(study.repeat["participant"])
    assert list(study.participants["participant"]) == ["P01", "P02", "P03", "P04"]
    assert study.conditions == ("hsmm", "hard_coded")
    assert study.items == ("fun", "pleasantness")
    assert study.trials == (1, 2)
    assert len(study.ratings) == 4 * 2 * 2 * 2
    assert study.ratings["rating"].dtype.kind == "i"
    assert study.repeat["would_repeat"].dtype == bool


def test_excluded_participant_with_incomplete_data_is_not_an_error(tmp_path, tables):
    ratings = tables["ratings"]
    # the excluded participant broke off after trial 1 (simulate_study does this)
    assert set(ratings.loc[ratings["participant"] == "P05", "trial"]) == {"1"}
    load(tmp_path, tables)


def test_out_of_scale_and_non_integer_ratings(tmp_path, tables):
    ratings = tables["ratings"]
    ratings.loc[3, "rating"] = "8"
    ratings.loc[5, "rating"] = "4.5"
    ratings.loc[6, "rating"] = "abc"
    ratings.loc[7, "rating"] = "0"
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    problems = problems_of(excinfo)
    assert len(problems) == 4
    text = str(excinfo.value)
    assert "ratings.csv line 5: rating '8' is outside the scale 1..7" in text
    assert "line 7: rating '4.5' is not an integer" in text
    assert "line 8: rating 'abc' is not an integer" in text
    assert "line 9: rating '0' is outside the scale 1..7" in text


def test_five_point_scale(tmp_path, tables):
    ratings = tables["ratings"]
    ratings["rating"] = ((ratings["rating"].astype(int) - 1) % 5 + 1).astype(str)
    study = load(tmp_path, tables, scale_min=1, scale_max=5)
    assert study.ratings["rating"].between(1, 5).all()
    ratings.loc[0, "rating"] = "6"
    with pytest.raises(ValueError, match=r"line 2: rating '6' is outside the scale 1\.\.5"):
        load(tmp_path, tables, scale_min=1, scale_max=5)


def test_integral_float_is_accepted(tmp_path, tables):
    tables["ratings"].loc[0, "rating"] = "4.0"
    study = load(tmp_path, tables)
    assert study.ratings["rating"].dtype.kind == "i"


def test_unknown_condition_item_and_trial(tmp_path, tables):
    ratings = tables["ratings"]
    ratings.loc[0, "condition"] = "hsm"
    ratings.loc[1, "item"] = "funn"
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables, conditions=["hsmm", "hard_coded"], items=["fun", "pleasantness"],
             trials=[1])
    text = str(excinfo.value)
    assert "unknown condition 'hsm'" in text and "line(s) 2" in text
    assert "unknown item 'funn'" in text and "line(s) 3" in text
    assert "unknown trial '2' (expected one of [1])" in text
    # repeat.csv's trial 2 (its line 3: P01, hsmm, 2) is outside the design too
    assert "repeat.csv line 3: unknown trial '2' (expected one of [1])" in text
    # the cells the typos removed are reported as missing for that participant
    assert "participant 'P01' has no rating for condition='hsmm', trial=1, item='fun'" in text


def test_missing_cells_and_trials(tmp_path, tables):
    ratings = tables["ratings"]
    drop = ratings.index[(ratings["participant"] == "P02") & (ratings["condition"] == "hsmm")
                         & (ratings["trial"] == "2")]
    tables["ratings"] = ratings.drop(index=drop)
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    text = str(excinfo.value)
    assert "participant 'P02' has no rating for condition='hsmm', trial=2, item='fun'" in text
    assert "item='pleasantness'" in text


def test_participant_missing_a_condition(tmp_path, tables):
    ratings = tables["ratings"]
    tables["ratings"] = ratings[~((ratings["participant"] == "P03")
                                  & (ratings["condition"] == "hard_coded"))]
    with pytest.raises(ValueError, match="participant 'P03' has no rating for "
                                         "condition='hard_coded'"):
        load(tmp_path, tables)


def test_duplicate_rows(tmp_path, tables):
    ratings = tables["ratings"]
    tables["ratings"] = pd.concat([ratings, ratings.iloc[[2]]], ignore_index=True)
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    text = str(excinfo.value)
    last_line = len(tables["ratings"]) + 1
    assert "duplicate rows for participant='P01'" in text
    assert f"on lines 4, {last_line}" in text


def test_participants_in_one_file_not_another(tmp_path, tables):
    participants = tables["participants"]
    tables["participants"] = participants[participants["participant"] != "P02"]
    repeat = tables["repeat"]
    tables["repeat"] = repeat[repeat["participant"] != "P03"]
    extra = pd.DataFrame([{"participant": "P09", "included": "yes", "age": "30",
                           "gender": "male", "education": "master", "robot_experience": "3",
                           "attitude_humanoids": "4", "openness_physical": "5",
                           "extraversion": "2"}])
    tables["participants"] = pd.concat([tables["participants"], extra], ignore_index=True)
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    text = str(excinfo.value)
    assert "participant 'P02' is not in" in text and "participants.csv" in text
    assert "participant 'P03' of" in text and "has no answers" in text
    assert "included participant 'P09' has no ratings" in text


def test_repeat_file_problems(tmp_path, tables):
    repeat = tables["repeat"]
    repeat.loc[0, "would_repeat"] = "maybe"
    repeat.loc[1, "condition"] = "other"
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    text = str(excinfo.value)
    assert "repeat.csv line 2: would_repeat 'maybe' is not yes/no" in text
    assert "unknown condition 'other'" in text
    assert "participant 'P01' has no would_repeat answer for condition='hsmm', trial=2" in text


def test_all_problems_collected_at_once(tmp_path, tables):
    tables["ratings"].loc[0, "rating"] = "9"
    tables["ratings"].loc[1, "trial"] = "x"
    tables["repeat"].loc[0, "would_repeat"] = "perhaps"
    tables["participants"].loc[0, "included"] = "sometimes"
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, tables)
    text = str(excinfo.value)
    for expected in ("rating '9'", "trial 'x' is not a positive integer", "'perhaps'",
                     "included 'sometimes' is not yes/no"):
        assert expected in text
    assert text.startswith(f"{len(problems_of(excinfo))} problem(s)")


def test_missing_columns_and_files(tmp_path, tables):
    tables["ratings"] = tables["ratings"].drop(columns="item")
    with pytest.raises(ValueError, match=r"ratings\.csv line 1: missing column\(s\) \['item'\]"):
        load(tmp_path, tables)
    with pytest.raises(ValueError, match="nowhere.csv: file not found"):
        load_study(tmp_path / "nowhere.csv")


def test_more_than_one_interaction_per_participant(tmp_path, tables):
    tables["ratings"].loc[0, "interaction"] = "hand_wave"
    with pytest.raises(ValueError, match="participant 'P01' has more than one interaction"):
        load(tmp_path, tables)


def test_single_condition_is_rejected(tables):
    ratings = tables["ratings"]
    ratings = ratings[ratings["condition"] == "hsmm"]
    with pytest.raises(ValueError, match="needs at least two conditions"):
        validate_study(ratings)


def test_bad_scale_is_rejected(tables):
    with pytest.raises(ValueError, match="scale_min=5, scale_max=5"):
        validate_study(tables["ratings"], scale_min=5, scale_max=5)


def test_shipped_templates_are_valid():
    folder = REPO / "examples" / "study" / "templates"
    study = load_study(folder / "ratings.csv", folder / "repeat.csv",
                       folder / "participants.csv")
    assert study.excluded == ("P03",)
    assert study.participant_ids == ("P01", "P02")


def test_shipped_simulated_example_is_valid():
    folder = REPO / "examples" / "study" / "simulated"
    study = load_study(folder / "ratings.csv", folder / "repeat.csv",
                       folder / "participants.csv")
    assert len(study.participant_ids) == 14
    assert study.excluded == ("P15",)
    assert "SIMULATED" in (folder / "README.md").read_text()


def test_templates_shown_in_the_docs_are_the_shipped_ones():
    folder = REPO / "examples" / "study" / "templates"
    docs = (REPO / "docs" / "study.md").read_text()
    block = docs.split("Their first lines:")[1].split("```")[1]
    shown, current = {}, None
    for line in block.strip().splitlines():
        if line.startswith("# "):
            current = line.split()[1]
            shown[current] = []
        else:
            shown[current].append(line)
    assert set(shown) == {"ratings.csv", "repeat.csv", "participants.csv"}
    for name, lines in shown.items():
        shipped = (folder / name).read_text().splitlines()
        assert lines[0] == shipped[0]  # the header
        assert set(lines[1:]) <= set(shipped[1:]), name
    rows = len((folder / "ratings.csv").read_text().splitlines()) - 1
    assert f"# ratings.csv ({rows} rows" in block


def test_unparseable_participant_field_names_line_and_value(tmp_path, tables):
    """Issue 12: an age of 'twenty' turned age into categories without a word."""
    participants = tables["participants"].copy()
    assert "age" in participants.columns
    participants.loc[1, "age"] = "twenty"
    participants.loc[2, "age"] = "n/a"  # a documented missing-value token
    with pytest.raises(ValueError) as excinfo:
        load(tmp_path, {**tables, "participants": participants})
    (problem,) = problems_of(excinfo)
    assert problem.startswith(f"{tmp_path / 'participants.csv'} line 3: column 'age' holds "
                              "numbers, but 'twenty' is not a number")
    participants.loc[1, "age"] = "NA"
    study = load(tmp_path, {**tables, "participants": participants})
    ages = study.participants.set_index("participant")["age"]
    assert ages.dtype == float and ages.isna().sum() == 2


def test_other_encoding_names_the_file_and_line(tmp_path, tables):
    paths = write(tmp_path, tables)
    text = paths["ratings"].read_text().replace("fun", "f\u00fcn", 1)
    paths["ratings"].write_bytes(text.encode("latin-1"))
    with pytest.raises(ValueError) as excinfo:
        load_study(paths["ratings"], paths["repeat"], paths["participants"])
    (problem,) = problems_of(excinfo)
    assert problem.startswith(f"{paths['ratings']}")
    assert "line " in problem and "save it as UTF-8" in problem
