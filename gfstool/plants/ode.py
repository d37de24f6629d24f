"""General ODE plants: states, inputs, params and one derivative expression per state, in YAML.

Example (the two-cart system of thesis eqs 2.1-2.2, ``specs/cart_plant.yaml``)::

    type: ode
    states: [x1, x2, v1, v2]
    inputs: [F]
    params: {m1: 1, m2: 2, K: 250, F_max: 1}
    derivatives: {x1: v1, x2: v2, v1: "K / m1 * (x2 - x1)", v2: "K / m2 * (x1 - x2) + F / m2"}
    saturation: {F: [-F_max, F_max]}
    initial: {x1: 0, x2: 0, v1: 0, v2: 0}

Expressions use the safe compiler of ``gfstool.expr`` (names: states, inputs, params and ``t``); saturation
bounds and initial values are expressions of the params only. ``compile_plant`` turns the spec into a
``CompiledPlant``: parameter values as an array, a batched numpy right-hand side and a numba ``njit``
right-hand side ``rhs(t, x (n,), u (n_u,), p (n_p,), dx (n,))`` generated from the validated expression
trees only (``gfstool.expr.to_python_source``), never from the user's text.

``type: python`` names a callable ``module:function`` instead, with the batched protocol
``f(t, x (N, n), u (N, n_u), params: dict[str, float]) -> dx (N, n)``; it runs on the numpy/scipy path only.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import math
import os
import re
import string
import sys
import types
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, Mapping, Union

import numba as nb
import numpy as np
from pydantic import Field, field_validator, model_validator

from gfstool.errors import SimulationError, SpecError
from gfstool.expr import compile_expr, to_python_source
from gfstool.files import atomic_write_text
from gfstool.spec.base import StrictModel, field_error

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
RESERVED = frozenset({"t", "pi"})
Number = Union[float, str]


def _check_names(values: list[str], what: str) -> list[str]:
    for i, v in enumerate(values):
        if not _IDENT.match(v):
            raise field_error((i,), f"{what} name {v!r} must be an identifier")
        if v in RESERVED:
            raise field_error((i,), f"{what} name {v!r} is reserved (t is time, pi the constant)")
        if values.count(v) > 1:
            raise field_error((i,), f"duplicate {what} name {v!r}")
    return values


class _PlantBase(StrictModel):
    states: list[str] = Field(min_length=1)
    inputs: list[str] = Field(default_factory=list)
    params: dict[str, float] = Field(default_factory=dict)
    saturation: dict[str, tuple[Number, Number]] = Field(default_factory=dict)
    initial: dict[str, Number] = Field(default_factory=dict)

    @field_validator("states")
    @classmethod
    def _states(cls, v: list[str]) -> list[str]:
        return _check_names(v, "state")

    @field_validator("inputs")
    @classmethod
    def _inputs(cls, v: list[str]) -> list[str]:
        return _check_names(v, "input")

    @field_validator("params")
    @classmethod
    def _params(cls, v: dict[str, float]) -> dict[str, float]:
        for name, value in v.items():
            if not _IDENT.match(name) or name in RESERVED:
                raise field_error((name,), f"param name {name!r} must be an identifier other than t and pi")
            if not math.isfinite(value):
                raise field_error((name,), f"param {name} must be finite, got {value}")
        return v

    def _check_common(self) -> None:
        seen: dict[str, str] = {}
        for kind, names in (("states", self.states), ("inputs", self.inputs), ("params", list(self.params))):
            for i, n in enumerate(names):
                if n in seen:
                    loc = (kind, i) if kind != "params" else (kind, n)
                    raise field_error(loc, f"{n!r} is both a {seen[n]} name and a {kind[:-1]} name")
                seen[n] = kind[:-1]
        pnames = list(self.params)
        for name, bounds in self.saturation.items():
            if name not in self.inputs:
                raise field_error(("saturation", name), f"unknown input {name!r}; inputs are {self.inputs}")
            for k, b in enumerate(bounds):
                _param_expr(b, pnames, ("saturation", name, k))
        for name, value in self.initial.items():
            if name not in self.states:
                raise field_error(("initial", name), f"unknown state {name!r}; states are {self.states}")
            _param_expr(value, pnames, ("initial", name))


def _param_expr(value: Number, params: list[str], loc: tuple) -> Any:
    if isinstance(value, (int, float)):
        return None
    try:
        return compile_expr(str(value), params)
    except SpecError as exc:
        raise field_error(loc, str(exc)) from None


class OdePlantSpec(_PlantBase):
    """dx/dt = f(t, x, u; params) with one expression per state."""

    type: Literal["ode"] = "ode"
    derivatives: dict[str, str]

    @model_validator(mode="after")
    def _check(self) -> "OdePlantSpec":
        self._check_common()
        missing = [s for s in self.states if s not in self.derivatives]
        if missing:
            raise field_error(("derivatives",), f"no derivative for state(s) {missing}")
        names = self.states + self.inputs + list(self.params) + ["t"]
        for name, text in self.derivatives.items():
            if name not in self.states:
                raise field_error(("derivatives", name), f"unknown state {name!r}; states are {self.states}")
            try:
                compile_expr(text, names)
            except SpecError as exc:
                raise field_error(("derivatives", name), str(exc)) from None
        return self


class PythonPlantSpec(_PlantBase):
    """A plant given as a Python callable ``module:function`` (numpy/scipy path only)."""

    type: Literal["python"]
    function: str

    @field_validator("function")
    @classmethod
    def _function(cls, v: str) -> str:
        mod, _, fn = v.partition(":")
        if not fn or not all(_IDENT.match(p) for p in mod.split(".")) or not _IDENT.match(fn):
            raise ValueError(f"function must be 'package.module:function', got {v!r}")
        return v

    @model_validator(mode="after")
    def _check(self) -> "PythonPlantSpec":
        self._check_common()
        return self


PlantSpec = Annotated[Union[OdePlantSpec, PythonPlantSpec], Field(discriminator="type")]


# --------------------------------------------------------------------------------------- compiled form

@dataclass(frozen=True, eq=False)
class CompiledPlant:
    """Machine form of a plant. ``rhs_numpy(t, X (N, n), U (N, n_u), p (n_p,)) -> dX (N, n)``;
    ``rhs_numba`` the njit ``rhs(t, x, u, p, dx)`` and ``rhs_cfunc`` the same as the first-class function the
    closed-loop kernels take (both None for python plants)."""

    spec: OdePlantSpec | PythonPlantSpec = field(repr=False)
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    param_names: tuple[str, ...]
    params: np.ndarray  # (n_p,)
    x0: np.ndarray  # (n,)
    u_lo: np.ndarray  # (n_u,)
    u_hi: np.ndarray  # (n_u,)
    autonomous: bool
    rhs_numpy: Callable[..., np.ndarray] = field(repr=False)
    rhs_numba: Any = field(repr=False)
    source: str = field(repr=False, default="")
    rhs_cfunc: Any = field(repr=False, default=None)

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    def param(self, name: str) -> float:
        try:
            return float(self.params[self.param_names.index(name)])
        except ValueError:
            raise SpecError(f"plant has no param {name!r}; params are {list(self.param_names)}") from None

    def with_params(self, **values: float) -> "CompiledPlant":
        """A copy with some params changed (initial state and saturation recomputed; no recompilation)."""
        spec = self.spec.model_copy(update={"params": {**self.spec.params, **values}})
        unknown = set(values) - set(self.param_names)
        if unknown:
            raise SpecError(f"plant has no param(s) {sorted(unknown)}; params are {list(self.param_names)}")
        p = np.array([float(spec.params[n]) for n in self.param_names])
        x0, lo, hi = _derived(spec, p)
        return replace(self, spec=spec, params=p, x0=x0, u_lo=lo, u_hi=hi)


def _value(v: Number, env: Mapping[str, float]) -> float:
    if isinstance(v, (int, float)):
        return float(v)
    return float(compile_expr(str(v), list(env))(env))


def _derived(spec, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    env = dict(zip(spec.params, p))
    x0 = np.array([_value(spec.initial.get(s, 0.0), env) for s in spec.states])
    lo = np.full(len(spec.inputs), -np.inf)
    hi = np.full(len(spec.inputs), np.inf)
    for j, name in enumerate(spec.inputs):
        if name in spec.saturation:
            lo[j], hi[j] = (_value(b, env) for b in spec.saturation[name])
            if not lo[j] <= hi[j]:
                raise SpecError(f"plant.saturation.{name}: lower bound {lo[j]:g} above upper bound {hi[j]:g} "
                                "(give them as [lower, upper])")
    if not np.all(np.isfinite(x0)):
        raise SpecError(f"plant.initial: the initial state is not finite: {dict(zip(spec.states, x0))}")
    return x0, lo, hi


_RHS_CACHE: dict[str, Any] = {}


@nb.njit(error_model="numpy", cache=True)
def _as_float(v):
    return 1.0 if v else 0.0


#: the signature of every generated right-hand side: rhs(t, x (n,), u (n_u,), p (n_p,), dx (n,)) -> 0
RHS_SIGNATURE = nb.int64(nb.float64, nb.float64[::1], nb.float64[::1], nb.float64[::1], nb.float64[::1])
#: the generated plant module (``rhs`` and its ``rhs_cfunc``); ``$rhs_source`` is the emitted ``def rhs``
RHS_TEMPLATE = Path(__file__).with_name("templates") / "ode_rhs.py.tmpl"
_MODULES: dict[str, Any] = {}


def cache_dir() -> Path:
    """Where generated kernel modules (and numba's on-disk cache of them) live: ``$GFSTOOL_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/gfstool/kernels`` (``~/.cache/gfstool/kernels``)."""
    env = os.environ.get("GFSTOOL_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "gfstool" / "kernels"


def generated_module(kind: str, source: str, key_extra: str = ""):
    """Import generated Python ``source`` as a real module file, so that ``numba.njit(cache=True)`` works for
    it across processes. The file is named by the SHA-256 of the source, ``key_extra`` (e.g. the sources of
    the kernels it calls, whose compiled code numba links into the cached one) and the numba version; it is
    written once (atomically) and never rewritten, so numba's cache stamp stays valid. Falls back to an
    in-memory module (compiled every process) when the cache directory is not writable."""
    key = hashlib.sha256("\0".join((source, key_extra, nb.__version__)).encode()).hexdigest()[:20]
    name = f"gfstool_{kind}_{key}"
    mod = _MODULES.get(name)
    if mod is not None:
        return mod
    d = cache_dir()
    path = d / f"{name}.py"
    try:
        if not path.exists():
            atomic_write_text(path, source)  # the umask's mode (mkstemp's 0600 kept other users out of a shared cache)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        sys.modules[name] = mod
        spec.loader.exec_module(mod)  # type: ignore[union-attr]
    except OSError:
        mod = types.ModuleType(name)
        sys.modules[name] = mod
        exec(compile(source.replace("cache=True", "cache=False"), f"<{name}>", "exec"), mod.__dict__)
    _MODULES[name] = mod
    return mod


def _codegen(spec: OdePlantSpec) -> tuple[str, Any, Callable[..., np.ndarray], bool]:
    names = spec.states + spec.inputs + list(spec.params) + ["t"]
    scalar = {s: f"x[{i}]" for i, s in enumerate(spec.states)}
    scalar.update({u: f"u[{j}]" for j, u in enumerate(spec.inputs)})
    scalar.update({q: f"p[{k}]" for k, q in enumerate(spec.params)})
    lines = ["def rhs(t, x, u, p, dx):"]
    for i, s in enumerate(spec.states):
        lines.append(f"    dx[{i}] = {to_python_source(spec.derivatives[s], names, rename=scalar)}")
    lines.append("    return 0")
    source = "\n".join(lines) + "\n"
    exprs = [compile_expr(spec.derivatives[s], names) for s in spec.states]
    autonomous = all("t" not in e.names_used for e in exprs)

    def rhs_numpy(t: float, X: np.ndarray, U: np.ndarray, p: np.ndarray) -> np.ndarray:
        env = {s: X[..., i] for i, s in enumerate(spec.states)}
        env.update({u: U[..., j] for j, u in enumerate(spec.inputs)})
        env.update({q: p[k] for k, q in enumerate(spec.params)})
        env["t"] = np.float64(t)
        out = np.empty(np.broadcast_shapes(X.shape, U.shape[:-1] + (X.shape[-1],)))
        for i, e in enumerate(exprs):
            out[..., i] = e(env)
        return out

    mod = _RHS_CACHE.get(source)
    if mod is None:
        mod = generated_module("plant", string.Template(RHS_TEMPLATE.read_text()).substitute(rhs_source=source))
        _RHS_CACHE[source] = mod
    return source, mod, rhs_numpy, autonomous


#: the generated wiring module of a ``case: ode`` controller (``gfstool.sim.ode_wiring``)
WIRING_TEMPLATE = Path(__file__).with_name("templates") / "ode_wiring.py.tmpl"


def wiring_module(measure: str, observe: str, outputs: str):
    """The generated module with the cfuncs ``measure``, ``observe``, ``outputs`` (each given as the source of
    its ``def``, emitted from validated expression trees), cached on disk like a plant's."""
    source = string.Template(WIRING_TEMPLATE.read_text()).substitute(measure=measure, observe=observe,
                                                                      outputs=outputs)
    return generated_module("wiring", source)


def _import(path: str) -> Callable[..., np.ndarray]:
    mod, _, name = path.partition(":")
    try:
        fn = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as exc:
        raise SpecError(f"plant function {path!r} cannot be imported: {exc}") from None
    if not callable(fn):
        raise SpecError(f"plant function {path!r} is not callable")
    return fn


def compile_plant(spec: OdePlantSpec | PythonPlantSpec) -> CompiledPlant:
    """Compile a validated plant spec (the numba rhs is generated once per distinct set of expressions)."""
    names = tuple(spec.params)
    p = np.array([float(spec.params[n]) for n in names])
    x0, lo, hi = _derived(spec, p)
    if isinstance(spec, OdePlantSpec):
        source, mod, rhs_numpy, autonomous = _codegen(spec)
        fn, cfn = mod.rhs, mod.rhs_cfunc
    else:
        user = _import(spec.function)
        pnames = names

        def rhs_numpy(t: float, X: np.ndarray, U: np.ndarray, pv: np.ndarray) -> np.ndarray:
            dx = np.asarray(user(t, X, U, dict(zip(pnames, map(float, pv)))), dtype=float)
            if dx.shape != X.shape:
                raise SimulationError(f"plant function {spec.function} returned shape {dx.shape}, expected {X.shape}")
            return dx

        source, fn, cfn, autonomous = "", None, None, False
    return CompiledPlant(spec, tuple(spec.states), tuple(spec.inputs), names, p, x0, lo, hi, autonomous,
                         rhs_numpy, fn, source, cfn)


__all__ = ["CompiledPlant", "OdePlantSpec", "PlantSpec", "PythonPlantSpec", "compile_plant"]
