"""Acquire loads and release stores of int64 array slots, for kernels whose threads hand work
to each other (the pipelined wavefront: gauss_seidel.gauss_seidel_wavefront_threaded).

Numba has no atomics. A plain load in a spin loop may be hoisted out of it by LLVM, and plain
stores may be moved across the stores they publish. These intrinsics emit LLVM's ``load atomic
... acquire`` and ``store atomic ... release`` (on x86-64, ordinary moves that the compiler
may not reorder across), so a thread that reads a counter published by another also sees
every store made before it was published.
"""
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import jit


def _slot(context, builder, signature, args):
    array_type = signature.args[0]
    array = context.make_array(array_type)(context, builder, args[0])
    index = context.cast(builder, args[1], signature.args[1], types.intp)
    return cgutils.get_item_pointer(context, builder, array_type, array, [index])


def _int64_vector(array) -> bool:
    return isinstance(array, types.Array) and array.ndim == 1 and array.dtype == types.int64


@intrinsic
def _load_acquire(typingctx, array, index):
    if not (_int64_vector(array) and isinstance(index, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        return builder.load_atomic(_slot(context, builder, signature, args), ordering="acquire", align=8)

    return types.int64(array, index), codegen


@intrinsic
def _store_release(typingctx, array, index, value):
    if not (_int64_vector(array) and isinstance(index, types.Integer) and isinstance(value, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        stored = context.cast(builder, args[2], signature.args[2], types.int64)
        builder.store_atomic(stored, _slot(context, builder, signature, args), ordering="release", align=8)
        return context.get_dummy_value()

    return types.void(array, index, value), codegen


@jit
def load_acquire(array, index):
    """array[index] (int64), read after every store another thread made before publishing it."""
    return _load_acquire(array, index)


@jit
def store_release(array, index, value):
    """array[index] = value (int64), after every store this thread made before it."""
    _store_release(array, index, value)


@jit
def wait_at_least(array, index, value):
    """Spin until array[index] >= value (another thread's release store); returns what it read."""
    seen = _load_acquire(array, index)
    while seen < value:
        seen = _load_acquire(array, index)
    return seen
