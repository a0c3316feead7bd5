"""What the learnt models do with an interaction: predict the follower from the leader
(``prediction``: Gaussian mixture regression, offline ``predict_follower`` and
``StreamingPredictor``), tell which interaction a partial observation is
(``classification``: ``classify``, ``majority_vote``, ``log_likelihood_classifier``,
``classify_prefixes``) and fit one interaction's model from a model config
(``fitting.fit_model``). The functions load on first use, so that importing the constants
below (as the config schemas do) stays light.
"""

from hsmm_study.lazy import lazy_exports

#: The classifiers of :mod:`~hsmm_study.interaction.classification` (here, light to import,
#: so that the config schemas can offer them).
CLASSIFIERS = ("majority_vote", "log_likelihood")
#: The model kinds :func:`~hsmm_study.interaction.fitting.fit_model` fits.
MODEL_KINDS = ("hsmm", "hmm")

#: Names loaded on first use: name -> the submodule defining it.
_LAZY = {
    **dict.fromkeys(("predict_follower", "FollowerPrediction", "StreamingPredictor",
                     "StreamingState"), "prediction"),
    **dict.fromkeys(("classify", "majority_vote", "log_likelihood_classifier",
                     "classify_prefixes", "score_leader", "step_log_likelihoods",
                     "Classification"), "classification"),
    "fit_model": "fitting",
}

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)

__all__ = ["CLASSIFIERS", "MODEL_KINDS", *_LAZY]
