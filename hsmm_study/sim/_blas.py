"""BLAS's dgemm and dgemv and LAPACK's dgesv for the compiled arm kernels, called by symbol.

They are the routines numba's ``@`` and ``np.linalg.solve`` call for float64 arrays (through
``scipy.linalg.cython_blas`` / ``cython_lapack``), so a kernel that calls them with the
arguments numba would pass gets the same numbers without compiling numba's general product
and solve machinery (about 1 s and 2 s of a kernel's first compilation). Named by symbol,
so the kernels stay cacheable. Every argument is a pointer (Fortran's convention): the
kernels pass the constant ones as ``N.ctypes`` (``trans`` "n"), ``THREE.ctypes`` (3) and so on.
"""

import llvmlite.binding
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

_int_p, _float_p = types.CPointer(types.int32), types.CPointer(types.float64)
_char_p = types.CPointer(types.uint8)


def _external(module: str, name: str, *args) -> types.ExternalFunction:
    symbol = f"hsmm_study_sim_{name}"
    llvmlite.binding.add_symbol(
        symbol, get_cython_function_address(f"scipy.linalg.cython_{module}", name))
    return types.ExternalFunction(symbol, types.void(*args))


#: dgemm(transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc): c = alpha op(a) op(b)
#: + beta c, column-major.
dgemm = _external("blas", "dgemm", _char_p, _char_p, _int_p, _int_p, _int_p, _float_p, _float_p,
                  _int_p, _float_p, _int_p, _float_p, _float_p, _int_p)
#: dgemv(trans, m, n, alpha, a, lda, x, incx, beta, y, incy): y = alpha op(a) x + beta y.
dgemv = _external("blas", "dgemv", _char_p, _int_p, _int_p, _float_p, _float_p, _int_p,
                  _float_p, _int_p, _float_p, _float_p, _int_p)
#: dgesv(n, nrhs, a, lda, ipiv, b, ldb, info): LU with partial pivoting, b overwritten.
dgesv = _external("lapack", "dgesv", _int_p, _int_p, _float_p, _int_p, _int_p, _float_p, _int_p,
                  _int_p)

# the constant arguments, one array each (``N.ctypes`` points at "n"), read by the routines only
N, T = np.frombuffer(b"n", dtype=np.uint8).copy(), np.frombuffer(b"t", dtype=np.uint8).copy()
THREE, FOUR, INC = (np.array([value], dtype=np.int32) for value in (3, 4, 1))
ALPHA, BETA = np.array([1.0]), np.array([0.0])
for _a in (N, T, THREE, FOUR, INC, ALPHA, BETA):
    _a.setflags(write=False)
