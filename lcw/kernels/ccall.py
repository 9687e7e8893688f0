"""Calls of C functions by their address, from compiled (``njit``) code.

A kernel that calls a C library (MuJoCo's ``mj_step``, libm's ``pow``) takes the function's address as an
argument (``ctypes.cast(lib.f, ctypes.c_void_p).value``) and calls it through one of these: the address is
data, not a global of the kernel, so the kernel is cached like any other (a ``ctypes`` function object
called from ``njit`` code would be baked into the machine code, and Numba does not cache that). Pointers are
passed as integer addresses (``array.ctypes.data``, the bindings' ``_address``). The caller answers for the
address and the signature: a wrong one is undefined behaviour, as in C.
"""

from __future__ import annotations

from typing import Any

from lcw.kernels import AVAILABLE

if AVAILABLE:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    def _pointer(builder, value):  # noqa: ANN001
        return builder.inttoptr(value, ir.IntType(8).as_pointer())

    def _call_pp(typingctx, fn, a, b):  # noqa: ANN001
        """``void f(void *a, void *b)`` at the address ``fn`` (e.g. ``mj_step(m, d)``)."""
        sig = types.void(types.uintp, types.uintp, types.uintp)

        def codegen(context, builder, signature, args):  # noqa: ANN001
            f, x, y = args
            p = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [p, p])
            builder.call(builder.inttoptr(f, fnty.as_pointer()), [_pointer(builder, x), _pointer(builder, y)])
            return context.get_dummy_value()

        return sig, codegen

    call_pp: Any = intrinsic(_call_pp)

    def _call_ppip(typingctx, fn, a, b, i, c):  # noqa: ANN001
        """``void f(void *a, void *b, int i, void *c)`` at the address ``fn`` (e.g. ``mj_contactForce``)."""
        sig = types.void(types.uintp, types.uintp, types.uintp, types.int32, types.uintp)

        def codegen(context, builder, signature, args):  # noqa: ANN001
            f, x, y, k, z = args
            p = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [p, p, ir.IntType(32), p])
            target = builder.inttoptr(f, fnty.as_pointer())
            builder.call(target, [_pointer(builder, x), _pointer(builder, y), k, _pointer(builder, z)])
            return context.get_dummy_value()

        return sig, codegen

    call_ppip: Any = intrinsic(_call_ppip)

    def _call_d_d(typingctx, fn, x):  # noqa: ANN001
        """``double f(double x)`` at the address ``fn`` (e.g. libm's ``sin``)."""
        sig = types.float64(types.uintp, types.float64)

        def codegen(context, builder, signature, args):  # noqa: ANN001
            f, v = args
            fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()])
            return builder.call(builder.inttoptr(f, fnty.as_pointer()), [v])

        return sig, codegen

    call_d_d: Any = intrinsic(_call_d_d)

    def _call_d_dd(typingctx, fn, x, y):  # noqa: ANN001
        """``double f(double x, double y)`` at the address ``fn`` (e.g. libm's ``pow``)."""
        sig = types.float64(types.uintp, types.float64, types.float64)

        def codegen(context, builder, signature, args):  # noqa: ANN001
            f, v, w = args
            fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType(), ir.DoubleType()])
            return builder.call(builder.inttoptr(f, fnty.as_pointer()), [v, w])

        return sig, codegen

    call_d_dd: Any = intrinsic(_call_d_dd)


__all__ = ["call_d_d", "call_d_dd", "call_pp", "call_ppip"]
