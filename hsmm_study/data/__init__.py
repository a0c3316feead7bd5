"""hsmm_study.data: demonstrations, dataset readers, features, Pepper retargeting."""

from hsmm_study.data.config import (
    DATASET_SCHEMAS,
    BuetepageHHDatasetConfig,
    BuetepageHRDatasetConfig,
    NuisiDatasetConfig,
    NuisiRawDatasetConfig,
    SyntheticDatasetConfig,
    TidyDatasetConfig,
)
from hsmm_study.data.core import (
    INTERACTIONS,
    Dataset,
    Demonstration,
    normalise_interaction,
)
from hsmm_study.data.features import (
    FeatureSpec,
    Observations,
    build_observations,
    sample_batch,
    split_per_interaction,
)
from hsmm_study.data.loading import load_dataset
from hsmm_study.data.synthetic import generate_synthetic

__all__ = [
    "DATASET_SCHEMAS",
    "INTERACTIONS",
    "BuetepageHHDatasetConfig",
    "BuetepageHRDatasetConfig",
    "Dataset",
    "Demonstration",
    "FeatureSpec",
    "NuisiDatasetConfig",
    "NuisiRawDatasetConfig",
    "Observations",
    "SyntheticDatasetConfig",
    "TidyDatasetConfig",
    "build_observations",
    "generate_synthetic",
    "load_dataset",
    "normalise_interaction",
    "sample_batch",
    "split_per_interaction",
]
