"""The units the report's sections print, read from the runs' datasets (never assumed).

A run's follower unit is its config's ``dataset.units`` (a tidy CSV declares it), else the
``units`` of its dataset's entry (m for NuiSI and Bütepage positions, rad for YuMi's joint
angles); a position MSE is in that unit squared and a velocity in that unit per frame or per
second (``features.velocity_units``). Runs of different units share none (``""``).
"""

from __future__ import annotations

from hsmm_study.data.registry import dataset_entries
from hsmm_study.report.context import config_value
from hsmm_study.report.runs import Run


def follower_unit(run: Run) -> str:
    """The unit of the run's follower columns: its config's ``dataset.units``, else its
    dataset entry's; ``""`` when neither is known."""
    configured = config_value(run, "dataset", "units")
    if configured:
        return str(configured)
    entry = {e.name: e for e in dataset_entries()}.get(run.dataset)
    return entry.units if entry is not None else ""


def _shared(values) -> str:
    values = set(values)
    return values.pop() if len(values) == 1 else ""


def position_unit(runs: list[Run]) -> str:
    """The follower unit all ``runs`` share, else ``""``."""
    return _shared(map(follower_unit, runs))


def mse_unit(runs: list[Run]) -> str:
    """The unit of the runs' follower MSE (their follower unit squared) when all runs share
    one, else ``""``."""
    return _shared(f"{u}²" if u else "" for u in map(follower_unit, runs))


def velocity_unit(runs: list[Run]) -> str:
    """The unit of the runs' velocity features (``m/frame``, ``mm/s``, ...), else ``""``."""
    def one(run: Run) -> str:
        unit = follower_unit(run)
        per = ("s" if config_value(run, "features", "velocity_units") == "per_second"
               else "frame")
        return f"{unit}/{per}" if unit else ""

    return _shared(map(one, runs))


def step_unit(runs: list[Run]) -> str:
    """The unit of a jaggedness (mean absolute second difference per step): ``m/step²``."""
    unit = position_unit(runs)
    return f"{unit}/step²" if unit else ""


def in_unit(unit: str, squared: bool = False) -> str:
    """``" (m²)"``-style suffix of a label; ``""`` for an unknown unit."""
    if not unit:
        return ""
    return f" ({unit}{'²' if squared else ''})"
