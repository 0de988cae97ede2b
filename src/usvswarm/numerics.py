"""Branch-free scalar maths shared by the numba kernels (vehicles, sensing).

:func:`sincos` uses only + and x with selects, so a loop over vehicles that calls it
vectorises (``math.sin``/``math.cos`` are calls to libm) and a SIMD lane gives the scalar
code's bits. :func:`compiled_variant` compiles one Python function several ways (serial
and ``parallel=True``) with a cache file each. :func:`prefetch` asks the CPU for a row
of an array ahead of its use (a gather whose indices are known well before its loads).
"""

from __future__ import annotations

import math
import struct
import types
from decimal import Decimal
from fractions import Fraction

import numba
import numpy as np
from llvmlite import binding, ir
from numba.core import cgutils
from numba.core import types as nbtypes
from numba.extending import intrinsic

__all__ = ["sincos", "compiled_variant", "prefetch"]

_TWO_OVER_PI = 2.0 / math.pi


#: the intrinsic's name: mangled by pointer type before LLVM 15's opaque pointers
_PREFETCH = "llvm.prefetch.p0" if binding.llvm_version_info[0] >= 15 else "llvm.prefetch.p0i8"


@intrinsic
def prefetch(typingctx, arr, i):
    """Hint the CPU to fetch row ``i`` of ``arr`` (its first element) into the caches
    (LLVM's ``llvm.prefetch``: read, high locality); no effect on any value, none on an
    index out of bounds (a prefetch never faults). For gathers whose indices are read from
    an array: the hardware prefetcher follows the index array, not the rows it names."""
    if not isinstance(arr, nbtypes.Array) or not isinstance(i, nbtypes.Integer):
        return None
    sig = nbtypes.void(arr, i)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(nbtypes.intp, 0)
        idx = [context.cast(builder, args[1], signature.args[1], nbtypes.intp)]
        idx += [zero] * (aryty.ndim - 1)
        ptr = cgutils.get_item_pointer2(context, builder, ary.data,
                                        cgutils.unpack_tuple(builder, ary.shape),
                                        cgutils.unpack_tuple(builder, ary.strides),
                                        aryty.layout, idx)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _PREFETCH)
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


def _leading_bits(x, bits):
    """``x`` with all but its leading ``bits`` significant bits cleared (float64)."""
    mask = ~((1 << (53 - bits)) - 1)
    return struct.unpack("<d", struct.pack("<Q", struct.unpack("<Q", struct.pack("<d", x))[0]
                                            & mask))[0]


def _pio2_split():
    """pi/2 = _PIO2_HI + _PIO2_MID + _PIO2_LO (Cody-Waite, from 50 decimals of pi): HI and
    MID keep 33 bits each, so k HI, k MID and x - k HI are exact for a heading's small k."""
    pio2 = Fraction(Decimal("1.57079632679489661923132169163975144209858469968755"))
    hi = _leading_bits(float(pio2), 33)
    mid = _leading_bits(float(pio2 - Fraction(hi)), 33)
    return hi, mid, float(pio2 - Fraction(hi) - Fraction(mid))


_PIO2_HI, _PIO2_MID, _PIO2_LO = _pio2_split()
# Taylor coefficients of sin (x^3 .. x^17) and cos (x^4 .. x^16); on |x| <= pi/4 the first
# omitted terms are below 1e-19 and 3e-18
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17 = [(-1) ** k / math.factorial(2 * k + 1)
                                              for k in range(1, 9)]
_C4, _C6, _C8, _C10, _C12, _C14, _C16 = [(-1) ** k / math.factorial(2 * k) for k in range(2, 9)]


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def sincos(x):
    """(sin x, cos x) without branches, within about 1 ulp for |x| < 2^20 (rad).

    x = k pi/2 + x_r with k = rint(2 x / pi), |x_r| <= pi/4 (x_r to about 1 ulp also next
    to a multiple of pi/2); sin and cos of x_r by their Taylor series (Horner), cos as
    1 - x_r^2/2 with the rounding error of that difference added back; the quadrant
    k mod 4 swaps and negates them. Only + and x (no fused multiply-add), so a SIMD lane
    gives the scalar code's bits."""
    k = np.rint(x * _TWO_OVER_PI)
    y = x - k * _PIO2_HI  # exact
    k_mid = k * _PIO2_MID  # exact
    t = y - k_mid
    xr = t + (((y - t) - k_mid) - k * _PIO2_LO)  # the rounding error of t added back
    z = xr * xr
    s = xr + xr * z * (_S3 + z * (_S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * (
        _S13 + z * (_S15 + z * _S17)))))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (
        _C12 + z * (_C14 + z * _C16)))))))
    quad = k - 4.0 * np.floor(0.25 * k)  # 0, 1, 2, 3
    odd = (quad == 1.0) | (quad == 3.0)
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if quad >= 2.0 else sn
    cs = -cs if (quad == 1.0) | (quad == 2.0) else cs
    return sn, cs


def compiled_variant(fn, suffix: str, *, parallel: bool = False, bind: dict | None = None,
                     cache: bool = True):
    """A numba kernel (``cache=True`` unless ``cache`` is False) of a copy of the Python
    function ``fn`` named ``fn.__qualname__ + suffix``: its own cache file, so one function
    can be compiled serial and ``parallel=True`` side by side (numba's cache key does not
    hold the flags).
    ``bind``: globals the copy sees instead of ``fn``'s (e.g. the threaded stages a step
    loop calls); the rest are ``fn``'s module globals as they are at the call."""
    glb = fn.__globals__ if bind is None else {**fn.__globals__, **bind}
    copy = types.FunctionType(fn.__code__, glb, fn.__name__ + suffix, fn.__defaults__,
                              fn.__closure__)
    copy.__qualname__ = fn.__qualname__ + suffix
    copy.__module__ = fn.__module__
    copy.__doc__ = fn.__doc__
    return numba.njit(cache=cache, parallel=parallel)(copy)
