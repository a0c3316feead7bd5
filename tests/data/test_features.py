import logging

import numpy as np
import pytest

from hsmm_study.config import FeaturesConfig
from hsmm_study.data import pepper
from hsmm_study.data.core import Dataset
from hsmm_study.data.features import (
    FeatureSpec,
    feature_sequences,
    filter_dataset_glitches,
    filter_glitches,
    joint_indices,
    resample,
    sample_batch,
    select_joints,
    split_per_interaction,
    velocities,
    with_velocity,
)
from hsmm_study.data.observations import feature_spec
from hsmm_study.data.synthetic import generate_synthetic
from tests.data.test_core import make_demo

COLUMNS = ("right_shoulder_x", "right_shoulder_y", "right_shoulder_z",
           "right_elbow_x", "right_elbow_y", "right_elbow_z",
           "right_wrist_x", "right_wrist_y", "right_wrist_z")  # fmt: skip


@pytest.fixture(scope="module")
def dataset():
    return generate_synthetic(n_demos_per_interaction=5, random_state=11)


def test_select_joints_by_joint_and_by_column(rng):
    values = rng.normal(size=(4, 9))
    wrist, names = select_joints(values, COLUMNS, ["right_wrist"])
    np.testing.assert_array_equal(wrist, values[:, 6:9])
    assert names == COLUMNS[6:]
    index = joint_indices(COLUMNS, ("right_elbow_z", "right_shoulder"))
    np.testing.assert_array_equal(index, [5, 0, 1, 2])
    with pytest.raises(ValueError, match="joint 'left_wrist' not found"):
        select_joints(values, COLUMNS, ["left_wrist"])


def test_resample_keeps_ends_and_linear_signals():
    t = np.linspace(0, 1, 37)
    values = np.column_stack([3 * t + 1, -t])
    out = resample(values, 250)
    assert out.shape == (250, 2)
    np.testing.assert_allclose(out[[0, -1]], values[[0, -1]])
    np.testing.assert_allclose(out[:, 0], 3 * np.linspace(0, 1, 250) + 1, atol=1e-12)
    with pytest.raises(ValueError, match="n_steps"):
        resample(values, 1)


def test_velocities_first_frame_repeated(rng):
    values = rng.normal(size=(6, 3))
    v = velocities(values)
    np.testing.assert_array_equal(v[0], 0.0)
    np.testing.assert_allclose(v[1:], values[1:] - values[:-1])
    np.testing.assert_allclose(np.cumsum(v, axis=0) + values[0], values, atol=1e-12)
    both, names = with_velocity(values, ("a", "b", "c"))
    assert both.shape == (6, 6) and names[3:] == ("a_vel", "b_vel", "c_vel")


def test_build_observations_dims_and_columns(dataset):
    spec = FeatureSpec(("right_wrist",), ("right_shoulder", "right_elbow", "right_wrist"), True, 50)
    obs = feature_sequences(dataset, spec)
    assert len(obs.X_list) == len(dataset)
    assert all(x.shape == (50, 24) for x in obs.X_list)
    np.testing.assert_array_equal(obs.leader_dims, np.arange(6))
    np.testing.assert_array_equal(obs.follower_dims, np.arange(6, 24))
    assert (
        obs.columns[0] == "leader_right_wrist_x" and obs.columns[6] == "follower_right_shoulder_x"
    )
    demo = dataset[0]
    np.testing.assert_allclose(obs.X_list[0][:, :3], resample(demo.leader[:, 6:9], 50))
    np.testing.assert_allclose(obs.X_list[0][:, 3:6], velocities(obs.X_list[0][:, :3]))
    np.testing.assert_array_equal(obs.lengths, 50)


def test_build_observations_without_resampling_or_velocity(dataset):
    obs = feature_sequences(dataset, FeatureSpec(use_velocity=False))
    for x, demo in zip(obs.X_list, dataset, strict=True):
        np.testing.assert_array_equal(x, np.hstack([demo.leader[:, 6:9], demo.follower[:, 6:9]]))


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_build_observations_pepper_angles_and_leader_only(dataset):
    obs = feature_sequences(dataset, FeatureSpec(follower_joints="pepper_angles"))
    assert obs.columns[6:10] == tuple(f"follower_{j}" for j in pepper.RIGHT_ARM_JOINTS)
    angles = np.vstack([x[:, 6:10] for x in obs.X_list])
    assert np.all(angles >= pepper.RIGHT_ARM_LIMITS[:, 0]) and np.all(
        angles <= pepper.RIGHT_ARM_LIMITS[:, 1]
    )
    lead = feature_sequences(dataset, FeatureSpec(follower_joints=()))
    assert lead.follower_dims.size == 0 and lead.X_list[0].shape[1] == 6


