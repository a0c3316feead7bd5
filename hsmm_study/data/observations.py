"""A dataset's model observations, split into train and test and grouped by interaction.

:class:`Observations` is the one observation type every experiment and the simulation
train on: :func:`build_observations` runs the feature pipeline
(:mod:`hsmm_study.data.features`) over each interaction's training and test demonstrations;
:func:`feature_spec` turns the ``features`` config into a
:class:`~hsmm_study.data.features.FeatureSpec`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hsmm_study.data import features
from hsmm_study.data.core import Dataset, Demonstration

logger = logging.getLogger(__name__)

#: The joint the features use when the config names none and the data has it (the
#: method's right wrist).
DEFAULT_JOINT = "right_wrist"


@dataclass(frozen=True)
class Observations:
    """Model observations of a dataset, split and grouped by interaction.

    Each sequence is (T, d): the leader block ``leader_dims`` then the follower block
    ``follower_dims``. ``follower_position_dims`` index the follower block's positions
    (the follower block may also hold velocities). ``train_demos[name][i]`` is the
    demonstration of ``train[name][i]``.
    """

    train: dict[str, list[np.ndarray]]
    test: dict[str, list[np.ndarray]]
    train_demos: dict[str, list[Demonstration]]
    leader_dims: np.ndarray
    follower_dims: np.ndarray
    follower_position_dims: np.ndarray
    columns: tuple[str, ...]

    @property
    def interactions(self) -> list[str]:
        return list(self.train)

    @property
    def has_follower(self) -> bool:
        return self.follower_dims.size > 0

    @property
    def follower_columns(self) -> tuple[str, ...]:
        return tuple(self.columns[i] for i in self.follower_dims)

    @functools.cached_property
    def feature_variance(self) -> np.ndarray:
        """Variance (d,) of each observation dim over every training sequence of every
        interaction: the scale of ``model.reg_scale=data``, shared by all models of a run."""
        return np.concatenate([s for seqs in self.train.values() for s in seqs]).var(axis=0)


def _joints(requested, columns: Sequence[str], role: str) -> tuple[str, ...]:
    if requested is not None:
        return tuple(requested)
    if all(f"{DEFAULT_JOINT}_{axis}" in columns for axis in "xyz"):
        return (DEFAULT_JOINT,)
    logger.info("features.%s_joints=None and no %s columns: using every %s column %s",
                role, DEFAULT_JOINT, role, list(columns))
    return tuple(columns)


def feature_spec(features_cfg, dataset: Dataset, velocity: bool = True) -> features.FeatureSpec:
    """The ``features`` config (``hsmm_study.config.FeaturesConfig``) as a FeatureSpec for
    ``dataset``: unset joints are :data:`DEFAULT_JOINT` when the data has it, else every
    column; ``velocity_units`` (per frame or per second, from each demo's ``rate_hz``)."""
    first = dataset.demos[0]
    follower = () if first.follower is None else _joints(
        features_cfg.follower_joints, first.follower_columns, "follower")
    n_steps = features_cfg.n_steps
    return features.FeatureSpec(
        leader_joints=_joints(features_cfg.leader_joints, first.leader_columns, "leader"),
        follower_joints=follower, use_velocity=velocity,
        n_steps=None if n_steps is None else int(n_steps),
        velocity_units=str(features_cfg.velocity_units),
    )


def build_observations(dataset: Dataset, spec: features.FeatureSpec) -> Observations:
    """Split ``dataset`` into train/test per interaction and build model observations."""
    unsplit = [d.source_id for d in dataset.demos if d.split not in ("train", "test")]
    if unsplit:
        raise ValueError(
            f"dataset {dataset.name!r}: {len(unsplit)} demos have no train/test split "
            f"(first {unsplit[0]!r}); choose a split in the dataset config"
        )
    groups = dataset.by_interaction()
    train_demos = {n: [d for d in demos if d.split == "train"] for n, demos in groups.items()}
    test_demos = {n: [d for d in demos if d.split == "test"] for n, demos in groups.items()}
    lacking = sorted(n for n in train_demos if not train_demos[n] or not test_demos[n])
    if lacking:
        raise ValueError(
            f"dataset {dataset.name!r}: interactions {lacking} lack train or test "
            "demonstrations; every interaction needs both"
        )
    if not train_demos:
        raise ValueError(f"dataset {dataset.name!r} has no demonstrations")
    train, test, layout = {}, {}, None
    for name in train_demos:
        built = features.feature_sequences(train_demos[name], spec)
        train[name] = built.X_list
        test[name] = features.feature_sequences(test_demos[name], spec).X_list
        layout = layout or built
    follower_names = [layout.columns[i] for i in layout.follower_dims]
    positions = [i for i, c in enumerate(follower_names) if not c.endswith("_vel")]
    return Observations(
        train=train, test=test, train_demos=train_demos,
        leader_dims=np.asarray(layout.leader_dims, dtype=np.intp),
        follower_dims=np.asarray(layout.follower_dims, dtype=np.intp),
        follower_position_dims=np.asarray(positions, dtype=np.intp),
        columns=tuple(layout.columns),
    )


def select_interactions(obs: Observations, names: Sequence[str] | None) -> Observations:
    """``obs`` restricted to ``names`` (None keeps all); ``ValueError`` for absent names."""
    if names is None:
        return obs
    absent = [n for n in names if n not in obs.train]
    if absent:
        raise ValueError(f"interactions {absent} are not in the dataset; found {obs.interactions}")
    return dataclasses.replace(
        obs, train={n: obs.train[n] for n in names}, test={n: obs.test[n] for n in names},
        train_demos={n: obs.train_demos[n] for n in names},
    )


def check_lengths(obs: Observations, n_states_of: Callable[[str], int]) -> None:
    """``ValueError`` naming the demo when a training sequence is shorter than its
    interaction's number of states ``n_states_of(name)`` (checked before any fit; k-bins
    needs one frame per state)."""
    for name, sequences in obs.train.items():
        n_states = n_states_of(name)
        for demo, sequence in zip(obs.train_demos[name], sequences, strict=True):
            if len(sequence) < n_states:
                raise ValueError(
                    f"{name}: demo {demo.source_id!r} has {len(sequence)} frames; "
                    f"n_states={n_states} needs at least {n_states}"
                )


def draw_batch(obs: Observations, interaction: str, size: int,
               rng: np.random.Generator) -> list[int]:
    """Indices into ``obs.train[interaction]`` of a random batch of ``size`` demos (all when
    fewer), drawn by :func:`hsmm_study.data.features.sample_batch`."""
    demos = obs.train_demos[interaction]
    position = {id(d): i for i, d in enumerate(demos)}
    return [position[id(d)] for d in features.sample_batch(demos, size, random_state=rng)]


def batch_sequences(obs: Observations, interaction: str, indices: Sequence[int]):
    """The training sequences of ``interaction`` at ``indices``."""
    return [obs.train[interaction][i] for i in indices]
