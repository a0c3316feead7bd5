"""Full-covariance Gaussian HMM trained by Baum-Welch over many sequences."""

import numpy as np

from hsmm_study.models import inference
from hsmm_study.models.em import OFF_PATH_MASS, GaussianEMModel
from hsmm_study.models.params import HMMParams


class GaussianHMM(GaussianEMModel):
    """Gaussian HMM: k-bins initialisation, left-to-right initial transitions, EM.

    Parameters: ``n_states``; ``n_iter`` EM iterations at most; ``tol`` on the gain of
    EM's objective (``-inf`` forces all iterations); ``reg``: the covariance
    regularisation, times each dimension's training variance (``reg_scale="data"``, the
    default: the fit does not depend on the units of the features) or as it is
    (``reg_scale="absolute"``); ``reg_schedule="constant"`` (default) makes it a fixed
    inverse-Wishart-style prior on every covariance, so EM is MAP estimation and never
    lowers its objective (log-likelihood + log-prior, docs/models.md);
    ``"init_then_squared"`` adds ``reg`` at the k-bins initialisation and ``reg**2`` per
    M-step, as the reference implementation does (not monotone); ``left_to_right`` keeps
    the strict left-to-right structure during training (state k goes to k or k+1 only);
    ``random_state`` seeds :meth:`sample` by default.
    """

    _params_class = HMMParams

    def _initial_transitions(self, mean_bin_lengths: np.ndarray) -> np.ndarray:
        """Stay with probability 1 - 1/(mean bin length), else move to the next state."""
        k = self.n_states
        stay = 1.0 - 1.0 / np.maximum(mean_bin_lengths, 1.0)
        A = np.diag(stay)
        A[np.arange(k - 1), np.arange(1, k)] = 1.0 - stay[:-1]
        A[-1, -1] = 1.0
        if not self.left_to_right and k > 1:
            A = (1.0 - OFF_PATH_MASS) * A + OFF_PATH_MASS / k
        return A

    def _initial_state(self, bin_lengths, starts, ends) -> dict:
        return {"initial_probs": self._initial_probs(),
                "transition_matrix": self._initial_transitions(bin_lengths.mean(axis=0))}

    def _e_step(self, log_b, starts, ends, state):
        return inference.hmm_posteriors_arrays(
            log_b, starts, ends, state["initial_probs"], state["transition_matrix"]
        )

    def _m_step(self, post, state, n_sequences, grow_to=None) -> dict:
        pi, A = self._m_step_start(post, state, n_sequences)
        return {"initial_probs": pi, "transition_matrix": A}
