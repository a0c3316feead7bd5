"""Bitwise comparison of the models' compiled kernels between two code versions.

``record FILE``: runs the fast ``tests/models`` set with every top-level kernel of
``hsmm_study.models`` (``_kernels``, ``durations``, ``em``) wrapped to keep copies of the
inputs and outputs of its first calls per signature, then fits the HSMM and the HMM on the
NuiSI training sets (when ``../shared/data`` is present) and on generated data, keeping
every fit's log-likelihood trace and fitted parameters; pickles all of it into FILE.
``compare FILE``: calls the kernels of this checkout on the recorded inputs and refits the
same models; prints per kernel the calls compared and how many differ in any bit (NaNs
compare by their bits too), per fit whether trace and parameters are bitwise the same.
Exit status 1 on any difference. Run it with the checkout as the working directory::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/kernel_bits.py record /tmp/main_bits.pkl
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/kernel_bits.py compare /tmp/main_bits.pkl
"""

from __future__ import annotations

import argparse
import importlib
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

#: kernels called from Python (callees of other kernels cannot be wrapped)
KERNELS = {
    "hsmm_study.models._kernels": (
        "hmm_forward", "hmm_forward_up", "hmm_forward_log", "hmm_backward", "hmm_backward_log",
        "hmm_filter_step_log", "hsmm_forward", "hsmm_forward_up", "hsmm_forward_log",
        "hsmm_backward", "hsmm_backward_log", "hsmm_filter_step_log", "hmm_viterbi",
        "hsmm_viterbi", "gaussian_log_density"),
    "hsmm_study.models.durations": (
        "_tables_kernel", "_spread_kernel", "_clipped_counts", "_gaussian_mle_rows"),
    "hsmm_study.models.em": (
        "_moment_sums", "_gaussians_from_sums", "_prior_trace", "_symmetrised_plus_diagonal"),
}
#: recorded calls per kernel and signature, and the largest input recorded (bytes)
CALLS_PER_SIGNATURE, MAX_BYTES = 40, 4_000_000


def _bits(x):
    """A comparable form of a kernel output: arrays as (dtype, shape, bytes)."""
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, np.ascontiguousarray(x).tobytes())
    if isinstance(x, tuple):
        return tuple(_bits(v) for v in x)
    if isinstance(x, float):
        return np.float64(x).tobytes()
    return x


def _restore(x):
    """Unpickled arrays are writeable: give back the recorded flag (part of the type)."""
    if isinstance(x, tuple) and len(x) == 2 and x[0] == "array":
        a = np.array(x[1][0])  # a copy: an unpickled array may be read-only
        a.setflags(write=x[1][1])
        return a
    if isinstance(x, tuple):
        return tuple(_restore(v) for v in x)
    return x


def _storable(x):
    """A copy of a kernel's arguments with each array's writeable flag (part of its type)."""
    if isinstance(x, np.ndarray):
        return ("array", (np.array(x), x.flags.writeable))
    if isinstance(x, tuple):
        return tuple(_storable(v) for v in x)
    return x


def _signature(args) -> tuple:
    return tuple((a.dtype.str, a.ndim, a.flags.writeable) if isinstance(a, np.ndarray)
                 else type(a).__name__ for a in args)


class Recorder:
    """Wraps the kernels; ``calls[name]`` holds (args, output bits) of the first calls."""

    def __init__(self):
        self.calls: dict[str, list] = {}
        self.counts: dict[tuple, int] = {}
        for mod_name, names in KERNELS.items():
            mod = importlib.import_module(mod_name)
            for name in names:
                setattr(mod, name, self._wrap(f"{mod_name}.{name}", getattr(mod, name)))

    def _wrap(self, key, kernel):
        recorder = self

        class Wrapped:  # the dispatcher's attributes (signatures, py_func, ...) stay visible
            def __init__(self):
                self.__wrapped__ = kernel  # not a class attribute: dispatchers bind there

            def __getattr__(self, attr):
                return getattr(kernel, attr)

            def __call__(self, *args):
                return recorder._call(key, kernel, args)

        return Wrapped()

    def _call(self, key, kernel, args):
        sig = (key, _signature(args))
        n = self.counts.get(sig, 0)
        size = sum(a.nbytes for a in args if isinstance(a, np.ndarray))
        keep = n < CALLS_PER_SIGNATURE and size <= MAX_BYTES
        before = _storable(args) if keep else None
        out = kernel(*args)
        if keep:
            self.counts[sig] = n + 1
            self.calls.setdefault(key, []).append((before, _bits(out)))
        return out


