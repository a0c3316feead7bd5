"""EM's E-step without the (T, K) segment-start posteriors: the same initial counts."""

import numpy as np
import pytest

from hsmm_study.models import _kernels, inference
from tests.models.helpers import left_to_right_hsmm, sample_left_to_right_demos
from tests.models.test_exact_far_from_data import _alternating_hsmm


def _case(far):
    if not far:
        params = left_to_right_hsmm(mean_durations=(12.0, 20.0, 15.0),
                                    std_durations=(4.0, 6.0, 5.0), max_duration=40)
        X, lengths, _ = sample_left_to_right_demos(params, 4, np.random.default_rng(11))
        return params, X, lengths
    # a sequence hundreds of nats from every path (the exact kernels' rows) between two
    # that the model fits
    params = _alternating_hsmm()
    fitted = inference.sample(params, 12, random_state=3).X
    return params, np.vstack([fitted, np.zeros((8, 1)), fitted]), np.array([12, 8, 12])


@pytest.mark.parametrize("censor_final_segment", [True, False])
@pytest.mark.parametrize("far", [False, True])
def test_without_start_probs_the_posteriors_are_bitwise_the_same(censor_final_segment, far,
                                                                 monkeypatch):
    params, X, lengths = _case(far)
    log_b = inference.log_emission(params, X)
    starts, ends = inference.sequence_bounds(lengths, X.shape[0])
    exact = []
    real = _kernels.hsmm_backward_log
    monkeypatch.setattr(_kernels, "hsmm_backward_log",
                        lambda *a: exact.append(a[5].tolist()) or real(*a))
    args = (log_b, starts, ends, params.initial_probs, params.transition_matrix,
            params.duration_logpmf, censor_final_segment)
    full = inference.hsmm_posteriors_arrays(*args)
    em_post = inference.hsmm_posteriors_arrays(*args, with_start_probs=False)
    assert exact == ([[1], [1]] if far else [])  # the far sequence alone takes it
    assert em_post.start_probs is None
    assert np.array_equal(full.initial_counts, full.start_probs[starts].sum(axis=0))
    for name in full._fields:
        if name != "start_probs":
            assert np.array_equal(getattr(full, name), getattr(em_post, name)), name
