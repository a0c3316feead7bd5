"""Structured configs of every ``dataset=`` option (one dataclass per dataset kind).

Relative paths are relative to the current working directory (Hydra with
``version_base="1.3"`` does not change it unless ``hydra.job.chdir`` is set), so the
defaults ``../shared/data/...`` work from the repository root.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING

from hsmm_study.data.core import INTERACTIONS
from hsmm_study.data.nuisi import NUISI_RATE_HZ, ROCKET_SEGMENTS


@dataclass
class SyntheticDatasetConfig:
    """The built-in synthetic interactions (:mod:`hsmm_study.data.synthetic`)."""

    name: str = "synthetic"
    n_demos_per_interaction: int = 24
    interactions: list[str] = field(default_factory=lambda: list(INTERACTIONS))
    rate_hz: float = 30.0
    noise_std: float = 0.005
    max_lag_frames: int = 5
    train_fraction: float = 0.8
    seed: int = 0
    min_length: int = 2
    # seconds at rest before the motion starts (NuiSI's segments start at its onset)
    rest_seconds: float = 0.1


@dataclass
class NuisiDatasetConfig:
    """The preprocessed NuiSI file ``root/file``."""

    name: str = "nuisi"
    root: str = "../shared/data/nuisi"
    file: str = "traj_data.npz"
    rate_hz: float = NUISI_RATE_HZ
    filter_glitches: bool = False
    max_jump: float = 0.2
    min_length: int = 2


@dataclass
class NuisiRawDatasetConfig:
    """One raw NuiSI session: two synchronous Nuitrack files and its segments."""

    name: str = "nuisi_raw"
    root: str = "../shared/data/nuisi/raw"
    interaction: str = "rocket_fist_bump"
    leader_file: str = "Rocket_p1.txt"
    follower_file: str = "Rocket_p2.txt"
    segments: list[list[int]] = field(default_factory=lambda: [list(s) for s in ROCKET_SEGMENTS])
    train_fraction: float = 0.8
    rate_hz: float = NUISI_RATE_HZ
    repair_truncated: bool = True
    filter_glitches: bool = False
    max_jump: float = 0.2
    min_length: int = 2


@dataclass
class BuetepageHHDatasetConfig:
    """Bütepage human-human CSVs under ``root`` (p1/, p2/) with their segmentation files."""

    name: str = "buetepage_hh"
    root: str = MISSING
    segmentation: str = "../shared/data/buetepage_hh/segmentation"
    rate_hz: float = MISSING
    downsample: int = 1
    train_fraction: float = 0.8
    relative: bool = True
    repair_truncated: bool = True
    min_length: int = 2


@dataclass
class BuetepageHRDatasetConfig:
    """The preprocessed Bütepage human-robot file ``root/file``."""

    name: str = "buetepage_hr"
    root: str = "../shared/data/buetepage_hr"
    file: str = "traj_data.npz"
    rate_hz: float = 40.0
    trim_inactive: bool = False
    min_length: int = 2


@dataclass
class TidyDatasetConfig:
    """A tidy CSV/Parquet file (``docs/data.md``); ``follower: []`` for leader-only data.

    Demonstrations without a ``split`` get the per-interaction first-``train_fraction``
    split unless ``split_unlabelled`` is false.
    """

    name: str = "tidy"
    path: str = MISSING
    leader: list[str] = MISSING
    follower: list[str] = field(default_factory=list)
    # Columns of the file to skip (e.g. the follower's, for leader-only classification).
    ignore: list[str] = field(default_factory=list)
    rate_hz: float = MISSING
    split_unlabelled: bool = True
    train_fraction: float = 0.8
    min_length: int = 2
    # Text encoding of a CSV; null: UTF-8 (a byte-order mark allowed), e.g. latin-1, utf-16.
    encoding: str | None = None


DATASET_SCHEMAS = {
    "synthetic": SyntheticDatasetConfig,
    "nuisi": NuisiDatasetConfig,
    "nuisi_raw": NuisiRawDatasetConfig,
    "buetepage_hh": BuetepageHHDatasetConfig,
    "buetepage_hr": BuetepageHRDatasetConfig,
    "tidy": TidyDatasetConfig,
}
