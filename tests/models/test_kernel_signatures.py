"""Each kernel compiles once: EM (writable working arrays) and a fitted model's frozen
parameters reach the kernels with one numba type (``exactness.read_only``)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hsmm_study.models.exactness import read_only

#: Fit, score and decode both model kinds in a fresh process (no other test's calls), then
#: print every kernel that holds more than one compiled signature.
_CHILD = """
import numpy as np
from hsmm_study.models import GaussianHMM, GaussianHSMM, _kernels
rng = np.random.default_rng(0)
X = np.cumsum(rng.normal(size=(300, 4)), axis=0)
for cls in (GaussianHSMM, GaussianHMM):
    model = cls(4, n_iter=3).fit(X, [150, 150])
    model.score(X[:150])
    model.score(X[:150] * 1e3)  # far from the data: the certification and log-space passes
compiled = {name: len(getattr(getattr(_kernels, name), "signatures", ()))
            for name in dir(_kernels)}
twice = {name: n for name, n in compiled.items() if n > 1}
print(twice)
"""


def test_read_only_is_a_frozen_contiguous_view_that_keeps_the_values():
    writable = np.arange(6.0).reshape(2, 3)
    frozen = read_only(writable)
    assert not frozen.flags.writeable and frozen.flags.c_contiguous
    assert np.shares_memory(frozen, writable) and writable.flags.writeable
    np.testing.assert_array_equal(frozen, writable)
    transposed = read_only(writable.T)  # not contiguous: copied, still frozen
    assert transposed.flags.c_contiguous and not transposed.flags.writeable


@pytest.mark.slow
def test_fit_then_score_compiles_each_kernel_once():
    done = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip().splitlines()[-1] == "{}"
