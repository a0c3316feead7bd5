"""hsmm_study.data: demonstrations, dataset readers, features, Pepper retargeting.

In a notebook::

    from hsmm_study.data import load_dataset
    dataset = load_dataset({"name": "nuisi"})           # any ``dataset=`` option, by name
    train = dataset.split("train")                      # a Dataset of Demonstrations

The readers (``read_nuisi_npz``, ``read_buetepage_hr``, ``read_tidy`` ...) take a path;
``load_dataset`` takes a dataset config (a schema such as ``NuisiDatasetConfig``, a
DictConfig or a mapping) and looks its reader up in the registry
(:mod:`hsmm_study.data.registry`), where ``register_dataset(DatasetEntry(...))`` adds one
(docs/data.md, "Adding a dataset"). What loads numba or pandas (``load_dataset``, the
features, the synthetic generator's arm model, the tidy reader's parser) loads on first
use, so that importing the readers and their schemas stays light.
"""

from hsmm_study.data.buetepage import (
    BuetepageHHDatasetConfig,
    BuetepageHRDatasetConfig,
    read_buetepage_hh,
    read_buetepage_hr,
)
from hsmm_study.data.core import (
    INTERACTIONS,
    Dataset,
    Demonstration,
    normalise_interaction,
)
from hsmm_study.data.nuisi import (
    NuisiDatasetConfig,
    NuisiRawDatasetConfig,
    read_nuisi_npz,
    read_nuitrack_raw,
)
from hsmm_study.data.registry import (
    DatasetEntry,
    DatasetSchema,
    dataset_entries,
    register_dataset,
)
from hsmm_study.data.synthetic import SyntheticDatasetConfig, generate_synthetic
from hsmm_study.data.tidy import TidyDatasetConfig, read_tidy, write_tidy
from hsmm_study.lazy import lazy_exports

#: Names loaded on first use (numba): name -> the submodule defining it.
_LAZY = {
    "FeatureSpec": "features",
    "FeatureSequences": "features",
    "feature_sequences": "features",
    "Observations": "observations",
    "build_observations": "observations",
    "sample_batch": "features",
    "split_per_interaction": "features",
    "load_dataset": "loading",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)

__all__ = [
    "INTERACTIONS",
    "BuetepageHHDatasetConfig",
    "BuetepageHRDatasetConfig",
    "Dataset",
    "DatasetEntry",
    "DatasetSchema",
    "Demonstration",
    "FeatureSequences",
    "FeatureSpec",
    "NuisiDatasetConfig",
    "NuisiRawDatasetConfig",
    "Observations",
    "SyntheticDatasetConfig",
    "TidyDatasetConfig",
    "build_observations",
    "dataset_entries",
    "feature_sequences",
    "generate_synthetic",
    "load_dataset",
    "normalise_interaction",
    "read_buetepage_hh",
    "read_buetepage_hr",
    "read_nuisi_npz",
    "read_nuitrack_raw",
    "read_tidy",
    "register_dataset",
    "sample_batch",
    "split_per_interaction",
    "write_tidy",
]
