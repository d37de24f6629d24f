"""gfstool.sim.ode_affine: affinity proven from the expression tree (never from sample values) and the
matrices of an affine plant."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.plants.ode import OdePlantSpec, compile_plant
from gfstool.sim.ode_affine import NONAFFINE, affine_model, degree, nonaffine_parts
from gfstool.spec.base import validate

NAMES = ["x", "y", "u", "K", "J", "t"]
VARS = ["x", "y", "u"]


@pytest.mark.parametrize("text, want", [
    ("K", 0), ("2 * pi * K / J", 0), ("sin(K) + exp(J)", 0), ("K ** 2", 0), ("min(K, J)", 0), ("K > J", 0),
    ("x", 1), ("-x", 1), ("(K * x - J * y + u) / J", 1), ("sin(K) * x", 1), ("x ** 1", 1), ("x * K ** 2", 1),
    ("x - x", 1), ("x ** 0", 0),
    ("x * y", NONAFFINE), ("x * x - x * x", NONAFFINE), ("u * x", NONAFFINE), ("J / x", NONAFFINE),
    ("x ** 2", NONAFFINE), ("K ** x", NONAFFINE), ("sin(x)", NONAFFINE), ("abs(u)", NONAFFINE),
    ("min(u, K)", NONAFFINE), ("clip(u, -K, K)", NONAFFINE), ("x > 0", NONAFFINE), ("t * x", NONAFFINE),
    ("t", NONAFFINE), ("where(K > 0, x, y)", NONAFFINE), ("sqrt(x * x)", NONAFFINE),
])
def test_degree_by_structure(text, want):
    assert degree(text, NAMES, VARS) == want


def _motor(**derivatives):
    d = {"theta": "omega", "omega": "(K * i - b * omega - T_load) / J", "i": "(V - R * i - K * omega) / L"}
    d.update(derivatives)
    return validate(OdePlantSpec, {"type": "ode", "states": ["theta", "omega", "i"], "inputs": ["V"],
                                   "params": {"R": 2.0, "L": 1e-3, "K": 0.05, "J": 5e-5, "b": 1e-5,
                                              "T_load": 0.01}, "derivatives": d})


def test_nonaffine_parts_name_the_expressions():
    assert nonaffine_parts(_motor(), "theta") == []
    assert nonaffine_parts(_motor(), "2 * theta - 1") == []
    assert nonaffine_parts(_motor(omega="(K * i - b * omega * abs(omega)) / J"), "theta") == \
        ["plant.derivatives.omega"]
    assert nonaffine_parts(_motor(i="(V * V - R * i) / L"), "theta ** 2") == ["plant.derivatives.i", "cost.output"]
    assert nonaffine_parts(_motor(), "theta * (t > 1)") == ["cost.output"]


def test_affine_model_is_the_hand_derived_matrices():
    spec = _motor()
    plant = compile_plant(spec)
    R, L, K, J, b, T = 2.0, 1e-3, 0.05, 5e-5, 1e-5, 0.01
    m = affine_model(plant, "2 * theta - 1", plant.params)
    A = np.array([[0, 1, 0], [0, -b / J, K / J], [0, -K / L, -R / L]])
    np.testing.assert_allclose(m.A, A, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(m.B, [[0], [0], [1 / L]], rtol=1e-12)
    np.testing.assert_allclose(m.c, [0, -T / J, 0], rtol=1e-12)
    np.testing.assert_allclose(m.cy, [2, 0, 0])
    assert m.dy == -1.0
    # the model reproduces the plant at a random point (x, u)
    rng = np.random.default_rng(3)
    x, u = rng.normal(size=3), rng.normal(size=1)
    want = plant.rhs_numpy(0.0, x[None], u[None], plant.params)[0]
    np.testing.assert_allclose(m.A @ x + m.B @ u + m.c, want, rtol=1e-12)
