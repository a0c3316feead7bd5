import numpy as np
import pytest

from hsmm_study.data.core import (
    INTERACTIONS,
    Dataset,
    Demonstration,
    arm_columns,
    check_min_length,
    normalise_interaction,
)


def make_demo(n_frames=5, interaction="hand_wave", split="train", source_id="d0", rng=None):
    rng = np.random.default_rng(0) if rng is None else rng
    return Demonstration(
        leader=rng.normal(size=(n_frames, 9)),
        follower=rng.normal(size=(n_frames, 9)),
        interaction=interaction,
        split=split,
        rate_hz=30.0,
        source_id=source_id,
        leader_columns=arm_columns(),
        follower_columns=arm_columns(),
    )


@pytest.mark.parametrize(
    ("label", "expected"),
    [
        ("Waving", "hand_wave"),
        ("hand wave", "hand_wave"),
        ("hand_shake", "handshake"),
        ("Rocket", "rocket_fist_bump"),
        ("parachute-fist-bump", "parachute_fist_bump"),
        (0, "hand_wave"),
        (3.0, "parachute_fist_bump"),
        (np.float64(2.0), "rocket_fist_bump"),
        ("3", "parachute_fist_bump"),  # an index as read from a tidy CSV
        (" 1 ", "handshake"),
    ],
)
def test_normalise_interaction(label, expected):
    assert normalise_interaction(label) == expected


@pytest.mark.parametrize("label", ["clap", 4, 1.5, -1, "4", "-1", "1.5"])
def test_normalise_interaction_rejects_unknown(label):
    with pytest.raises(ValueError, match="interaction"):
        normalise_interaction(label)


def test_normalise_interaction_rejects_bool():
    with pytest.raises(TypeError):
        normalise_interaction(True)


def test_demonstration_is_frozen_and_read_only():
    demo = make_demo()
    with pytest.raises(AttributeError):
        demo.split = "test"
    with pytest.raises(ValueError):
        demo.leader[0, 0] = 1.0
    assert demo.n_frames == 5
    assert demo.interaction in INTERACTIONS


def test_demonstration_names_first_nan_row():
    leader = np.zeros((6, 9))
    leader[4, 2] = np.nan
    with pytest.raises(ValueError, match=r"demo 'bad-demo'.*row 4"):
        Demonstration(leader, None, "handshake", None, 30.0, "bad-demo", arm_columns())


def test_demonstration_rejects_unequal_lengths():
    with pytest.raises(ValueError, match="leader has 5 frames but follower has 4"):
        Demonstration(
            np.zeros((5, 9)),
            np.zeros((4, 9)),
            "handshake",
            None,
            30.0,
            "d",
            arm_columns(),
            arm_columns(),
        )


def test_demonstration_rejects_column_mismatch_and_bad_split():
    with pytest.raises(ValueError, match="leader_columns"):
        Demonstration(np.zeros((5, 9)), None, "handshake", None, 30.0, "d", ("a", "b"))
    with pytest.raises(ValueError, match="split"):
        Demonstration(np.zeros((5, 9)), None, "handshake", "val", 30.0, "d", arm_columns())
    with pytest.raises(ValueError, match="segments"):
        Demonstration(
            np.zeros((5, 9)),
            None,
            "handshake",
            None,
            30.0,
            "d",
            arm_columns(),
            segments=np.zeros(4, dtype=int),
        )


def test_leader_only_demo_is_valid():
    demo = Demonstration(np.zeros((3, 9)), None, "rocket", None, 30.0, "d", arm_columns())
    assert demo.follower is None and demo.follower_columns == ()


def test_dataset_helpers():
    rng = np.random.default_rng(1)
    demos = [
        make_demo(interaction="rocket", split="train", source_id="r0", rng=rng),
        make_demo(interaction="hand_wave", split="test", source_id="w0", rng=rng),
        make_demo(interaction="hand_wave", split="train", source_id="w1", rng=rng),
    ]
    dataset = Dataset("toy", demos)
    assert dataset.interactions == ("hand_wave", "rocket_fist_bump")
    groups = dataset.by_interaction()
    assert [d.source_id for d in groups["hand_wave"]] == ["w0", "w1"]
    train = dataset.split("train")
    assert [d.source_id for d in train] == ["r0", "w1"]
    assert train.name == "toy" and dataset.rate_hz == 30.0
    assert dataset.counts()[("hand_wave", "test")] == 1
    with pytest.raises(ValueError, match="split must be one of"):
        dataset.split("validation")


def test_check_min_length_names_demo():
    with pytest.raises(ValueError, match=r"demo 'short' has 3 frames; min_length=8"):
        check_min_length([make_demo(3, source_id="short")], 8, "here")
    check_min_length([make_demo(8, source_id="long")], 8, "here")  # exactly enough


def test_check_min_length_names_the_requirement_before_a_fit():
    demos = [make_demo(9, source_id="rocket-02"), make_demo(4, source_id="rocket-03")]
    with pytest.raises(ValueError, match=r"^train: demo 'rocket-03' has 4 frames; n_states=8 "
                                         r"needs at least 8$"):
        check_min_length(demos, 8, "train", reason="n_states=8")
