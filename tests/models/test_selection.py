"""Model selection over n_states."""

import numpy as np
import pytest

from hsmm_study.models.hsmm import GaussianHSMM
from hsmm_study.models.selection import select_n_states
from tests.models.helpers import left_to_right_hsmm, sample_left_to_right_demos


def test_selection_table_and_bic_prefers_the_planted_number_of_states():
    truth = left_to_right_hsmm(mean_durations=(10.0, 14.0, 12.0), max_duration=30)
    rng = np.random.default_rng(0)
    X, lengths, _ = sample_left_to_right_demos(truth, 8, rng)
    X_val, lengths_val, _ = sample_left_to_right_demos(truth, 3, rng)
    table = select_n_states(X, lengths, [1, 3, 5], model="hsmm", X_val=X_val,
                            lengths_val=lengths_val, max_duration=30, n_iter=20)
    assert list(table.columns) == ["n_states", "metric", "value"]
    wide = table.pivot(index="n_states", columns="metric", values="value")
    assert set(wide.columns) >= {"log_likelihood", "bic", "heldout_log_likelihood",
                                 "n_parameters"}
    assert wide["bic"].idxmin() == 3
    assert wide.loc[3, "heldout_log_likelihood"] > wide.loc[1, "heldout_log_likelihood"]
    fitted = GaussianHSMM(3, max_duration=30, n_iter=20).fit(X, lengths)
    np.testing.assert_allclose(wide.loc[3, "log_likelihood"], fitted.score(X, lengths),
                               rtol=1e-12)
    np.testing.assert_allclose(
        wide.loc[3, "bic"],
        -2 * fitted.score(X, lengths) + fitted.n_parameters() * np.log(X.shape[0]), rtol=1e-12)


def test_selection_validation():
    X = np.random.default_rng(0).normal(size=(20, 2))
    with pytest.raises(ValueError, match="model must be one of"):
        select_n_states(X, [20], [2], model="gmm")
    with pytest.raises(ValueError, match="n_states_values is empty"):
        select_n_states(X, [20], [])
    with pytest.raises(ValueError, match="lengths_val was given without X_val"):
        select_n_states(X, [20], [2], lengths_val=[5])
    hmm = select_n_states(X, [10, 10], [2], model="hmm")
    assert "heldout_log_likelihood" not in set(hmm["metric"])
