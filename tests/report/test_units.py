"""The MSE unit of the key results comes from the dataset (its entry or a tidy CSV's config)."""

from __future__ import annotations

from types import SimpleNamespace

from hsmm_study.report.sections.key_results import mse_unit


def _run(dataset: str, **dataset_config):
    return SimpleNamespace(dataset=dataset, config={"dataset": {"name": dataset,
                                                                **dataset_config}})


def test_the_unit_is_the_dataset_entrys_follower_unit_squared():
    assert mse_unit([_run("nuisi"), _run("nuisi")]) == "m²"
    assert mse_unit([_run("buetepage_hr")]) == "rad²"  # joint angles


def test_a_tidy_csv_says_its_unit_and_mixed_or_unknown_units_give_none():
    assert mse_unit([_run("tidy", units="rad")]) == "rad²"
    assert mse_unit([_run("nuisi"), _run("buetepage_hr")]) == ""
    assert mse_unit([_run("no_such_dataset")]) == ""
