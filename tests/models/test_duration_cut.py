"""The duration cut of the M-step (issue 19): supports follow the fitted pmf, and what a
cut can cost is bounded by the expected counts it drops."""

import numpy as np
import pytest

from hsmm_study.models import durations as dm
from hsmm_study.models import inference
from hsmm_study.models.hsmm import GaussianHSMM, default_max_duration
from hsmm_study.models.params import HSMMParams
from tests.models.helpers import left_to_right_hsmm, sample_left_to_right_demos
from tests.models.test_objective_and_durations import _phase_drops, _synthetic_rocket


def _m_step_counts(params, X, lengths):
    """The expected duration counts the M-step gets (censored final segments spread)."""
    starts, ends = inference.sequence_bounds(lengths, X.shape[0])
    post = inference.hsmm_posteriors_arrays(
        inference.log_emission(params, X), starts, ends, params.initial_probs,
        params.transition_matrix, params.duration_logpmf)
    return post.duration_counts + dm.spread_censored(post.censored_counts,
                                                     params.duration_logpmf)


@pytest.mark.parametrize("budget", [1e-3, 1e-2, 5e-2])
def test_a_cut_costs_at_most_the_expected_counts_it_drops(budget):
    """Cutting a model's own pmf where its posterior's counts total ``c`` loses at most
    ``-log(1 - c)`` nats (a budget far above the default, so the cut is measurable)."""
    rng = np.random.default_rng(5)
    params = left_to_right_hsmm(mean_durations=(12.0, 20.0, 15.0),
                                std_durations=(4.0, 6.0, 5.0), max_duration=40)
    X, lengths, _ = sample_left_to_right_demos(params, 6, rng)
    counts = _m_step_counts(params, X, lengths)
    cut = dm.truncate_negligible(params.duration_logpmf, rtol=0.5, counts=counts,
                                 count_budget=budget)
    dropped = np.where(np.isfinite(params.duration_logpmf) & ~np.isfinite(cut), counts, 0.0)
    assert np.all(dropped.sum(axis=1) <= budget)
    assert dropped.sum() > 1e-2 * budget  # something was cut
    before = inference.score(params, inference.log_emission(params, X), lengths)
    after_params = HSMMParams(params.initial_probs, params.transition_matrix, params.means,
                              params.covariances, cut)
    after = inference.score(after_params, inference.log_emission(after_params, X), lengths)
    assert after >= before + np.log1p(-dropped.sum()) - 1e-9


def test_em_supports_shrink_to_the_fitted_tails(monkeypatch):
    """With the old rule (no positive count is ever cut: ``NEGLIGIBLE_COUNT = 0``) the
    supports only grow, as every E-step leaves astronomically small counts in the whole
    previous support; with the budget they end where the fitted pmf becomes negligible,
    and the fit is the same to far below EM's tolerance."""
    sequences, variance = _synthetic_rocket()
    X, lengths = np.vstack(sequences), [len(s) for s in sequences]
    kwargs = dict(n_iter=40, tol=-np.inf, reg=1e-2, reg_scale=variance,
                  max_duration=default_max_duration(lengths, 8))
    new = GaussianHSMM(8, **kwargs).fit(X, lengths)
    monkeypatch.setattr(dm, "NEGLIGIBLE_COUNT", 0.0)
    old = GaussianHSMM(8, **kwargs).fit(X, lengths)
    lo_new, hi_new = dm.duration_support(new.params_.duration_logpmf)
    lo_old, hi_old = dm.duration_support(old.params_.duration_logpmf)
    assert np.all(hi_new <= hi_old) and np.all(lo_new >= lo_old)
    assert np.all(hi_old == kwargs["max_duration"])  # the ratchet: every state at the cap
    assert (hi_new - lo_new + 1).sum() < 0.75 * (hi_old - lo_old + 1).sum()
    # every entry kept is >= 1e-12 of its row's maximum: the support is the pmf's own
    pmf = np.exp(new.params_.duration_logpmf)
    for k in range(8):
        row = pmf[k, lo_new[k] - 1:hi_new[k]]
        assert row.min() >= 1e-12 * row.max() * (1 - 1e-9)
    assert _phase_drops(new.monitor_) == []
    np.testing.assert_allclose(new.monitor_.history, old.monitor_.history, rtol=1e-10)