def _fits():
    """Fitted models on NuiSI (if present) and generated data: name -> (trace, params)."""
    from bench_models import _nuisi_training_sets

    from hsmm_study.models.hmm import GaussianHMM
    from hsmm_study.models.hsmm import GaussianHSMM

    sets = list(_nuisi_training_sets())
    rng = np.random.default_rng(19)
    means = rng.normal(scale=3.0, size=(4, 3))
    for i, n_states in enumerate((3, 4)):
        seqs = [means[(np.arange(60 + 7 * j) // (9 + i)) % 4] + rng.normal(size=(60 + 7 * j, 3))
                for j in range(5)]
        sets.append((f"generated-{n_states}", seqs, n_states, {}))
    out = {}
    for name, sequences, k, kwargs in sets:
        X, lengths = np.vstack(sequences), np.array([len(s) for s in sequences])
        for label, cls in (("hsmm", GaussianHSMM), ("hmm", GaussianHMM)):
            kw = kwargs if label == "hsmm" else {
                key: v for key, v in kwargs.items() if key in GaussianHMM(k).get_params()}
            model = cls(k, **kw).fit(X, lengths)
            params = {f: np.asarray(v) for f, v in vars(model.params_).items()
                      if isinstance(v, np.ndarray)}
            trace = np.asarray(model.monitor_.history, dtype=float)
            out[f"{name}/{label}"] = (trace.tobytes(), {f: _bits(v) for f, v in params.items()},
                                      float(trace[-1]), len(trace))
    return out


def record(path: Path) -> None:
    import pytest

    recorder = Recorder()
    code = pytest.main(["-q", "-m", "not slow", "-p", "no:cacheprovider", "-x",
                        str(ROOT / "tests" / "models")])
    if code != 0:
        raise SystemExit(f"tests/models failed ({code}): nothing recorded")
    calls = recorder.calls
    for mod_name, names in KERNELS.items():  # unwrap before the fits (no recording there)
        mod = importlib.import_module(mod_name)
        for name in names:
            setattr(mod, name, getattr(mod, name).__wrapped__)
    with open(path, "wb") as f:
        pickle.dump({"calls": calls, "fits": _fits()}, f)
    print(f"recorded {sum(map(len, calls.values()))} calls of {len(calls)} kernels into {path}")


def compare(path: Path) -> int:
    with open(path, "rb") as f:
        data = pickle.load(f)
    bad = 0
    for key, calls in sorted(data["calls"].items()):
        mod_name, name = key.rsplit(".", 1)
        kernel = getattr(importlib.import_module(mod_name), name)
        differ = sum(_bits(kernel(*_restore(args))) != want for args, want in calls)
        bad += differ
        print(f"{key}: {len(calls)} calls, {differ} differ")
    fits = _fits()
    for name, want in sorted(data["fits"].items()):
        got = fits.get(name)
        if got is None:  # recorded with ../shared/data, compared without it
            bad += 1
            print(f"fit {name}: not run here (no data)")
            continue
        same = got[:2] == want[:2]
        bad += not same
        print(f"fit {name}: final log-likelihood {got[2]!r} after {got[3]} iterations, "
              f"{'bitwise the same' if same else 'DIFFERENT from ' + repr(want[2:])}")
    print("all bitwise the same" if not bad else f"{bad} differences")
    return int(bad > 0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("record", "compare"))
    parser.add_argument("file", type=Path)
    args = parser.parse_args()
    if args.mode == "record":
        record(args.file)
        return 0
    return compare(args.file)


if __name__ == "__main__":
    raise SystemExit(main())
