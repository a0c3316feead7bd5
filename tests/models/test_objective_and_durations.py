"""Issue 17: EM ascends a stated objective (log-likelihood + covariance log-prior), and the
HSMM's max_duration grows until the fitted durations no longer reach it."""

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM as HmmlearnHMM

from hsmm_study.config import FeaturesConfig
from hsmm_study.data.nuisi import read_nuisi_npz
from hsmm_study.data.observations import build_observations, feature_spec
from hsmm_study.data.synthetic import generate_synthetic
from hsmm_study.models import durations as dm
from hsmm_study.models import em
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import TAIL_DURATIONS, TAIL_MASS, GaussianHSMM, default_max_duration
from tests.conftest import shared_path

RTOL = 1e-10
DEFAULT_FEATURES = FeaturesConfig()


def _phase_drops(monitor):
    """Objective drops beyond RTOL relative between consecutive iterations of one phase
    (the first iteration after a max_duration growth scores a different model)."""
    h = np.asarray(monitor.history)
    return [(i, h[i - 1] - h[i]) for i in range(1, h.size)
            if i not in monitor.growth_iterations and h[i] < h[i - 1] - RTOL * abs(h[i - 1])]


def _observations(dataset):
    obs = build_observations(dataset, feature_spec(DEFAULT_FEATURES, dataset))
    return obs


def _synthetic_rocket():
    obs = _observations(generate_synthetic(24, interactions=["rocket_fist_bump"],
                                           random_state=0))
    return obs.train["rocket_fist_bump"], obs.feature_variance


def _fit(model_class, sequences, n_states, **kwargs):
    X, lengths = np.vstack(sequences), [len(s) for s in sequences]
    return model_class(n_states, **kwargs).fit(X, lengths), X, lengths


@pytest.mark.parametrize("model_class", [GaussianHSMM, GaussianHMM])
def test_objective_never_decreases_on_synthetic_rocket(model_class):
    """40 forced iterations at reg 1e-2, 8 states (main lost objective in 10 of them)."""
    sequences, variance = _synthetic_rocket()
    extra = {}
    if model_class is GaussianHSMM:  # the default rule's value, fixed: exactly 40 iterations
        extra = {"max_duration": default_max_duration([len(s) for s in sequences], 8)}
    model, _, _ = _fit(model_class, sequences, 8, n_iter=40, tol=-np.inf, reg=1e-2,
                       reg_scale=variance, **extra)
    assert model.monitor_.n_iter == 40
    assert _phase_drops(model.monitor_) == []
    history = np.asarray(model.monitor_.history)
    assert history[-1] > history[0] + 1.0
    # the objective is the log-likelihood plus the (negative) covariance log-prior
    prior = np.asarray(history) - np.asarray(model.monitor_.log_likelihood)
    assert np.all(prior < 0)


@pytest.mark.shared_data
@pytest.mark.slow
def test_objective_never_decreases_on_nuisi_parachute():
    """NuiSI parachute, 6 states, default max_duration (it grows: each phase is monotone)."""
    obs = _observations(read_nuisi_npz(shared_path("nuisi", "traj_data.npz")))
    model, _, _ = _fit(GaussianHSMM, obs.train["parachute_fist_bump"], 6, n_iter=40,
                       tol=-np.inf, reg=1e-2, reg_scale=obs.feature_variance)
    assert model.monitor_.n_iter >= 40
    assert _phase_drops(model.monitor_) == []


@pytest.mark.shared_data
@pytest.mark.slow
def test_default_fits_on_nuisi_keep_durations_off_the_cap():
    """Every interaction's default model (the reference's states, pooled variance)."""
    obs = _observations(read_nuisi_npz(shared_path("nuisi", "traj_data.npz")))
    states = {"hand_wave": 4, "handshake": 4, "rocket_fist_bump": 8, "parachute_fist_bump": 3}
    for name, k in states.items():
        model, _, _ = _fit(GaussianHSMM, obs.train[name], k, reg_scale=obs.feature_variance)
        tail = np.exp(model.params_.duration_logpmf[:, -TAIL_DURATIONS:]).sum(axis=1)
        assert tail.max() <= TAIL_MASS, (name, tail.max(), model.max_duration_)


def _generated_long_durations(seed=0):
    """K=8, 15 demos x 250 frames, left to right; states 0 and 3 last about 70 frames,
    longer than the default rule's max_duration for these demos (ceil(2 * 250 / 8) = 63)."""
    rng = np.random.default_rng(seed)
    planted = np.array([70.0, 12.0, 12.0, 70.0, 20.0, 20.0, 26.0, 20.0])
    means = rng.normal(scale=3.0, size=(8, 6))
    demos = []
    for _ in range(15):
        durations = np.maximum(1, rng.normal(planted, 4.0).round().astype(int))
        states = np.repeat(np.arange(8), durations)[:250]
        states = np.concatenate([states, np.full(250 - states.size, 7)])
        demos.append(means[states] + rng.normal(scale=0.5, size=(250, 6)))
    return demos


