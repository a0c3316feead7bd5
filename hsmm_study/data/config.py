"""The config schemas of the registered datasets, by class name (``NuisiDatasetConfig`` ...).

Each schema lives with its reader and its :class:`~hsmm_study.data.registry.DatasetEntry`
(e.g. ``hsmm_study.data.nuisi.NuisiDatasetConfig``); this module finds them in the
registry, for code that imports them from here.
"""

from hsmm_study.data.registry import dataset_entries


def __getattr__(name: str):
    for entry in dataset_entries():
        if entry.schema.__name__ == name:
            return entry.schema
    raise AttributeError(f"module 'hsmm_study.data.config' has no attribute {name!r}")
