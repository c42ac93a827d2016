"""Eight candidates at a time for the pair loop's compaction (:mod:`.kernel`).

``compact_lanes`` is a numba intrinsic written in LLVM IR: it loads LANES consecutive robots
(masked loads, so nothing past the range is read), computes d = p_b - p_a, its squared
length and (v_a - v_b) . d for every lane, and compress-stores the lanes closer than
P (``llvm.masked.compressstore``, one ``vcompresspd`` on AVX-512) into the scratch rows,
returning how many it kept. The arithmetic is the scalar loop's, operation for operation
(IEEE fsub / fmul / fadd, no contraction into fused multiply-adds), so both give the same
bits; LLVM lowers the masked operations to scalar code on CPUs without them, which is
correct but slower, so :data:`SIMD_COMPACTION` enables the intrinsic only where the host
CPU has AVX-512 F and VL (the kernel then keeps its scalar loop).
"""

from __future__ import annotations

from typing import Any

import numba
from llvmlite import binding as llvm
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _host_has_avx512() -> bool:
    """Whether numba compiles for this CPU (no ``NUMBA_CPU_NAME``) and it has AVX-512 F
    and VL."""
    config: Any = numba.config
    if config.CPU_NAME or config.CPU_FEATURES:
        return False  # compiling for another (e.g. generic) target
    try:
        llvm.initialize_native_target()
        features = llvm.get_host_cpu_features()
    except Exception:  # noqa: BLE001 - any failure: keep the portable scalar loop
        return False
    return bool(features.get("avx512f")) and bool(features.get("avx512vl"))


SIMD_COMPACTION = _host_has_avx512()
"""Whether the kernel compacts candidates with :func:`compact_lanes` (else a scalar loop)."""

LANES = 8
"""Candidates per :func:`compact_lanes` call (8 doubles: one AVX-512 register; 8 was
1.5-3 % faster than 4 on the peers workload)."""

_MASKV = ir.VectorType(ir.IntType(1), LANES)
_F64V = ir.VectorType(ir.DoubleType(), LANES)
_I64V = ir.VectorType(ir.IntType(64), LANES)
_IMASK = ir.IntType(LANES)
_I32 = ir.IntType(32)


def _splat(builder: ir.IRBuilder, value: ir.Value, vty: ir.VectorType) -> ir.Value:
    vec = ir.Constant(vty, ir.Undefined)
    for lane in range(vty.count):
        vec = builder.insert_element(vec, value, ir.Constant(_I32, lane))
    return vec


def _fn(builder: ir.IRBuilder, name: str, ret: ir.Type, args: list[ir.Type]) -> Any:
    return cgutils.get_or_insert_function(builder.module, ir.FunctionType(ret, args), name)


@intrinsic
def compact_lanes(
    typingctx: Any,
    sx: Any,
    sy: Any,
    svx: Any,
    svy: Any,
    first: Any,
    live: Any,
    xa: Any,
    ya: Any,
    vxa: Any,
    vya: Any,
    p2: Any,
    bdx: Any,
    bdy: Any,
    bdv: Any,
    hit: Any,
    k: Any,
) -> Any:
    """Robots first .. first + LANES - 1 (sorted positions; lanes >= ``live`` are off) against
    robot a at (xa, ya) with velocity (vxa, vya): those with |d|^2 < p2 get d x, d y,
    (v_a - v_b) . d and their position written at bdx/bdy/bdv/hit[k:], in lane order;
    returns how many (0 to LANES). Arrays: float64 C rows, hit intp."""
    sig = types.intp(sx, sy, svx, svy, first, live, xa, ya, vxa, vya, p2, bdx, bdy, bdv, hit, k)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> ir.Value:
        (sx_, sy_, svx_, svy_, first_, live_, xa_, ya_, vxa_, vya_, p2_) = args[:11]
        bdx_, bdy_, bdv_, hit_, k_ = args[11:]

        def data(pos: int, value: ir.Value) -> ir.Value:
            return context.make_array(signature.args[pos])(context, builder, value).data

        lanes = ir.Constant(_I64V, list(range(LANES)))
        live_mask = builder.icmp_signed("<", lanes, _splat(builder, live_, _I64V))
        masked_load = _fn(
            builder,
            f"llvm.masked.load.v{LANES}f64.p0",
            _F64V,
            [_F64V.as_pointer(), _I32, _MASKV, _F64V],
        )
        zero = ir.Constant(_F64V, [0.0] * LANES)

        def load(pos: int, value: ir.Value) -> ir.Value:
            ptr = builder.bitcast(builder.gep(data(pos, value), [first_]), _F64V.as_pointer())
            return builder.call(masked_load, [ptr, ir.Constant(_I32, 8), live_mask, zero])

        x, y, vx, vy = load(0, sx_), load(1, sy_), load(2, svx_), load(3, svy_)
        dx = builder.fsub(x, _splat(builder, xa_, _F64V))
        dy = builder.fsub(y, _splat(builder, ya_, _F64V))
        # the scalar loop's (vxa - vx) * dx + (vya - vy) * dy and dx * dx + dy * dy
        dv = builder.fadd(
            builder.fmul(builder.fsub(_splat(builder, vxa_, _F64V), vx), dx),
            builder.fmul(builder.fsub(_splat(builder, vya_, _F64V), vy), dy),
        )
        d2 = builder.fadd(builder.fmul(dx, dx), builder.fmul(dy, dy))
        keep = builder.and_(builder.fcmp_ordered("<", d2, _splat(builder, p2_, _F64V)), live_mask)
        store_f = _fn(
            builder,
            f"llvm.masked.compressstore.v{LANES}f64",
            ir.VoidType(),
            [_F64V, ir.DoubleType().as_pointer(), _MASKV],
        )
        store_i = _fn(
            builder,
            f"llvm.masked.compressstore.v{LANES}i64",
            ir.VoidType(),
            [_I64V, ir.IntType(64).as_pointer(), _MASKV],
        )
        for pos, value, vec in ((11, bdx_, dx), (12, bdy_, dy), (13, bdv_, dv)):
            builder.call(store_f, [vec, builder.gep(data(pos, value), [k_]), keep])
        index = builder.add(_splat(builder, first_, _I64V), lanes)
        builder.call(store_i, [index, builder.gep(data(14, hit_), [k_]), keep])
        ctpop = _fn(builder, f"llvm.ctpop.i{LANES}", _IMASK, [_IMASK])
        count = builder.call(ctpop, [builder.bitcast(keep, _IMASK)])
        return builder.zext(count, ir.IntType(64))

    return sig, codegen
