"""Borrowed views for the run loop: an array without its owner's reference count.

numba counts the references of every array a compiled function binds: each argument of a function
it calls, and each parameter of a function it inlines (the law's step takes 15 arrays), costs an
atomic increment and decrement of the owner's count, every control step. Measured with
``perf record`` on 300 BSMC runs: about 40 % of the run loop's time went to those atomics. A
borrowed view is the same data, shape and strides with no owner (numba's ``meminfo`` is null):
counting it is a test of a null pointer. Its owner must outlive it: the run loop keeps every owner
bound until its last line.
"""

from __future__ import annotations

from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrow(typingctx, arr):
    """A view of ``arr`` (same type) that holds no reference to its owner."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = cgutils.create_struct_proxy(arr)(context, builder, value=args[0])
        out = cgutils.create_struct_proxy(arr)(context, builder)
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        out.nitems = src.nitems
        out.itemsize = src.itemsize
        out.data = src.data
        out.shape = src.shape
        out.strides = src.strides
        return out._getvalue()

    return arr(arr), codegen


@njit(cache=False)
def keep(arr):
    """Nothing: a use of ``arr`` that keeps it bound (the owner of borrowed views) up to this call."""
    return arr.shape[0]
