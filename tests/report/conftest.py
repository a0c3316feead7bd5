"""The reports the report tests share, built once per session: ``built`` from every step of
the quick plan run tiny in process, ``built_small`` from its cheapest step alone."""

from __future__ import annotations

import pytest

from hsmm_study.report.build import build_report
from hsmm_study.reproduction import plan, run_plan
from tests.runs import run_step_inprocess

#: Tiny settings: 2 repeats, 5 EM iterations, 6 synthetic demos per interaction, one short
#: Pepper trial per interaction at the natural height.
TINY = ("model.n_iter=5", "dataset.n_demos_per_interaction=6", "sim.max_test_demos=1",
        "sim.max_seconds=3.0", "sim.height_offsets=[0.0]", "sim.control_rate_hz=30.0",
        "sim.physics_rate_hz=120.0")


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """Run every available experiment tiny on synthetic data, then build the report."""
    root = tmp_path_factory.mktemp("report")
    results, out = root / "results", root / "reports"
    record = run_plan(results, "quick", extra=TINY, repeats=2, runner=run_step_inprocess)
    build_report(results, out)
    return results, out, record


#: The cheapest step of the plan: the fast tests build the report from it alone.
SMALL_STEPS = ("model_inspection_handshake",)


@pytest.fixture(scope="session")
def built_small(tmp_path_factory):
    """The cheapest step of the quick plan run tiny in process, then the report of it."""
    root = tmp_path_factory.mktemp("report_small")
    results, out = root / "results", root / "reports"
    steps = [s for s in plan("quick", extra=TINY, repeats=1) if s.name in SMALL_STEPS]
    assert [s.name for s in steps] == list(SMALL_STEPS)
    for step in steps:
        assert run_step_inprocess(step, results / step.name) == 0
    build_report(results, out)
    return results, out