def test_max_duration_grows_until_durations_leave_the_cap():
    demos = _generated_long_durations()
    rule = default_max_duration([250] * 15, 8)
    assert rule == 63  # below the planted 70-frame segments
    model, X, lengths = _fit(GaussianHSMM, demos, 8)
    tail = np.exp(model.params_.duration_logpmf[:, -TAIL_DURATIONS:]).sum(axis=1)
    assert tail.max() <= TAIL_MASS
    assert model.max_duration is None  # the hyperparameter is left as given
    assert model.monitor_.max_durations[0] == rule
    assert model.max_duration_ == model.params_.max_duration == model.monitor_.max_durations[-1]
    assert model.max_duration_ > 70
    assert len(model.monitor_.growth_iterations) == len(model.monitor_.max_durations) - 1 >= 1
    # with the same max_duration given, nothing grows (a given cap is kept)
    fixed, _, _ = _fit(GaussianHSMM, demos, 8, max_duration=rule)
    assert fixed.max_duration_ == rule and fixed.monitor_.growth_iterations == ()
    fixed_tail = np.exp(fixed.params_.duration_logpmf[:, -TAIL_DURATIONS:]).sum(axis=1)
    assert fixed_tail.max() > 1e-3  # what the growth repairs
    # and the data prefer the grown model
    assert model.monitor_.history[-1] > fixed.monitor_.history[-1] + 1.0


def test_complete_final_segments_never_grow_beyond_the_longest_demo():
    demos = [d[:120] for d in _generated_long_durations()]
    model, _, lengths = _fit(GaussianHSMM, demos, 4, censor_final_segment=False)
    assert model.max_duration_ <= max(lengths)


def test_truncation_keeps_entries_with_non_negligible_counts():
    """An entry below 1e-12 of the peak is kept where its count is not negligible (the
    M-step's objective stays finite there); a tail whose counts total at most
    NEGLIGIBLE_COUNT is cut; ``count_budget=0`` keeps every positive count."""
    logpmf = dm.gaussian_logpmf([5.0], [1.0], 30)
    counts = np.zeros((1, 30))
    counts[0, [4, 20, 24]] = [10.0, 1e-6, 1e-30]  # d = 21 and 25: far below 1e-12 of the peak
    plain = dm.truncate_negligible(logpmf)
    kept = dm.truncate_negligible(logpmf, counts=counts)
    assert plain[0, 20] == -np.inf and np.isfinite(kept[0, 20])
    assert kept[0, 24] == -np.inf  # in the tail beyond d = 21, whose counts are negligible
    np.testing.assert_array_equal(np.isfinite(kept[0, :21]),
                                  np.isfinite(plain[0, :21]) | (counts[0, :21] > 0))
    assert not np.isfinite(kept[0, 21:]).any()
    np.testing.assert_allclose(np.exp(kept).sum(), 1.0, rtol=1e-12)
    every = dm.truncate_negligible(logpmf, counts=counts, count_budget=0.0)
    np.testing.assert_array_equal(np.isfinite(every), np.isfinite(plain) | (counts > 0))
    # the M-step's objective stays finite, and the Gaussian M-step keeps such entries
    big = counts >= dm.NEGLIGIBLE_COUNT
    assert np.isfinite(np.sum(counts * np.where(big, kept, 0.0)))
    fitted = dm.GaussianDurations().m_step(counts, logpmf)
    assert np.all(np.isfinite(fitted[big]))


def test_map_m_step_equals_hmmlearn_with_covars_prior():
    """One EM iteration from the same start: hmmlearn's full-covariance M-step with
    ``covars_prior = diag(psi)`` per state and ``covars_weight = 1`` (its default; then its
    denominator is the state mass N_k, as ours) and no means prior."""
    rng = np.random.default_rng(3)
    X = np.vstack([rng.normal(loc=m, size=(40, 3)) for m in (0.0, 3.0, -2.0)] * 2)
    lengths = [120, 120]
    ours = GaussianHMM(3, n_iter=2, tol=-np.inf, reg=1e-2).fit(X, lengths)
    start = GaussianHMM(3, n_iter=1, tol=-np.inf, reg=1e-2).fit(X, lengths)
    # ``start`` ran one E and M step; ``ours`` one more from there
    psi = ours.covariance_prior_
    ref = HmmlearnHMM(3, covariance_type="full", n_iter=1, tol=-np.inf, init_params="",
                      params="stmc", covars_prior=np.tile(np.diag(psi), (3, 1, 1)),
                      covars_weight=1, means_weight=0, startprob_prior=1.0, transmat_prior=1.0)
    p = start.params_
    ref.startprob_, ref.transmat_ = p.initial_probs, p.transition_matrix
    ref.means_, ref.covars_ = p.means, p.covariances
    ref.fit(X, lengths)
    np.testing.assert_allclose(ours.params_.means, ref.means_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.params_.covariances, ref.covars_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.params_.transition_matrix, ref.transmat_, atol=1e-10)


def test_covariance_log_prior_matches_the_formula():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(2, 3, 3))
    covs = a @ np.swapaxes(a, 1, 2) + np.eye(3)
    psi = np.array([0.5, 2.0, 1e-3])
    expected = -0.5 * sum(np.trace(np.diag(psi) @ np.linalg.inv(c)) for c in covs)
    np.testing.assert_allclose(em.covariance_log_prior(np.linalg.cholesky(covs), psi),
                               expected, rtol=1e-12)


def test_growth_rounds_are_capped(monkeypatch, caplog):
    from hsmm_study.models import hsmm

    monkeypatch.setattr(hsmm, "MAX_GROWTH_ROUNDS", 1)
    monkeypatch.setattr(hsmm, "MAX_GROWTH_JUMP", 1)  # 1.5x per round: the tail stays heavy
    demos = _generated_long_durations()
    with caplog.at_level("INFO", logger="hsmm_study.models.hsmm"):
        model, _, _ = _fit(GaussianHSMM, demos, 8)
    assert model.monitor_.max_durations == (63, 95)
    tail = np.exp(model.params_.duration_logpmf[:, -TAIL_DURATIONS:]).sum(axis=1)
    assert tail.max() <= TAIL_MASS or "after 1 growth rounds (the most allowed)" in caplog.text
    assert "continuing EM with max_duration=95" in caplog.text
