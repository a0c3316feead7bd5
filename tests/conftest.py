"""Shared test fixtures: headless plotting, one BLAS thread, a bytecode cache, a cheaper
cyclic garbage collector, a roomy frame stack, and the shared real data."""

import gc
import os
import sys
import types

# Write bytecode even where PYTHONDONTWRITEBYTECODE=1 is set (as on the project's VMs): the
# CLI tests' subprocesses then read the package's compiled modules instead of compiling
# them again, and the next run collects faster. __pycache__/ is ignored by git.
sys.dont_write_bytecode = False

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path  # noqa: E402

import matplotlib  # noqa: E402
import pytest  # noqa: E402

matplotlib.use("Agg")

REPO_ROOT = Path(__file__).resolve().parents[1]
#: ``../shared/data`` beside the checkout (CI and every developer have it).
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"


def shared_path(*parts: str) -> Path:
    """A path inside ``../shared/data``; the calling test is skipped when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not found at {path} (expected ../shared/data beside the repo)")
    return path


#: Young-generation threshold of the test session's collector (CPython's default is 700).
GC_YOUNG_THRESHOLD = 20_000

# No cyclic collection while the test modules are imported (collection): its full passes
# walked the growing heap of numba, scipy, sklearn, matplotlib and Hydra several times
# (0.6 s CPU of the warm run); the one full pass below, before the freeze, remains.
gc.disable()


def pytest_collection_finish(session):
    """Collect once (the collector was off since this file's import), freeze what
    collection imported (numba, scipy, sklearn, matplotlib, Hydra: about 270 000 objects)
    out of the cyclic collector's reach, and collect the young generation less often.
    numba's compiler makes many short-lived cycles, and every full collection walked the
    whole heap: in a fresh clone 45 full collections took 11.7 s of the fast set's 72 s
    CPU (`docs/DEVELOPING.md`). The tests see the same objects; only when cyclic garbage
    is found changes."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(GC_YOUNG_THRESHOLD, *gc.get_threshold()[1:])
    gc.enable()


#: Slots (8 bytes each) of the frame the tests run above (``pytest_runtestloop``).
ROOMY_SLOTS = 1 << 16


def _call(function, *args):
    return function(*args)


# CPython 3.11 keeps Python frames in 16 KiB chunks and unmaps a chunk when its first frame
# returns: a call at a chunk's boundary maps and unmaps it each time. Below pytest's frames
# numba's compiler crossed a boundary 32 900 times compiling ``retarget._track`` (13 600
# in a plain process), about 7 us each. A frame this large gets a 1 MiB chunk of its own
# whose free half holds its callees' frames; its pages are touched only as they are used.
_call_roomy = types.FunctionType(
    _call.__code__.replace(co_stacksize=_call.__code__.co_stacksize + ROOMY_SLOTS),
    globals(), "_call_roomy")


@pytest.hookimpl(tryfirst=True)
def pytest_runtestloop(session):
    """Run the test loop (the other ``pytest_runtestloop`` implementations, in pluggy's
    order) from :data:`_call_roomy`'s frame, so the tests' frames stay in one chunk."""
    for impl in reversed(session.config.hook.pytest_runtestloop.get_hookimpls()):
        if impl.wrapper or impl.hookwrapper or impl.function is pytest_runtestloop:
            continue
        result = _call_roomy(impl.function, *[{"session": session}[a] for a in impl.argnames])
        if result is not None:
            return result
    return None


def pytest_configure(config):
    """``HSMM_COMPILE_REPORT=1``: list the numba compilation of the session at its end
    (``tests/compile_report.py``)."""
    if os.environ.get("HSMM_COMPILE_REPORT"):
        from tests.compile_report import CompileReport

        config.pluginmanager.register(CompileReport(), "hsmm-compile-report")


@pytest.fixture
def shared_data() -> Path:
    """The ``../shared/data`` folder, or a skip naming where it was looked for."""
    return shared_path()


@pytest.fixture
def rng():
    import numpy as np

    return np.random.default_rng(12345)
