import numpy as np
import pytest

from hsmm_study.data.core import INTERACTIONS
from hsmm_study.data.retarget import retarget_right_arm_detailed
from hsmm_study.data.synthetic import SEGMENT_NAMES, generate_synthetic, synthetic_demo


@pytest.fixture(scope="module")
def dataset():
    return generate_synthetic(n_demos_per_interaction=6, random_state=7)


def test_same_seed_same_data_other_seed_other_data(dataset):
    again = generate_synthetic(n_demos_per_interaction=6, random_state=7)
    other = generate_synthetic(n_demos_per_interaction=6, random_state=8)
    for a, b in zip(dataset, again, strict=True):
        np.testing.assert_array_equal(a.leader, b.leader)
        np.testing.assert_array_equal(a.follower, b.follower)
    assert not np.array_equal(dataset[0].leader[:10], other[0].leader[:10])


def test_subset_of_interactions_keeps_their_demos(dataset):
    subset = generate_synthetic(6, interactions=["rocket"], random_state=7)
    full = dataset.by_interaction()["rocket_fist_bump"]
    assert subset.interactions == ("rocket_fist_bump",)
    for a, b in zip(subset, full, strict=True):
        np.testing.assert_array_equal(a.leader, b.leader)


def test_shapes_columns_splits(dataset):
    assert dataset.interactions == INTERACTIONS
    counts = dataset.counts()
    for name in INTERACTIONS:
        n_train = int(np.floor(0.8 * 6))
        assert counts[(name, "train")] == n_train and counts[(name, "test")] == 6 - n_train
    for demo in dataset:
        assert demo.leader.shape == demo.follower.shape == (demo.n_frames, 9)
        assert demo.leader_columns[6:] == ("right_wrist_x", "right_wrist_y", "right_wrist_z")


def test_segments_are_ordered_phases(dataset):
    for demo in dataset:
        names = SEGMENT_NAMES[demo.interaction]
        assert np.all(np.diff(demo.segments) >= 0)
        np.testing.assert_array_equal(np.unique(demo.segments), np.arange(len(names)))
    assert dataset.metadata["segment_names"] == SEGMENT_NAMES


def test_demos_vary_in_length_and_body_size(dataset):
    for demos in dataset.by_interaction().values():
        lengths = {d.n_frames for d in demos}
        assert len(lengths) > 1
        upper = [
            np.median(np.linalg.norm(d.leader[:, 3:6] - d.leader[:, :3], axis=1)) for d in demos
        ]
        assert np.ptp(upper) > 0.01


def _wrist_range(demo, phase):
    wrist = demo.leader[demo.segments == SEGMENT_NAMES[demo.interaction].index(phase), 6:9]
    return np.ptp(wrist, axis=0)


def test_wave_is_sideways_and_handshake_up_down(dataset):
    groups = dataset.by_interaction()
    for demo in groups["hand_wave"]:
        spread = _wrist_range(demo, "wave")
        assert spread[1] > spread[2]  # y (sideways) spread exceeds z
    for demo in groups["handshake"]:
        spread = _wrist_range(demo, "shake")
        assert spread[2] > spread[1]  # z (up-down) spread exceeds y


def test_fist_bump_heights(dataset):
    groups = dataset.by_interaction()
    rocket_bump = [d.leader[d.segments == 2, 8].mean() for d in groups["rocket_fist_bump"]]
    parachute_bump = [d.leader[d.segments == 2, 8].mean() for d in groups["parachute_fist_bump"]]
    assert max(rocket_bump) < min(parachute_bump)
    for demo in groups["rocket_fist_bump"]:
        up = demo.leader[demo.segments == SEGMENT_NAMES[demo.interaction].index("up_together"), 8]
        assert up[-1] > up[0] + 0.1  # moves up together after the bump


def test_starts_and_ends_at_rest(dataset):
    for demo in dataset:
        start, end = demo.leader[0, 6:9], demo.leader[-1, 6:9]
        assert np.linalg.norm(start - end) < 0.15
        assert start[2] < -0.3  # wrist hanging below the shoulder


def test_follower_lags_leader():
    demo = synthetic_demo("rocket_fist_bump", noise_std=0.0, max_lag_frames=6, random_state=3)
    lead, follow = demo.leader[:, 8], demo.follower[:, 8]
    lead, follow = lead - lead.mean(), follow - follow.mean()
    lags = np.arange(-10, 11)
    corr = [np.dot(lead[10:-10], np.roll(follow, -lag)[10:-10]) for lag in lags]
    assert lags[int(np.argmax(corr))] > 0


def test_noise_std_zero_is_smooth_and_inside_pepper_limits():
    demo = synthetic_demo("parachute_fist_bump", noise_std=0.0, random_state=1)
    assert np.abs(np.diff(demo.leader, axis=0)).max() < 0.1
    retargeted = retarget_right_arm_detailed(demo.follower)
    assert retargeted.at_limit.mean() < 0.1  # fewer than 10 % of the angles clipped
    assert retargeted.reached.mean() > 0.95  # and the palm still reached


def test_invalid_arguments():
    with pytest.raises(ValueError, match="n_demos_per_interaction"):
        generate_synthetic(0)
    with pytest.raises(ValueError, match="unknown interaction"):
        generate_synthetic(2, interactions=["clap"])
    with pytest.raises(ValueError, match="noise_std"):
        synthetic_demo("handshake", noise_std=-1.0)
