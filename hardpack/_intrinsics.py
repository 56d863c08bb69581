"""Two CPU instructions that numba does not expose, as LLVM intrinsics for ``@njit`` code.

- :func:`cycles`: the time-stamp counter (``llvm.readcyclecounter``), by which relax's
  multi-threaded step measures its blocks (the ticks move the block boundary, never a result);
- :func:`prefetch`: a software prefetch of one cache line (``llvm.prefetch``), by which the LS
  event loop asks for the rows of the next predictions' neighbours while it still works on the
  current event (docs/generator.md, "Large N").  A prefetch changes no value, only when a line
  arrives, so kernels that use it keep their bits.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def cycles(typingctx):
    """The CPU's time-stamp counter (``llvm.readcyclecounter``), int64 ticks: the per-block timing
    by which the engine balances the multi-threaded step's blocks (wall time only moves the split)."""

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        return builder.call(cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter"), [])

    return types.int64(), codegen


@intrinsic
def prefetch(typingctx, arr, i):
    """Prefetch the cache line that holds ``arr[i, 0, ...]`` into every cache level.

    ``arr`` is any numba array, ``i`` an integer (of any width) along its first axis; it is not
    checked and not wrapped (a prefetch of an address outside the array does not fault, but is
    useless).  Compiles to one ``prefetcht0`` on x86-64: a read hint with the highest locality
    (``llvm.prefetch(ptr, rw=0, locality=3, cache=data)``).
    """

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        first = context.cast(builder, args[1], signature.args[1], types.intp)
        idx = [first] + [context.get_constant(types.intp, 0)] * (aryty.ndim - 1)
        shape = cgutils.unpack_tuple(builder, ary.shape)
        strides = cgutils.unpack_tuple(builder, ary.strides)
        ptr = cgutils.get_item_pointer2(context, builder, ary.data, shape, strides, aryty.layout, idx, wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    if not isinstance(arr, types.Array) or not isinstance(i, types.Integer):
        return None  # numba then reports the call's types as unsupported
    return types.void(arr, i), codegen
