"""exp(x) as arithmetic that LLVM can turn into SIMD instructions (the sigmoid's exp).

Taichi's ``ti.exp`` on the CPU is a call to the C library, one cell at a time: the
per-cell update of the field spent about two thirds of its time in it. Written out as
plain arithmetic (Cody-Waite range reduction and a Taylor polynomial), the UPDATE_LANES
cells of a chunk become one vector computation (``NeuralField._update_chunk``): a sigmoid took 0.82
ns with 8 lanes against 3.29 with ``ti.exp`` on the development CPU in f32 (3.11 against
4.47 in f64), but 5.72 when not vectorised, so the few scalar tail cells of a run cost
more than ``ti.exp`` would (``python studies/field/bench_sigmoid.py [--precision f64]``).

    exp(x) = 2^n exp(r),  n = floor(x / ln 2 + 1/2),  r = x - n ln 2 in [-ln 2 / 2, ln 2 / 2]

exp(r) by its Taylor series: degree 7 in f32 (truncation |r|^8 / 8! < 6e-9, under half an
f32 ulp), 13 in f64 (< 5e-18); 2^n built in the exponent bits. ln 2 in two parts so that
n ln 2 is exact in the high part; Taichi's fast math may fold the two (measured: 4e-6
relative error at |x| = 72 in f32), which the sigmoid does not feel, its slope there being
e^-72 times smaller. The argument is clamped where 2^n would leave the normal range: the
sigmoid is saturated long before (exp(-87) = 1.6e-38).
"""

import math

import taichi as ti

LN2_F32 = (0.693145751953125, 1.428606765330187e-06)  # 16-bit high part and the rest
LN2_F64 = (6.93147180369123816490e-01, 1.90821492927058770002e-10)  # fdlibm's split
CLAMP_F32, CLAMP_F64 = 87.0, 708.0
INV_LN2 = 1.0 / math.log(2.0)
DEGREE_F32, DEGREE_F64 = 7, 13


def _f64() -> bool:
    return ti.lang.impl.get_runtime().default_fp == ti.f64


def taylor(degree: int) -> list[float]:
    return [1.0 / math.factorial(k) for k in range(degree + 1)]


@ti.func
def exp(x):
    """e^x in the default float type, for one value (vectorised by LLVM across a chunk)."""
    f64 = ti.static(_f64())
    hi, lo = ti.static(LN2_F64 if f64 else LN2_F32)
    clamp = ti.static(CLAMP_F64 if f64 else CLAMP_F32)
    c = ti.static(taylor(DEGREE_F64 if f64 else DEGREE_F32))
    t = ti.min(ti.max(x, -clamp), clamp)
    n = ti.floor(t * INV_LN2 + 0.5)
    r = (t - n * hi) - n * lo
    p = c[-1] * r + c[-2]
    for k in ti.static(range(len(c) - 3, -1, -1)):
        p = p * r + c[k]
    scale = 0.0
    if ti.static(f64):
        scale = ti.bit_cast((ti.cast(n, ti.i64) + 1023) << 52, ti.f64)
    else:
        scale = ti.bit_cast((ti.cast(n, ti.i32) + 127) << 23, ti.f32)
    return p * scale