def test_build_observations_needs_follower():
    demo = make_demo().replace(follower=None, follower_columns=())
    with pytest.raises(ValueError, match="has no follower"):
        feature_sequences([demo], FeatureSpec())
    with pytest.raises(ValueError, match="at least one demonstration"):
        feature_sequences([], FeatureSpec())


def test_split_first_80_percent_per_interaction(dataset):
    train, test = split_per_interaction(dataset)
    by_name = dataset.by_interaction()
    for name, demos in by_name.items():
        ids = [d.source_id for d in demos]
        train_ids = [d.source_id for d in train if d.interaction == name]
        assert train_ids == ids[: int(np.floor(0.8 * len(ids)))]
    assert {d.split for d in train} == {"train"} and {d.split for d in test} == {"test"}
    assert len(train) + len(test) == len(dataset)


def test_random_split_is_seeded(dataset):
    def ids(demos):
        return [d.source_id for d in demos]

    a, test_a = split_per_interaction(dataset, random_state=5)
    b, _ = split_per_interaction(dataset, random_state=5)
    assert ids(a) == ids(b)
    assert sorted(ids(a) + ids(test_a)) == sorted(d.source_id for d in dataset)
    first, _ = split_per_interaction(dataset)
    shuffled = [set(ids(split_per_interaction(dataset, random_state=s)[0])) for s in range(10)]
    assert any(train != set(ids(first)) for train in shuffled)


def test_sample_batch(dataset, caplog):
    batch = sample_batch(dataset, k=3, random_state=0)
    assert len(batch) == 3 * len(dataset.interactions)
    for name in dataset.interactions:
        ids = [d.source_id for d in batch if d.interaction == name]
        assert len(set(ids)) == 3
    again = sample_batch(dataset, k=3, random_state=0)
    assert [d.source_id for d in batch] == [d.source_id for d in again]
    with caplog.at_level(logging.INFO, logger="hsmm_study.data.features"):
        everything = sample_batch(dataset, k=15, random_state=0)
    assert len(everything) == len(dataset)
    assert "fewer than k=15" in caplog.text


def test_filter_glitches_replaces_spikes_only(rng):
    t = np.linspace(0, 1, 60)
    values = np.column_stack([np.zeros((60, 6)), np.sin(t), np.cos(t), t])
    glitched = values.copy()
    glitched[20, 6:9] += [0.5, 0.0, 0.0]
    glitched[40:42, 6:9] -= 0.6
    result = filter_glitches(glitched, COLUMNS, max_jump=0.2)
    assert result.n_frames == 3
    np.testing.assert_allclose(result.values, values, atol=1e-3)
    clean = filter_glitches(values, COLUMNS)
    assert clean.n_frames == 0
    np.testing.assert_array_equal(clean.values, values)


def test_filter_dataset_glitches_counts(dataset, caplog):
    demo = dataset[0]
    leader = demo.leader.copy()
    leader[10, 6] += 1.0
    broken = Dataset("toy", [demo.replace(leader=leader), dataset[1]])
    with caplog.at_level(logging.INFO, logger="hsmm_study.data.features"):
        filtered, count = filter_dataset_glitches(broken)
    assert count == 1
    assert "replaced 1 frames in 1 of 2" in caplog.text
    assert np.abs(filtered[0].leader[10, 6] - demo.leader[10, 6]) < 0.05


def test_per_second_velocities_use_each_demos_rate(rng):
    """Velocities per second are the per-frame change times the demo's own rate (also for
    the follower), and the config key reaches the FeatureSpec."""
    demos = [make_demo().replace(rate_hz=rate) for rate in (10.0, 29.4)]
    per_frame = feature_sequences(demos, FeatureSpec())
    per_second = feature_sequences(demos, FeatureSpec(velocity_units="per_second"))
    for rate, a, b in zip((10.0, 29.4), per_frame.X_list, per_second.X_list, strict=True):
        assert not np.array_equal(a, b)
        np.testing.assert_array_equal(b[:, [0, 1, 2, 6, 7, 8]], a[:, [0, 1, 2, 6, 7, 8]])
        np.testing.assert_allclose(b[:, [3, 4, 5, 9, 10, 11]],
                                   rate * a[:, [3, 4, 5, 9, 10, 11]], rtol=1e-12)
    dataset = Dataset("two", tuple(demos))
    spec = feature_spec(FeaturesConfig(velocity_units="per_second"), dataset)
    assert spec.velocity_units == "per_second"
    assert feature_spec(FeaturesConfig(), dataset).velocity_units == "per_frame"
    with pytest.raises(ValueError, match="rate_hz must be a positive number, found 0"):
        with_velocity(rng.normal(size=(3, 2)), ("a", "b"), rate_hz=0)
