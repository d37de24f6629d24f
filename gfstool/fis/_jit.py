"""The one numba decorator every FIS kernel uses.

numpy's float error model (x/0 is inf or nan, as in the numpy evaluator; it also lets LLVM optimise
divisions, which the default 'python' model guards with a branch and an exception). No C wrapper: the FIS
kernels are called from Python and from compiled code, never as first-class (C-callable) functions, and the
wrapper is one more function for LLVM to optimise per kernel.
"""

import numba as nb

jit = nb.njit(cache=True, error_model="numpy", no_cfunc_wrapper=True)

#: the small levels of the classic path, inlined into their callers at numba IR level: a call of a compiled
#: function that takes arrays costs their reference counting and an argument struct each, more than the
#: arithmetic of a small FIS (issue 11). The order of floating-point operations
#: is that of the code as written, so the numbers are the same.
jit_inline = nb.njit(cache=True, error_model="numpy", inline="always")
