"""Loading published ``.npz`` files without executing code from them.

The NuiSI and Bütepage ``traj_data.npz`` files hold object arrays, i.e. pickles. A
restricted unpickler admits only the globals needed to rebuild numpy arrays and dtypes;
any other global (``os.system``, ``builtins.eval``, ...) is refused with a ValueError
naming the file, the member and the global. Every way a pickle names a global (GLOBAL,
STACK_GLOBAL, the copyreg extension codes) goes through ``find_class``, and dotted names
are compared whole, so attribute chains from an allowed module are refused too.
"""

from __future__ import annotations

import io
import pickle
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import MISSING

from hsmm_study.config_rules import rule
from hsmm_study.data.core import existing_path, open_regular
from hsmm_study.data.registry import DatasetSchema

_ALLOWED = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("builtins", "list"),
    ("builtins", "dict"),
    ("builtins", "tuple"),
}


#: what a malformed (not malicious) pickle can raise while the allow-list is honoured
_CORRUPT_PICKLE_ERRORS = (
    pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError, TypeError,
    KeyError, IndexError, MemoryError, OverflowError,
)


class UnsafePickleError(ValueError):
    """A pickle refers to a global outside the numpy-array allow-list."""


class _RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, file, where: str):
        super().__init__(file)
        self._where = where

    def find_class(self, module: str, name: str):
        if (module, name) not in _ALLOWED:
            raise UnsafePickleError(
                f"{self._where}: refusing to unpickle global {module}.{name}; only numpy "
                f"arrays, dtypes and plain containers are allowed"
            )
        return super().find_class(module, name)


