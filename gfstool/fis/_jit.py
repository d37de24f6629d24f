"""The one numba decorator every FIS kernel uses.

numpy's float error model (x/0 is inf or nan, as in the numpy evaluator; it also lets LLVM optimise
divisions, which the default 'python' model guards with a branch and an exception). No C wrapper: the FIS
kernels are called from Python and from compiled code, never as first-class (C-callable) functions, and the
wrapper is one more function for LLVM to optimise per kernel.
"""

import numba as nb

jit = nb.njit(cache=True, error_model="numpy", no_cfunc_wrapper=True)
