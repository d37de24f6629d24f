"""Exact affinity of a ``case: ode`` plant, read from its expression trees (``gfstool.expr``), and its matrices.

``degree(expr, variables)`` is the polynomial degree of an expression in ``variables`` by structure alone: a
name outside ``variables`` (a param, a gain, ``pi``) and a number are constants (0), a variable is 1, ``+ -``
take the larger degree, ``*`` adds them, ``/`` and ``**`` need a constant divisor / exponent (``x ** 1`` is
1), and a function call, a comparison or a power of a variable is ``NONAFFINE`` unless every argument is
constant; ``t`` is ``NONAFFINE`` (a time-varying plant). So degree <= 1 proves the expression affine in the
variables for every value of the constants; it never guesses from sample values. An expression that is affine
only after cancellation (``x * x - x * x``) is refused.

``affine_model(plant_spec, params)`` gives dx/dt = A x + B u + c for one params row: the coefficients are the
differences at unit vectors of the expressions proven affine (exact up to rounding).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from gfstool.expr import compile_expr

NONAFFINE = 2


def _deg(node: ast.AST, variables: frozenset[str]) -> int:
    if isinstance(node, ast.Expression):
        return _deg(node.body, variables)
    if isinstance(node, ast.Constant):
        return 0
    if isinstance(node, ast.Name):
        if node.id == "t":
            return NONAFFINE
        return 1 if node.id in variables else 0
    if isinstance(node, ast.UnaryOp):
        return _deg(node.operand, variables)
    if isinstance(node, ast.BinOp):
        a, b = _deg(node.left, variables), _deg(node.right, variables)
        if isinstance(node.op, (ast.Add, ast.Sub)):
            return max(a, b)
        if isinstance(node.op, ast.Mult):
            return min(a + b, NONAFFINE)
        if isinstance(node.op, ast.Div):
            return a if b == 0 else NONAFFINE
        if isinstance(node.op, ast.Pow):
            if a == 0 and b == 0:
                return 0
            if b == 0 and isinstance(node.right, ast.Constant) and float(node.right.value) in (0.0, 1.0):
                return a if float(node.right.value) == 1.0 else 0
            return NONAFFINE
        return NONAFFINE if max(a, b) else 0
    # calls, comparisons: constant only when every part is
    parts = [_deg(c, variables) for c in ast.iter_child_nodes(node) if not isinstance(c, (ast.cmpop, ast.expr_context))
             and not (isinstance(node, ast.Call) and c is node.func)]
    return NONAFFINE if any(parts) else 0


def degree(text: str, names: Iterable[str], variables: Iterable[str]) -> int:
    """0 (constant), 1 (affine) or NONAFFINE: the structural degree of ``text`` (an expression of ``names``)
    in ``variables``."""
    return _deg(compile_expr(str(text), list(names)).tree, frozenset(variables))


def nonaffine_parts(spec, output: str) -> list[str]:
    """What stops the exact hold: the derivatives not affine in (states, inputs), the cost output not affine
    in the states (each as 'derivatives.x' / 'cost.output'); empty when the plant and output are affine."""
    names = list(spec.states) + list(spec.inputs) + list(spec.params) + ["t"]
    bad = [f"plant.derivatives.{x}" for x in spec.states
           if degree(spec.derivatives[x], names, list(spec.states) + list(spec.inputs)) > 1]
    if degree(output, list(spec.states) + list(spec.params) + ["t"], spec.states) > 1:
        bad.append("cost.output")
    return bad


@dataclass(frozen=True)
class AffineModel:
    """dx/dt = A x + B u + c (A (n, n), B (n, n_u), c (n,)) and y = cy . x + dy for one params row."""

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    cy: np.ndarray
    dy: float


def affine_model(plant, output: str, params: np.ndarray) -> AffineModel:
    """The matrices of a plant proven affine (``nonaffine_parts`` empty) for one params row: ``plant`` a
    CompiledPlant, ``output`` the cost output (an expression of the states and params)."""
    n, nu = plant.n_states, plant.n_inputs
    p = np.asarray(params, dtype=float)
    X = np.vstack([np.zeros(n), np.eye(n), np.zeros((nu, n))])
    U = np.vstack([np.zeros((n + 1, nu)), np.eye(nu)])
    F = plant.rhs_numpy(0.0, X, U, p)
    c = F[0]
    states = list(plant.states)
    y = compile_expr(output, states + list(plant.param_names) + ["t"])
    env = {q: p[k] for k, q in enumerate(plant.param_names)}
    env.update({x: X[:n + 1, i] for i, x in enumerate(states)})
    env["t"] = np.float64(0.0)
    Y = np.broadcast_to(y(env), (n + 1,))
    return AffineModel(np.ascontiguousarray((F[1:n + 1] - c).T), np.ascontiguousarray((F[n + 1:] - c).T),
                       np.ascontiguousarray(c), np.ascontiguousarray(Y[1:] - Y[0]), float(Y[0]))


__all__ = ["AffineModel", "NONAFFINE", "affine_model", "degree", "nonaffine_parts"]
