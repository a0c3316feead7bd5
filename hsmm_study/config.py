"""Structured-config schemas, registered in Hydra's ConfigStore.

Every YAML file under ``conf/`` extends one of these schemas, so an override of a key that
does not exist fails at composition, and ``hsmm-study`` prints that as one line naming
the valid keys. Values: a closed set of words is an ``enum.StrEnum``
field type (OmegaConf rejects another word at composition); a range is the field's metadata
(:func:`hsmm_study.config_rules.rule`), and :func:`hsmm_study.config_rules.validate_config`
is the one check of every schema-typed node's fields against theirs. ``conf/`` lives at the
top of the repository (beside ``hsmm_study/``) and is found relative to this package:
:data:`CONF_DIR`. The experiments' schemas are stored as ``schema/experiment/<name>``
(:data:`EXPERIMENT_SCHEMAS`, :data:`GROUP_EXPERIMENTS`); the experiment registry is
:mod:`hsmm_study.experiments.registry`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from hsmm_study.config_rules import (
    Range,
    fraction,
    probability,
    rule,
)
from hsmm_study.data.core import INTERACTIONS, VELOCITY_UNITS
from hsmm_study.data.registry import dataset_entries, register_dataset_schemas
from hsmm_study.interaction import CLASSIFIERS, MODEL_KINDS
from hsmm_study.models import DURATION_MODEL_NAMES, REG_SCALES, REG_SCHEDULES
from hsmm_study.sim.config import PepperTrialsConfig
from hsmm_study.study.config import StudyConfig

logger = logging.getLogger(__name__)

#: The Hydra config folder: ``conf/`` beside the package in the repository checkout.
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"

#: Number of states per interaction in the paper (the thesis reproduced here).
PAPER_STATES = {"hand_wave": 4, "handshake": 4, "rocket_fist_bump": 8, "parachute_fist_bump": 3}
APPROACHES = ("hsmm", "position_only", "single_model", "hmm", "mean_trajectory")


def _known_interactions(table, node, prefix) -> str | None:
    """A ``states_per_interaction`` key that names no interaction (it would be ignored)."""
    unknown = [key for key in table if key not in INTERACTIONS]
    if unknown:
        return (f"names no interaction: {', '.join(unknown)}; the interactions are "
                f"{', '.join(INTERACTIONS)}")
    return None


def _includes_hsmm(approaches, node, prefix) -> str | None:
    """The model comparison compares every approach with the HSMM."""
    if approaches and "hsmm" not in approaches:
        return (f"must include hsmm (every approach is compared with it), found "
                f"[{', '.join(map(str, approaches))}]")
    return None


def _two_dims(dims, node, prefix) -> str | None:
    if dims is not None and len(dims) != 2:
        return f"must list 2 follower dims (the ellipse plot's axes), found {dims}"
    return None


def words(name: str, values, doc: str) -> type[StrEnum]:
    """A StrEnum field type of the closed set ``values`` (member names equal the values), so
    a wrong word fails at composition; members equal, hash and JSON-encode like their
    strings, so configs and run ids read as plain words."""
    enum = StrEnum(name, [(v, v) for v in values], module=__name__)
    enum.__doc__ = doc
    return enum


# The words live with the floor that uses them; the config offers them as field types.
ModelKind = words("ModelKind", MODEL_KINDS, "A model kind (``hsmm`` | ``hmm``).")
RegScale = words("RegScale", REG_SCALES, "What ``reg`` is relative to.")
RegSchedule = words("RegSchedule", REG_SCHEDULES, "When ``reg`` is added.")
DurationModel = words("DurationModel", DURATION_MODEL_NAMES, "The HSMM's duration model.")
Approach = words("Approach", APPROACHES, "An approach of the model comparison.")
Classifier = words("Classifier", CLASSIFIERS, "A classifier of the classifier experiment.")
VelocityUnits = words("VelocityUnits", VELOCITY_UNITS, "Units of the velocity features.")


@dataclass
class ModelConfig:
    """Hyperparameters shared by every model an experiment fits."""

    kind: ModelKind = ModelKind.hsmm
    # One number of states for every interaction; None uses states_per_interaction.
    n_states: int | None = rule(None, at_least=1)
    states_per_interaction: dict[str, int] = rule(
        default_factory=lambda: dict(PAPER_STATES), at_least=1, check=_known_interactions)
    # Covariance regularisation: reg x each dimension's training variance ("data", unit-free)
    # or reg in the data's units ("absolute"); "constant": a fixed prior on the covariances
    # (MAP, EM monotone); "init_then_squared" adds reg at k-bins and reg**2 per M-step (the
    # original implementation's schedule, not monotone).
    # The paper's protocol: reg_scale=absolute reg_schedule=init_then_squared.
    reg: float = rule(1e-2, above=0)
    reg_scale: RegScale = RegScale.data
    reg_schedule: RegSchedule = RegSchedule.constant
    n_iter: int = rule(40, at_least=1)
    tol: float = rule(1e-4, at_least=0)
    # HSMM only. None: from the training demo lengths (hsmm_study.models.hsmm.default_max_duration).
    max_duration: int | None = rule(None, at_least=1)
    # HSMM only: gaussian (the paper's) | nonparametric
    duration_model: DurationModel = DurationModel.gaussian
    # HSMM only: True treats each demo's last segment as possibly still running (the
    # default); False as complete, so the last state's duration is estimated unbiased.
    censor_final_segment: bool = True


@dataclass
class FeaturesConfig:
    """Which joints make the observation (``hsmm_study.data.features.FeatureSpec``).

    ``None``: the default joint (``right_wrist``, the method's) when the data has it, else
    every column the dataset provides. ``follower_joints: []`` gives leader-only observations.
    """

    leader_joints: list[str] | None = rule(None, min_items=1, unique=True, what="joint")
    follower_joints: list[str] | None = None
    # Resample every demonstration to n_steps (250 in the paper); None keeps lengths.
    n_steps: int | None = rule(None, at_least=2)
    # Velocities per frame of the (resampled) sequence, or per second (x its frame rate,
    # from the dataset's rate_hz). With model.reg_scale=data the results do not depend on it.
    velocity_units: VelocityUnits = VelocityUnits.per_frame


@dataclass
class ModelComparisonConfig:
    name: str = "model_comparison"
    batch_size: int = rule(15, at_least=1)
    approaches: list[Approach] = rule(default_factory=lambda: list(Approach), min_items=1,
                                      unique=True, what="approach", check=_includes_hsmm)
    # States of the one model over all interactions; None: the sum over interactions.
    single_model_n_states: int | None = rule(None, at_least=1)
    alpha: float = probability(0.05)
    # None: every interaction of the dataset
    interactions: list[str] | None = rule(None, min_items=1, unique=True, what="interaction")


@dataclass
class ClassifierAccuracyConfig:
    name: str = "classifier_accuracy"
    fractions: list[float] = fraction(default_factory=lambda: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                                      min_items=1, unique=True, what="fraction")
    classifiers: list[Classifier] = rule(default_factory=lambda: list(Classifier), min_items=1,
                                         unique=True, what="classifier")
    batch_size: int = rule(15, at_least=1)
    interactions: list[str] | None = rule(None, min_items=1, unique=True, what="interaction")


@dataclass
class NoiseTestConfig:
    name: str = "noise_test"
    batch_size: int = rule(15, at_least=1)
    # SD of the noise that replaces each leader dim, in units of that dim's SD.
    noise_scale: float = rule(1.0, above=0)
    alpha: float = probability(0.05)
    interactions: list[str] | None = rule(None, min_items=1, unique=True, what="interaction")


@dataclass
class RegularisationConfig:
    name: str = "regularisation"
    regs: list[float] = rule(default_factory=lambda: [1e-2, 1e-3, 1e-6], above=0, min_items=1,
                             unique=True, what="reg")
    batch_size: int = rule(15, at_least=1)
    plot_interaction: str = "handshake"
    interactions: list[str] | None = rule(None, min_items=1, unique=True, what="interaction")


@dataclass
class ModelInspectionConfig:
    name: str = "model_inspection"
    interaction: str = "handshake"
    # Two follower position dims (indices into the follower columns) for the ellipse plot.
    plot_dims: list[int] = rule(default_factory=lambda: [0, 2], at_least=0, check=_two_dims)


@dataclass
class HyperparametersConfig:
    name: str = "hyperparameters"
    n_states_grid: list[int] = rule(default_factory=lambda: [2, 3, 4, 5, 6, 8], at_least=1,
                                    min_items=1, unique=True, what="number of states")
    interactions: list[str] | None = rule(None, min_items=1, unique=True, what="interaction")


@dataclass
class HeadlineConfig:
    name: str = "headline"
    experiments: list[str] = rule(
        default_factory=lambda: ["model_comparison", "classifier_accuracy", "noise_test"],
        min_items=1, unique=True, what="experiment")


#: Experiment name -> schema of its ``experiment`` node, stored in Hydra's ConfigStore as
#: ``schema/experiment/<name>`` when this module is imported: cheaply, since the experiment
#: modules (numba, pandas, pingouin) are not imported to register their schemas. Each
#: experiment module's ``EXPERIMENT`` entry names its schema
#: (:mod:`hsmm_study.experiments.registry`; a test keeps the two equal).
EXPERIMENT_SCHEMAS: dict[str, type] = {
    "model_comparison": ModelComparisonConfig,
    "classifier_accuracy": ClassifierAccuracyConfig,
    "noise_test": NoiseTestConfig,
    "regularisation": RegularisationConfig,
    "model_inspection": ModelInspectionConfig,
    "hyperparameters": HyperparametersConfig,
    "headline": HeadlineConfig,
}
#: Experiments whose settings are a config group: name -> (group, schema of that group),
#: stored as ``schema/<group>/<name>``.
GROUP_EXPERIMENTS: dict[str, tuple[str, type]] = {
    "pepper_trials": ("sim", PepperTrialsConfig),
    "study_analysis": ("study", StudyConfig),
}


@dataclass
class NamedExperimentConfig:
    """The ``experiment`` node of an experiment whose settings live in its own group."""

    name: str = MISSING


def _dataset_schema(name) -> type | None:
    """The schema of the dataset called ``name`` (None: unknown), for a ``dataset`` node
    that composition did not type (e.g. a config rebuilt from a manifest)."""
    entries = {entry.name: entry for entry in dataset_entries()}
    return entries[name].schema if name in entries else None


@dataclass
class Config:
    """The top-level config: ``seed``, ``repeats``, ``n_jobs`` and one node per group.

    The values live in ``conf/config.yaml`` (``_self_``, merged first); MISSING here keeps
    them when this schema is merged after it.
    """

    seed: int = rule(MISSING, at_least=0)
    repeats: int = rule(MISSING, at_least=1)
    n_jobs: int = rule(MISSING, range=Range(exclude=(0,), text=(
        "a positive number of processes or -1 (all cores)")))
    dataset: Any = rule(MISSING, schema=lambda node: _dataset_schema(node.get("name")))
    model: ModelConfig = MISSING
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    experiment: Any = MISSING
    study: Any = None
    sim: Any = None


def store_experiment_schema(name: str, schema: type, group: str | None = None) -> None:
    """Store experiment ``name``'s schema in Hydra's ConfigStore: ``schema/experiment/<name>``
    (its ``experiment`` node) or, when its settings are the config group ``group``,
    ``schema/<group>/<name>`` and a ``schema/experiment/<name>`` that holds only the name."""
    cs = ConfigStore.instance()
    if group is None:
        cs.store(group="schema/experiment", name=name, node=schema, package="experiment")
        return
    cs.store(group=f"schema/{group}", name=name, node=schema, package=group)
    cs.store(group="schema/experiment", name=name, node=NamedExperimentConfig(name=name),
             package="experiment")


def register_configs() -> None:
    """Store every schema in Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="model", name="model_schema", node=ModelConfig)
    for name, schema in EXPERIMENT_SCHEMAS.items():
        store_experiment_schema(name, schema)
    for name, (group, schema) in GROUP_EXPERIMENTS.items():
        store_experiment_schema(name, schema, group)
    register_dataset_schemas()  # schema/dataset/<name>, from the dataset registry


def to_container(cfg) -> dict:
    """A resolved plain-dict copy of ``cfg``."""
    return OmegaConf.to_container(cfg, resolve=True)


register_configs()