def _read_member(data: bytes, where: str) -> np.ndarray:
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
    except ValueError as error:
        raise ValueError(f"{where}: not a .npy array ({error})") from error
    if dtype.hasobject:
        try:
            array = _RestrictedUnpickler(stream, where).load()
        except UnsafePickleError:
            raise
        except _CORRUPT_PICKLE_ERRORS as error:
            raise ValueError(
                f"{where}: corrupt pickled object array ({type(error).__name__}: {error})"
            ) from error
        if not isinstance(array, np.ndarray):
            raise ValueError(
                f"{where}: expected a pickled numpy array, found {type(array).__name__}"
            )
        return array
    count = int(np.prod(shape, dtype=np.int64))
    raw = stream.read()
    if len(raw) < count * dtype.itemsize:
        raise ValueError(
            f"{where}: truncated array data: {len(raw)} bytes for {count} x {dtype} values"
        )
    array = np.frombuffer(raw, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C").copy()


TRAIN_TEST_KEYS = ("train_data", "train_labels", "test_data", "test_labels")
#: Largest uncompressed member read by default (the published files' largest is ~5 MB).
MAX_MEMBER_BYTES = 256 * 2**20
#: Bytes inflated per step of the streaming member reader.
READ_BLOCK = 1 << 20
#: What a damaged archive raises while a member is inflated and its CRC checked.
_CORRUPT_ZIP_ERRORS = (zlib.error, zipfile.BadZipFile, EOFError, NotImplementedError)


def load_train_test(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{"train": (data, labels), "test": (data, labels)}`` of a published
    ``traj_data.npz``; a missing key or a data/label count mismatch names the file."""
    path = Path(path)
    arrays = load_npz(path, keys=TRAIN_TEST_KEYS)
    out = {}
    for split in ("train", "test"):
        data, labels = arrays[f"{split}_data"], arrays[f"{split}_labels"]
        if len(data) != len(labels):
            raise ValueError(
                f"{path}: {split}_data has {len(data)} trajectories but {split}_labels has "
                f"{len(labels)} labels"
            )
        out[split] = (data, labels)
    return out


def _inflate(archive: zipfile.ZipFile, member: str, limit: int, path: Path) -> bytes:
    """The uncompressed bytes of ``member``, inflated block by block and refused as soon as
    they pass ``limit``, whatever size its header declares; a deflate or CRC error is a
    ``ValueError`` "file F is corrupt (member M)"."""
    blocks, total = [], 0
    try:
        with archive.open(member) as stream:
            while block := stream.read(READ_BLOCK):
                total += len(block)
                if total > limit:
                    raise ValueError(
                        f"{path} member {member!r}: more than {limit} bytes uncompressed, "
                        f"above the limit (max_member_bytes); refusing to read it")
                blocks.append(block)
    except _CORRUPT_ZIP_ERRORS as error:
        raise ValueError(f"file {path} is corrupt (member {member!r}): "
                         f"{type(error).__name__}: {error}") from error
    return b"".join(blocks)


def load_npz(path: str | Path, keys=None,
             max_member_bytes: int = MAX_MEMBER_BYTES) -> dict[str, np.ndarray]:
    """The members ``keys`` (None: every member) of an ``.npz`` file; object arrays go
    through the restricted unpickler. Only a regular file is opened
    (:func:`~hsmm_study.data.core.open_regular`) and only the named members are read; a
    missing key, or a member whose uncompressed size exceeds ``max_member_bytes`` (as its
    header declares, before anything is inflated, or as it inflates), is a ``ValueError``
    naming the file and the member, and so is a member whose data or CRC is corrupt."""
    path = Path(path)
    handle = open_regular(path, ".npz archive")
    try:
        archive = zipfile.ZipFile(handle)
    except (OSError, zipfile.BadZipFile, EOFError) as error:
        handle.close()
        raise ValueError(f"cannot open {path} as an .npz archive: {error}") from error
    with handle, archive:
        members = {(m[:-4] if m.endswith(".npy") else m): m for m in archive.namelist()}
        if keys is not None:
            missing = [key for key in keys if key not in members]
            if missing:
                raise ValueError(f"{path}: missing keys {missing}; expected {tuple(keys)}, "
                                 f"found {sorted(members)}")
            members = {key: members[key] for key in keys}
        out = {}
        for key, member in members.items():
            size = archive.getinfo(member).file_size
            if size > max_member_bytes:
                raise ValueError(
                    f"{path} member {member!r}: {size} bytes uncompressed, above the limit of "
                    f"{max_member_bytes} bytes (max_member_bytes); refusing to read it"
                )
            data = _inflate(archive, member, max_member_bytes, path)
            out[key] = _read_member(data, f"{path} member {member!r}")
    return out


def numeric_array(values, where: str) -> np.ndarray:
    """``values`` as a float array of finite numbers; ``ValueError`` naming ``where`` (file
    and member) and the type found when they are not numbers (e.g. a member holding
    strings), or the first row (and column) holding a NaN or infinity."""
    array = np.asarray(values)
    if array.dtype.kind in "USV":
        raise ValueError(f"{where}: expected numbers, found {array.dtype} values")
    try:
        array = np.asarray(array, dtype=float)
    except (ValueError, TypeError) as error:
        raise ValueError(f"{where}: expected numbers, found {array.dtype} values "
                         f"({error})") from error
    bad = ~np.isfinite(array)
    if bad.any():
        at = np.argwhere(bad)[0].tolist()
        place = (f" row {at[0]}" + (f" column {at[1]}" if len(at) > 1 else "")) if at else ""
        raise ValueError(f"{where}{place}: non-finite value {float(array[tuple(at)])} "
                         f"({int(bad.sum())} in all); expected finite numbers")
    return array


@dataclass
class TrajDataConfig(DatasetSchema):
    """The keys every reader of a published ``traj_data.npz`` has, first: its name, the
    file ``root/file`` and the frame rate. A dataset's schema derives from it and sets
    its own defaults (a field set again keeps its place)."""

    root: str = MISSING
    file: str = "traj_data.npz"
    rate_hz: float = rule(MISSING, above=0)

    def input_files(self) -> list[Path]:
        """The one input file: ``root/file``."""
        return [Path(self.root) / self.file]

    def existing_file(self, what: str) -> Path:
        """``root/file`` when it exists, else a ValueError naming it and "the ``what`` file"."""
        return existing_path(self.input_files()[0], f"the {what} file {self.file} in {self.root}")
