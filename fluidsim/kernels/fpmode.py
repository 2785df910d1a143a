"""Flush subnormal floats to zero: the x86 MXCSR's FTZ and DAZ bits, per thread.

A float32 below 1.18e-38 (float64: 2.2e-308) is subnormal, and on many x86 cores every
operation that reads or makes one takes a microcode path: on the Intel Xeon of issue 7's
measurements a loop over subnormals ran 23x slower, and the uniform plume's frame doubled as
its empty far field decayed through them. With FTZ (results flush to zero) and DAZ (inputs
read as zero) set, the core never meets one. C programs get this from ``-ffast-math`` at
start-up; numba has no flag for it, so ``mxcsr_update`` reads and writes the register through
LLVM's ``llvm.x86.sse.stmxcsr``/``ldmxcsr`` intrinsics.

The bits belong to a thread. ``set_flush`` sets them in the calling thread and in each of
numba's worker threads (a parallel loop with one chunk per thread), then reads every thread's
register back and raises if one missed it. The runner sets them for a trial that asks
(``flush_subnormals: true``) and restores the previous state after it: everything the thread
computes in between flushes, numpy's diagnostics included. x86-64 only.
"""
from __future__ import annotations

import platform

import numpy as np
from llvmlite import ir
from numba import get_num_threads, get_thread_id, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import jit, jit_parallel

FTZ = 0x8000
"""MXCSR bit 15: results that would be subnormal are zero."""
DAZ = 0x0040
"""MXCSR bit 6: subnormal inputs are read as zero."""
FLUSH = FTZ | DAZ
SUPPORTED = platform.machine().lower() in ("x86_64", "amd64")
"""Whether this machine has an MXCSR (x86-64)."""


@intrinsic
def _mxcsr_update(typingctx, set_bits, keep_mask):
    """MXCSR = (MXCSR & keep_mask) | set_bits; returns the old MXCSR."""
    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        fnty = ir.FunctionType(ir.VoidType(), [slot.type])
        store = cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse.stmxcsr")
        load = cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse.ldmxcsr")
        builder.call(store, [slot])
        old = builder.load(slot)
        builder.store(builder.or_(builder.and_(old, args[1]), args[0]), slot)
        builder.call(load, [slot])
        return old

    return types.uint32(types.uint32, types.uint32), codegen


@jit
def mxcsr_update(set_bits, keep_mask):
    """The calling thread's MXCSR = (MXCSR & keep_mask) | set_bits; returns the old value."""
    return _mxcsr_update(set_bits, keep_mask)


@jit_parallel
def _mxcsr_update_threads(set_bits, keep_mask, seen):
    """Update every worker thread's MXCSR (one chunk of the loop per thread) and record each
    thread's new value in seen[thread id]."""
    for chunk in prange(seen.shape[0]):
        mxcsr_update(set_bits, keep_mask)
        seen[get_thread_id()] = mxcsr_update(np.uint32(0), np.uint32(0xFFFFFFFF))


def _update(set_bits: int, keep_mask: int) -> int:
    old = int(mxcsr_update(np.uint32(set_bits), np.uint32(keep_mask)))
    threads = get_num_threads()
    if threads > 1:
        seen = np.zeros(threads, np.uint32)
        for _ in range(8):  # every thread takes a chunk of a static schedule; retry if one did not
            _mxcsr_update_threads(np.uint32(set_bits), np.uint32(keep_mask), seen)
            if all((int(value) & keep_mask) | set_bits == int(value) for value in seen):
                break
        else:
            raise RuntimeError(f"could not set the MXCSR of every numba thread (saw {[hex(int(v)) for v in seen]})")
    return old


def set_flush(on: bool) -> bool:
    """Flush subnormals to zero (on) or not, in this thread and numba's; returns whether they were."""
    if not SUPPORTED:
        raise RuntimeError(f"flush_subnormals needs an x86-64 CPU (this is {platform.machine()})")
    old = _update(FLUSH, 0xFFFFFFFF) if on else _update(0, ~FLUSH & 0xFFFFFFFF)
    return bool(old & FLUSH == FLUSH)


def flushing() -> bool:
    """Does this thread flush subnormals to zero now?"""
    return SUPPORTED and bool(int(mxcsr_update(np.uint32(0), np.uint32(0xFFFFFFFF))) & FLUSH == FLUSH)


@jit
def count_subnormal_bits(bits, exponent_mask, mantissa_mask):
    """How many of these IEEE bit patterns are subnormal: a zero exponent, a nonzero mantissa.
    Read as integers, so the count holds while DAZ makes the FPU read them as zero."""
    count = 0
    for k in range(bits.shape[0]):
        if bits[k] & exponent_mask == 0 and bits[k] & mantissa_mask != 0:
            count += 1
    return count


_MASKS = {np.dtype(np.float32): (np.uint32, np.uint32(0x7F800000), np.uint32(0x007FFFFF)),
          np.dtype(np.float64): (np.uint64, np.uint64(0x7FF0000000000000), np.uint64(0x000FFFFFFFFFFFFF))}


def subnormal_share(arrays) -> float:
    """The share of the values in these float arrays that are subnormal, for diagnostics outside a
    timed frame (no temporaries: one pass over each array's bits)."""
    total = count = 0
    for a in arrays:
        masks = _MASKS.get(a.dtype)
        if masks is None or a.size == 0:
            continue
        view, exponent, mantissa = masks
        count += int(count_subnormal_bits(np.ascontiguousarray(a).reshape(-1).view(view), exponent, mantissa))
        total += a.size
    return count / total if total else 0.0
