"""A vectorisable exp for the numba kernels: our own polynomial, the same bits everywhere.

    y = vexp(a)          # exp(a) for a in [-708, 709] (clamped outside), scalar code that
                         # LLVM vectorises inside a kernel's lane loop

Why our own.  `math.exp` is a call into libm, which keeps a lane loop scalar (the inertial
`contact` kernel's O step needs exp(-h x / mu) per lane and step).  Intel SVML would
vectorise it, but its results depend on the CPU and the runtime library found at run
time; this polynomial is plain IEEE arithmetic (adds, multiplies, one bit cast), so a
given build gives the same bits on every x86-64 (AVX2 or AVX-512) machine and at any
vector width.

Method (Cody & Waite range reduction, Taylor polynomial):
    k = round(a / ln 2),  r = a - k ln2_hi - k ln2_lo,  |r| <= ln(2)/2,
    exp(a) = 2^k (1 + r + r^2/2! + ... + r^13/13!),
the truncation below 0.347^14/14! = 4e-18, k rounded with the 1.5 * 2^52 shift trick
(vectorises without a float-to-int conversion), 2^k built in the exponent bits.  The
polynomial is evaluated by Estrin's scheme with explicit fused multiply-adds (`fma`,
llvm.fma: one rounding by definition, so the same bits with or without FMA hardware):
its dependency chain is 4 FMAs deep instead of Horner's 13, which matters because a lane
loop's throughput is bound by each lane's chain of dependent operations.
Measured against `math.exp` (tests/langevin/test_vexp.py): <= 2.2e-16 relative on
[-40, 40], <= 7e-16 on [-708, 709] (about 1 ulp; libm is correctly rounded to ~0.5 ulp).

The function is compiled *without* fast-math (its own instructions keep IEEE semantics
when LLVM inlines it into a fast-math kernel): fast-math reassociation would fold the
shift trick (t + M) - M to t and merge the two halves of ln 2.
"""
from __future__ import annotations

import numba as nb
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 to 32 bits: k * _LN2_HI is exact for |k| < 2^21
_LN2_LO = 1.90821492927058770002e-10
_SHIFT = 6755399441055744.0  # 1.5 * 2^52: t + _SHIFT rounds t to an integer (|t| < 2^51)
_SHIFT_BITS = 0x4338000000000000  # the bit pattern of _SHIFT
_A_MIN = -708.0  # exp(-708) = 3.3e-308, still normal
_A_MAX = 709.0
# 1/n!, n = 13 .. 0 (Horner from the top)
_C = (1.0 / 6227020800.0, 1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0, 1.0 / 362880.0,
      1.0 / 40320.0, 1.0 / 5040.0, 1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0)
C13, C12, C11, C10, C9, C8, C7, C6, C5, C4, C3, C2, C1, C0 = _C


@intrinsic
def _f64_bits(typingctx, x):
    """The bits of a float64 as int64 (an LLVM bitcast)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return sig, codegen


@intrinsic
def _bits_f64(typingctx, n):
    """An int64 bit pattern as float64 (an LLVM bitcast)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return sig, codegen


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c with one rounding (llvm.fma.f64: IEEE fused multiply-add, the same bits
    on every machine; a vfmadd instruction where the CPU has one, vectorisable)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)
    return sig, codegen


@nb.njit(error_model="numpy", cache=True, fastmath=False)  # set, so never inherited from a caller
def vexp(a):
    """exp(a), a clamped to [-708, 709]; ~1 ulp (module docstring).  No fast-math on
    purpose; LLVM inlines it into the kernels' lane loops, where it vectorises."""
    a = min(max(a, _A_MIN), _A_MAX)
    t = a * _LOG2E + _SHIFT  # rounds a / ln 2 to the nearest integer k (in the low bits)
    kf = t - _SHIFT
    kb = _f64_bits(t) - _SHIFT_BITS  # k as int64
    r = fma(-kf, _LN2_LO, fma(-kf, _LN2_HI, a))
    # Estrin's scheme: a dependency chain of 4 FMAs after r (Horner's is 13), which is
    # what a lane loop waits on
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    b0 = fma(fma(C3, r, C2), r2, fma(C1, r, C0))
    b1 = fma(fma(C7, r, C6), r2, fma(C5, r, C4))
    b2 = fma(fma(C11, r, C10), r2, fma(C9, r, C8))
    b3 = fma(C13, r, C12)
    p = fma(fma(b3, r4, b2), r8, fma(b1, r4, b0))
    return p * _bits_f64((kb + 1023) << 52)
