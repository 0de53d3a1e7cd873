"""``prefetch(arr, i)``: a hint to the CPU to start loading the cache line of ``arr[i]`` (a 1-D
array) now, for use inside numba kernels; it changes no value (LLVM's ``llvm.prefetch``, for a
write, high locality, data cache).

The receiver's per-pixel kernels read state at the pixel of each event, and events of a dense
scene land on random pixels of a ~15 MB table: each read misses the cache, and a data-dependent
branch right after it keeps the CPU from overlapping the misses itself. Prefetching the state of
the event some tens of events ahead overlaps them (``filters._filter_band``: ~2.5x on
``bench-dense``: docs/results/measured.md, issue 17's row "filter kernel alone", 217-284 -> 82-103
ns/event).
"""

from __future__ import annotations

import llvmlite.binding as llvm
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# the intrinsic's name is mangled by its pointer type: opaque pointers from LLVM 15 on
_NAME = "llvm.prefetch.p0" if llvm.llvm_version_info[0] >= 15 else "llvm.prefetch.p0i8"


@intrinsic
def prefetch(typingctx, arr, idx):
    """Prefetch ``arr[idx]`` (no bounds check: ``idx`` must be a valid index)."""
    if not isinstance(arr, types.Array) or arr.ndim != 1 or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]], wraparound=False)
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            _NAME)
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(1), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen
