"""The compiled kernels' results do not depend on which kernel a process compiles first
(an HMM fit on the built-in synthetic data, after compiling an HSMM kernel or not).

numba compiles a callee without explicit flags with those of its first caller; the scaled
emission step (``_kernels._normalise`` and ``_exps_ahead``, ``_emit`` before issue 19) is
shared by the strict HMM kernels and the fastmath HSMM ones, so before it said
``fastmath=False`` its rounding (and every result after it) depended on the compile order
of the process that filled numba's disk cache.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

_RUN = """
import sys
import numpy as np
from hsmm_study.data import FeatureSpec, build_observations, generate_synthetic
from hsmm_study.models import GaussianHMM, _kernels
if sys.argv[2] == "hsmm_first":  # compile a fastmath HSMM kernel before the HMM ones
    K, D = 2, 3
    _kernels.hsmm_forward(np.zeros((4, K)), np.array([0]), np.array([4]), np.full(K, 0.5),
                          np.array([[0.0, 1.0], [1.0, 0.0]]), np.full((K, D), 0.5),
                          np.full((K, D), 0.5), np.ones(K, dtype=np.int64),
                          np.full(K, D, dtype=np.int64))
demos = build_observations(generate_synthetic(random_state=0), FeatureSpec()).train["hand_wave"]
model = GaussianHMM(6, n_iter=3, random_state=0).fit(np.vstack(demos), [len(d) for d in demos])
np.savez(sys.argv[1], history=np.array(model.monitor_.history), means=model.params_.means,
         transition_matrix=model.params_.transition_matrix)
"""


@pytest.mark.slow
def test_results_do_not_depend_on_the_compile_order(tmp_path):
    out = {}
    for order in ("hmm_first", "hsmm_first"):
        env_cache = tmp_path / f"cache_{order}"  # a fresh numba cache: compile in this order
        path = tmp_path / f"{order}.npz"
        subprocess.run([sys.executable, "-c", _RUN, str(path), order], check=True,
                       env={**os.environ, "NUMBA_CACHE_DIR": str(env_cache)})
        out[order] = np.load(path)
    for key in ("history", "means", "transition_matrix"):
        np.testing.assert_array_equal(out["hmm_first"][key], out["hsmm_first"][key],
                                      err_msg=key)
