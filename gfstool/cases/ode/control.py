"""The controller of a ``case: ode`` spec and the error channels it may use (docs/ode_case.md, "Controllers").

``controller.type``:

- ``fis`` (default): the spec's FIS wired by expressions (``inputs:`` per FIS input, ``outputs:`` per plant
  input), as before;
- ``pid``: a fixed-gain parallel PID (``gfstool.controllers.pid``) on one error channel driving one plant
  input (the channel's ``actuator``);
- ``fuzzy_pid``: the FIS-scheduled PID of the F-4 case (``gfstool.controllers.fuzzy_pid.FuzzyGains`` +
  ``gfstool.controllers.pid.scheduled_pid_step``): the FIS maps the channel's signals (inputs named ``e``,
  ``de``, ``ie``) to the gains (outputs named ``Kp``, ``Ki``, ``Kd``).

Error channels (``controller.errors: {name: {...}}``, default one channel ``e`` on ``cost.output``): channel
``c`` gives the wiring names ``c`` (the error ``reference - output``), ``d<c>`` (its rate) and ``i<c>`` (its
integral), so the default channel gives ``e``, ``de``, ``ie``. Rate and integral are the discrete PID's
(``pid_signals``), updated at every controller sample (``sim.control_dt``): backward-Euler integral, and a
derivative of the *measurement* (``-y``, default: no kick at a reference step) or of the error, raw backward
difference or filtered by ``N / (s + N)`` (``n_filter`` N in rad/s, time constant 1/N). Their states belong
to the controller: they are not plant states, not bounded, not in ``max_abs`` nor in the effort.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Literal, Optional, Union

import numpy as np
from pydantic import Field

from gfstool.controllers.fuzzy_pid import FisBlock, FuzzyGains
from gfstool.controllers.pid import PidConfig, PidState, pid_init, pid_signals, pid_step, pid_track, \
    scheduled_pid_step
from gfstool.expr import compile_expr, to_python_source
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.fast import evaluate_fast
from gfstool.spec.base import StrictModel, field_error
from gfstool.errors import SpecError

Number = Union[float, str]
#: FIS input names of a fuzzy_pid (the F-4 names e_int, e_der are accepted too) -> FuzzyGains signal index
SIGNAL_INDEX = {"e": 0, "ie": 1, "e_int": 1, "de": 2, "e_der": 2}
GAIN_INDEX = {"Kp": 0, "Ki": 1, "Kd": 2}
TYPE_FIELDS = {"fis": {"inputs"}, "pid": {"kp", "ki", "kd", "error"},
               "fuzzy_pid": {"error", "in_offset", "in_scale", "out_scale"}}


class ErrorSpec(StrictModel):
    """One error channel: ``e = reference - output``; ``derivative``: what ``de`` differentiates (the
    measurement ``-output`` or the error); ``n_filter`` (rad/s): ``de``'s filter ``N / (s + N)`` (None: raw
    backward difference); ``anti_windup`` of ``ie`` when the ``actuator`` (a plant input) saturates; ``limit``:
    ``ie`` clipped to [lo, hi] (FIS channels)."""

    output: Optional[str] = None
    reference: str = "r"
    derivative: Literal["measurement", "error"] = "measurement"
    n_filter: Optional[float] = Field(default=None, gt=0)
    anti_windup: Literal["clamp", "backcalc", "none"] = "clamp"
    tracking_time: Optional[float] = Field(default=None, gt=0)
    actuator: Optional[str] = None
    limit: Optional[tuple[float, float]] = None


class ControllerSpec(StrictModel):
    """How the controller is built and wired to the plant (see the module docstring)."""

    type: Literal["fis", "pid", "fuzzy_pid"] = "fis"
    gains: dict[str, float] = Field(default_factory=dict)
    errors: Optional[dict[str, ErrorSpec]] = None
    inputs: dict[str, str] = Field(default_factory=dict)
    outputs: dict[str, str] = Field(default_factory=dict)
    error: Optional[str] = None
    kp: Optional[Number] = None
    ki: Number = 0.0
    kd: Number = 0.0
    in_offset: dict[str, Number] = Field(default_factory=dict)
    in_scale: dict[str, Number] = Field(default_factory=dict)
    out_scale: dict[str, Number] = Field(default_factory=dict)


def signal_names(c: str) -> tuple[str, str, str]:
    """The wiring names of channel ``c``: error, rate, integral."""
    return c, "d" + c, "i" + c


def channels(ctl: ControllerSpec) -> dict[str, ErrorSpec]:
    """The spec's channels; the implicit default channel ``e`` when ``errors:`` is not given."""
    return dict(ctl.errors) if ctl.errors is not None else {"e": ErrorSpec()}


def channel_names(ctl: ControllerSpec, taken: set[str]) -> dict[str, tuple[str, int, int]]:
    """Wiring name -> (channel, kind 0 e / 1 de / 2 ie, channel index). The implicit channel ``e`` gives up
    a name that the plant, gains or scales already use (the user's meaning wins)."""
    out = {}
    for k, c in enumerate(channels(ctl)):
        for kind, n in enumerate(signal_names(c)):
            if ctl.errors is None and n in taken:
                continue
            out[n] = (c, kind, k)
    return out


def _expr(text: Number, names: list[str], loc: tuple):
    """The compiled expression ``text`` of ``names`` (None for a number); a bad one is a SpecError at ``loc``
    (also the spec module's)."""
    if isinstance(text, (int, float)):
        return None
    try:
        return compile_expr(str(text), names)
    except SpecError as exc:
        raise field_error(loc, str(exc)) from None


def check_controller(spec: Any, taken: dict[str, str], base: list[str], fis_out: list[str]) -> set[str]:
    """Validate ``spec.controller`` (a OdeSpec's) and return the names its expressions use. ``taken``:
    name -> what it is (states, inputs, params, gains, scales); ``base``: the names of a wiring expression
    before the channel names."""
    ctl, pl = spec.controller, spec.plant
    loc0 = ("controller",)
    for f in set().union(*TYPE_FIELDS.values()) - TYPE_FIELDS[ctl.type]:
        if f in ctl.model_fields_set and getattr(ctl, f) not in (None, {}, 0.0):
            owner = [t for t, fs in TYPE_FIELDS.items() if f in fs]
            raise field_error(loc0 + (f,), f"{f!r} is a field of controller type {' / '.join(owner)}, not of "
                              f"type {ctl.type}")
    params = list(pl.params)
    chans = channels(ctl)
    if not chans:
        raise field_error(loc0 + ("errors",), "at least one error channel (or leave errors: out)")
    for c, ch in chans.items():
        cl = loc0 + ("errors", c)
        if ctl.errors is not None:
            for n in signal_names(c):
                if n in taken or n in fis_out or n in ("t", "r", "pi"):
                    what = taken.get(n, "FIS output" if n in fis_out else "reserved")
                    raise field_error(cl, f"channel {c!r} names {', '.join(signal_names(c))}; {n!r} is a {what} "
                                      "name")
        if ch.output is not None:
            _expr(ch.output, list(pl.states) + params + ["t"], cl + ("output",))
        _expr(ch.reference, params + list(ctl.gains) + ["t", "r"], cl + ("reference",))
        if ch.actuator is not None and ch.actuator not in pl.inputs:
            raise field_error(cl + ("actuator",), f"{ch.actuator!r} is not a plant input; the plant inputs are "
                              f"{list(pl.inputs)}")
        if ch.limit is not None and not (math.isfinite(ch.limit[0]) and math.isfinite(ch.limit[1])
                                         and ch.limit[0] < ch.limit[1]):
            raise field_error(cl + ("limit",), f"limit must be finite [lo, hi] with lo < hi, got {list(ch.limit)}")
        if ch.tracking_time is not None and ch.anti_windup != "backcalc":
            raise field_error(cl + ("tracking_time",), "tracking_time is for anti_windup: backcalc")
    sig = channel_names(ctl, set(taken))
    names = base + list(sig)
    sampled = spec.sim.control_dt is not None or spec.sim.method == "zoh"
    used: set[str] = set()
    if ctl.type == "fis":
        fis_in = [v.name for v in spec.fis.inputs]
        missing = [n for n in fis_in if n not in ctl.inputs]
        if missing:
            raise field_error(loc0 + ("inputs",), f"no expression for FIS input(s) {missing}; the FIS "
                              f"{spec.fis.name!r} has inputs {fis_in}")
        for name, text in ctl.inputs.items():
            if name not in fis_in:
                raise field_error(loc0 + ("inputs", name), f"{name!r} is not an input of the FIS "
                                  f"{spec.fis.name!r}; its inputs are {fis_in}")
            used.update(_expr(text, names, loc0 + ("inputs", name)).names_used)  # type: ignore[union-attr]
        _check_outputs(spec, list(pl.inputs), names + fis_out, used)
        for n in used & set(sig):
            c, kind, _ = sig[n]
            if kind == 1 and not sampled and chans[c].n_filter is None:
                raise field_error(loc0 + ("errors", c, "n_filter"), f"{n!r} in a continuous controller "
                                  "(sim.control_dt null) is the filtered rate N (m - x_f): give n_filter (rad/s), "
                                  "or set sim.control_dt for a sampled one")
            if kind == 2:
                ch = chans[c]
                if ch.anti_windup == "backcalc":
                    raise field_error(loc0 + ("errors", c, "anti_windup"), "backcalc needs a PID's Ki; for a "
                                      "FIS input ie use clamp or none")
                if ch.anti_windup == "clamp":
                    _actuator(ch, pl, loc0 + ("errors", c, "actuator"))
        return used
    # pid and fuzzy_pid
    if not sampled:
        raise field_error(loc0 + ("type",), f"controller type {ctl.type} is the discrete PID of "
                          "gfstool.controllers.pid: set sim.control_dt (its sample period)")
    c = ctl.error if ctl.error is not None else next(iter(chans))
    if c not in chans:
        raise field_error(loc0 + ("error",), f"unknown error channel {c!r}; channels are {list(chans)}")
    act = _actuator(chans[c], pl, loc0 + ("errors", c, "actuator"))
    if chans[c].limit is not None:
        raise field_error(loc0 + ("errors", c, "limit"), "limit is for a FIS input ie; a PID uses anti_windup")
    if act in ctl.outputs:
        raise field_error(loc0 + ("outputs", act), f"{act!r} is driven by the {ctl.type} (the channel's actuator)")
    _check_outputs(spec, [u for u in pl.inputs if u != act], names, used)
    consts = params + list(ctl.gains) + list(spec.scale_names)
    if ctl.type == "pid":
        if ctl.kp is None:
            raise field_error(loc0 + ("kp",), "a pid needs kp (and ki, kd: default 0)")
        for k in ("kp", "ki", "kd"):
            e = _expr(getattr(ctl, k), consts, loc0 + (k,))
            used.update(e.names_used if e else ())
        return used
    fis_in = [v.name for v in spec.fis.inputs]
    bad = [n for n in fis_in if n not in SIGNAL_INDEX]
    if bad or len({SIGNAL_INDEX[n] for n in fis_in}) != len(fis_in):
        raise field_error(("fis", "inputs"), f"a fuzzy_pid FIS's inputs are named from e, de, ie (each at most "
                          f"once), got {fis_in}")
    outs = [v.name for v in spec.fis.outputs]
    if sorted(outs, key=lambda n: GAIN_INDEX.get(n, 9)) != ["Kp", "Ki", "Kd"]:
        raise field_error(("fis", "outputs"), f"a fuzzy_pid FIS has the outputs Kp, Ki, Kd (each once), got {outs}")
    for key, allowed in (("in_offset", fis_in), ("in_scale", fis_in), ("out_scale", outs)):
        for n, v in getattr(ctl, key).items():
            if n not in allowed:
                raise field_error(loc0 + (key, n), f"{n!r} is not a FIS {'input' if key != 'out_scale' else 'output'}"
                                  f"; they are {allowed}")
            e = _expr(v, consts, loc0 + (key, n))
            used.update(e.names_used if e else ())
            if key == "in_scale" and e is None and not float(v) > 0:
                raise field_error(loc0 + (key, n), f"in_scale must be > 0, got {v}")
    return used


def _check_outputs(spec: Any, inputs: list[str], names: list[str], used: set[str]) -> None:
    ctl = spec.controller
    missing = [n for n in inputs if n not in ctl.outputs]
    if missing:
        raise field_error(("controller", "outputs"), f"no expression for plant input(s) {missing}")
    for name, text in ctl.outputs.items():
        if name not in spec.plant.inputs:
            raise field_error(("controller", "outputs", name), f"{name!r} is not a plant input; the plant "
                              f"inputs are {list(spec.plant.inputs)}")
        used.update(_expr(text, names, ("controller", "outputs", name)).names_used)  # type: ignore[union-attr]


def _actuator(ch: ErrorSpec, pl: Any, loc: tuple) -> str:
    if ch.actuator is not None:
        return ch.actuator
    if len(pl.inputs) != 1:
        raise field_error(loc, f"the plant has inputs {list(pl.inputs)}: name the one this channel's integral "
                          "(anti-windup) or PID drives")
    return pl.inputs[0]


# ------------------------------------------------------------------------------------------ compiled


def vector_function(texts: list[str], names: list[str], rename: dict[str, str], args: str):
    """One numpy function ``f(<args>) -> (N, len(texts))`` evaluating several expressions at once, generated
    from their validated trees (``gfstool.expr.to_python_source``, array mode; never the user's text).
    ``rename`` maps names to the argument slices that hold them (e.g. ``{"omega": "X[:, 1]"}``); the first
    argument's first axis is N."""
    first = args.split(",")[0].strip()
    body = [f"def f({args}):", f"    out = np.empty(({first}.shape[0], {len(texts)}))"]
    for k, text in enumerate(texts):
        body.append(f"    out[:, {k}] = {to_python_source(text, names, mode='array', rename=rename)}")
    body.append("    return out")
    namespace: dict[str, Any] = {"np": np}
    exec(compile("\n".join(body) + "\n", "<gfstool ode case>", "exec"), namespace)  # from the AST only
    return namespace["f"]


@dataclass
class Law:
    """What a control law needs at run time: the FIS (None for a pid) and its P individuals, the constants
    ``C`` of the generated functions and ``env`` ({name: float or (N,)}), the reference ``r(t) (N,)``, the
    actuator limits ``u_lo``/``u_hi`` (N, n_u) and (S, n_u), and P, S."""

    fis: CompiledFis | None
    params: FisParams | None
    C: list[Any]
    env: dict[str, Any]
    reference: Callable[[float], np.ndarray]
    u_lo: np.ndarray
    u_hi: np.ndarray
    lim_s: tuple[np.ndarray, np.ndarray]
    P: int
    S: int
    log: dict[float, tuple] | None = None  # when set: {t: (X, E, r, FIS inputs)} of the last FIS call at t


class CompiledController:
    """The generated wiring functions of a spec's controller; ``law(...)`` makes ``control(t, X) -> U (N, n_u)``.

    With ``sim.control_dt`` set, lockstep calls ``control`` exactly once per sample, in time order (its
    documented contract), so a law keeps its channel/PID state between calls."""

    def __init__(self, spec: Any, states: tuple[str, ...], inputs: tuple[str, ...], const_names: list[str],
                 base: list[str]):
        ctl = spec.controller
        self.spec, self.type, self.inputs = spec, ctl.type, inputs
        self.dt_c = spec.sim.control_dt if spec.sim.control_dt is not None or spec.sim.method != "zoh" \
            else spec.sim.dt
        taken = set(states) | set(inputs) | set(spec.plant.params) | set(ctl.gains) | set(spec.scale_names)
        self.chans = channels(ctl)
        self.sig = channel_names(ctl, taken)
        names = base + list(self.sig)
        rename = {x: f"X[:, {i}]" for i, x in enumerate(states)}
        rename.update({c: f"C[{k}]" for k, c in enumerate(const_names)})
        rename.update({n: f"E[:, {3 * k + kind}]" for n, (_, kind, k) in self.sig.items()})
        self.fis_out = [v.name for v in spec.fis.outputs] if spec.fis is not None and ctl.type == "fis" else []
        self.in_names = [v.name for v in spec.fis.inputs] if spec.fis is not None else []
        texts_in = [ctl.inputs[n] for n in self.in_names] if ctl.type == "fis" else []
        self.act = None if ctl.type == "fis" else inputs.index(_actuator(self.chans[self.channel], spec.plant, ()))
        texts_out = [ctl.outputs.get(u, "0") for u in inputs]
        used = set()
        for t in texts_in + texts_out:
            used.update(compile_expr(t, names + self.fis_out).names_used)
        self.used = {n for n in used if n in self.sig}
        if ctl.type != "fis":
            self.used |= set(signal_names(self.channel))
        active = sorted({self.sig[n][2] for n in self.used} if self.used else set())
        self.active = active  # channel indices whose signals are computed
        r_x = {k: v for k, v in rename.items() if k in names}
        self.f_in = vector_function(texts_in, names, r_x, "X, E, t, r, C") if texts_in else None
        r_out = dict(r_x, **{o: f"Y[:, {j}]" for j, o in enumerate(self.fis_out)})
        self.f_out = vector_function(texts_out, names + self.fis_out, r_out, "X, Y, E, t, r, C")
        pn = list(spec.plant.params)
        ch_list = list(self.chans.values())
        ys = [ch.output if ch.output is not None else spec.cost.output for ch in ch_list]
        r_y = {k: v for k, v in rename.items() if k in list(states) + pn}
        self.f_meas = vector_function(ys, list(states) + pn + ["t"], r_y, "X, t, C")
        cref_names = pn + list(ctl.gains) + ["t", "r"]
        self.f_cref = vector_function([ch.reference for ch in ch_list], cref_names,
                                      {k: v for k, v in rename.items() if k in cref_names}, "r, t, C")
        self.n_ch = len(ch_list)

    @property
    def channel(self) -> str:
        c = self.spec.controller.error
        return c if c is not None else next(iter(self.chans))

    def signals(self, X: np.ndarray, t: float, r: np.ndarray, C: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        """Errors e and differentiated signals m (the measurement -y or e) of every channel, each (N, n_ch)."""
        y = self.f_meas(X, t, C)
        e = self.f_cref(np.broadcast_to(r, (X.shape[0],)), t, C) - y
        m = np.empty_like(e)
        for k, ch in enumerate(self.chans.values()):
            m[:, k] = -y[:, k] if ch.derivative == "measurement" else e[:, k]
        return e, m

    def cfg(self, ch: ErrorSpec, lim: tuple[np.ndarray, np.ndarray] | None = None) -> PidConfig:
        if lim is None:
            return PidConfig(self.dt_c, ch.n_filter, "none")
        return PidConfig(self.dt_c, ch.n_filter, ch.anti_windup, ch.tracking_time, lim[0], lim[1])

    def law(self, L: Law, X0: np.ndarray) -> tuple[Callable[..., Any], np.ndarray | None]:
        """``(control, z0)``: a sampled or stateless law ``control(t, X) -> U`` and z0 None, or a continuous
        law with states ``control(t, X, Z) -> (U, dZ)`` and their initial values ``z0 (N, 2 n_stateful)``."""
        if self.type != "fis":
            return self._pid_law(L), None
        if self.dt_c is None and self._stateful():
            return self._fis_law_continuous(L, X0)
        return self._fis_law(L), None

    def _stateful(self) -> list[int]:
        """Channels whose rate or integral is used."""
        return [k for k in self.active if any(self.sig[n][2] == k and self.sig[n][1] for n in self.used)]

    # ------------------------------------------------------------------------------------------ laws

    def _fis_law(self, L: Law):
        P, S, N = L.P, L.S, L.P * L.S
        f_in, f_out, fis, params, C = self.f_in, self.f_out, L.fis, L.params, L.C
        chs = list(self.chans.values())
        stateful = self._stateful()
        clamp = [k for k in stateful if chs[k].anti_windup == "clamp"
                 and signal_names(list(self.chans)[k])[2] in self.used]
        acts = {k: self.inputs.index(_actuator(chs[k], self.spec.plant, ())) for k in clamp}
        cfgs = {k: self.cfg(chs[k]) for k in stateful}
        state: dict[int, PidState] = {}

        def out(X, E, t, r):
            fin = f_in(X, E, t, r, C)
            if L.log is not None:
                L.log[t] = (X.copy(), None if E is None else E.copy(), np.array(r, copy=True), fin.copy())
            y = evaluate_fast(fis, params, fin.reshape(P, S, -1)).reshape(N, -1)
            u = f_out(X, y, E, t, r, C)
            return u, np.minimum(np.maximum(u, L.u_lo), L.u_hi)

        def control(t: float, X: np.ndarray) -> np.ndarray:
            r = L.reference(t)
            E = None
            if self.active:
                e, m = self.signals(X, t, r, C)
                E = np.zeros((N, 3 * self.n_ch))
                E[:, 0::3] = e
                for k in stateful:
                    if k not in state:
                        state[k] = pid_init(m[:, k])
                    ie, de = pid_signals(state[k], e[:, k], cfgs[k], d_src=m[:, k])
                    if chs[k].limit is not None:
                        ie = np.clip(ie, *chs[k].limit)
                    E[:, 3 * k + 1], E[:, 3 * k + 2] = de, ie
            u, U = out(X, E, t, r)
            if clamp:  # conditional integration: hold ie where the actuator saturates and |ie| would grow
                held = False
                for k in clamp:
                    j, ie_prev = acts[k], state[k].e_int
                    stop = (u[:, j] != U[:, j]) & (np.abs(E[:, 3 * k + 2]) > np.abs(ie_prev))
                    if stop.any():
                        E[:, 3 * k + 2] = np.where(stop, ie_prev, E[:, 3 * k + 2])
                        held = True
                if held:
                    u, U = out(X, E, t, r)
            for k in stateful:
                state[k] = state[k]._replace(e_int=E[:, 3 * k + 2].copy(), e_prev=m[:, k].copy(),
                                             e_der=E[:, 3 * k + 1].copy())
            return U
        return control

    def _fis_law_continuous(self, L: Law, X0: np.ndarray):
        """The continuous-time form of the channels: per used channel the states (ie, x_f) with
        ``d ie/dt = e`` (0 while the actuator saturates and ``ie e >= 0``, or at a ``limit`` pushed outward)
        and the filter ``d x_f/dt = N (m - x_f)``, ``de = N (m - x_f)``; ``x_f(0) = m(0)`` (no kick)."""
        P, S, N = L.P, L.S, L.P * L.S
        f_in, f_out, fis, params, C = self.f_in, self.f_out, L.fis, L.params, L.C
        chs = list(self.chans.values())
        stateful = self._stateful()
        names = list(self.chans)
        clamp = {k: self.inputs.index(_actuator(chs[k], self.spec.plant, ())) for k in stateful
                 if chs[k].anti_windup == "clamp" and signal_names(names[k])[2] in self.used}
        _, m0 = self.signals(X0, 0.0, L.reference(0.0), C)
        z0 = np.zeros((N, 2 * len(stateful)))
        for j, k in enumerate(stateful):
            z0[:, 2 * j + 1] = m0[:, k]

        def control(t: float, X: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            r = L.reference(t)
            e, m = self.signals(X, t, r, C)
            E = np.zeros((N, 3 * self.n_ch))
            E[:, 0::3] = e
            for j, k in enumerate(stateful):
                ie = Z[:, 2 * j] if chs[k].limit is None else np.clip(Z[:, 2 * j], *chs[k].limit)
                n_f = chs[k].n_filter
                E[:, 3 * k + 1] = 0.0 if n_f is None else n_f * (m[:, k] - Z[:, 2 * j + 1])
                E[:, 3 * k + 2] = ie
            fin = f_in(X, E, t, r, C)
            if L.log is not None:
                L.log[t] = (X.copy(), E.copy(), np.array(r, copy=True), fin.copy())
            y = evaluate_fast(fis, params, fin.reshape(P, S, -1)).reshape(N, -1)
            u = f_out(X, y, E, t, r, C)
            U = np.minimum(np.maximum(u, L.u_lo), L.u_hi)
            dZ = np.empty_like(Z)
            for j, k in enumerate(stateful):
                ie, ek = Z[:, 2 * j], e[:, k]
                d = ek
                if k in clamp:
                    a = clamp[k]
                    d = np.where((u[:, a] != U[:, a]) & (ie * ek >= 0), 0.0, d)
                if chs[k].limit is not None:
                    lo, hi = chs[k].limit
                    d = np.where(((ie >= hi) & (ek > 0)) | ((ie <= lo) & (ek < 0)), 0.0, d)
                dZ[:, 2 * j] = d
                n_f = chs[k].n_filter
                dZ[:, 2 * j + 1] = 0.0 if n_f is None else n_f * (m[:, k] - Z[:, 2 * j + 1])
            return U, dZ
        return control, z0

    def _pid_law(self, L: Law):
        P, S, N = L.P, L.S, L.P * L.S
        ctl, C, f_out, j = self.spec.controller, L.C, self.f_out, self.act
        k_ch = list(self.chans).index(self.channel)
        ch = self.chans[self.channel]
        cfg = self.cfg(ch, (L.lim_s[0][:, j], L.lim_s[1][:, j]))
        ps = lambda v: np.broadcast_to(_const(v, L.env), (N,)).reshape(P, S)  # noqa: E731
        if self.type == "pid":
            kp, ki, kd = ps(ctl.kp), ps(ctl.ki), ps(ctl.kd)

            def step(st, e, m):
                return pid_step(st, e, kp, ki, kd, cfg, d_src=m)
        else:
            names = self.in_names
            off = np.zeros((P, S, len(names)))
            scl = np.ones((P, S, len(names)))
            for i, n in enumerate(names):
                off[..., i] = ps(ctl.in_offset.get(n, 0.0))
                scl[..., i] = ps(ctl.in_scale.get(n, 1.0))
            # FuzzyGains stacks (e, ie, de) and takes the FIS's columns; offset/scale are per FIS input
            full_off, full_scl = np.zeros((P, S, 3)), np.ones((P, S, 3))
            idx = [SIGNAL_INDEX[n] for n in names]
            full_off[..., idx], full_scl[..., idx] = off, scl
            outs = [v.name for v in self.spec.fis.outputs]
            gs = tuple(ps(ctl.out_scale.get(g, 1.0)) for g in GAIN_INDEX)
            block = FisBlock(L.fis, tuple(idx), tuple(GAIN_INDEX[o] for o in outs), L.params)
            gains = FuzzyGains((block,), full_off, full_scl, gs)

            def step(st, e, m):
                u, st, _ = scheduled_pid_step(st, e, gains, cfg, d_src=m)
                return u, st
        holder: dict[str, PidState] = {}

        def control(t: float, X: np.ndarray) -> np.ndarray:
            r = L.reference(t)
            e, m = self.signals(X, t, r, C)
            e, m = e[:, k_ch].reshape(P, S), m[:, k_ch].reshape(P, S)
            st = holder.get("s")
            if st is None:
                st = pid_init(m)
            u_pid, st = step(st, e, m)
            E = np.zeros((N, 3 * self.n_ch))
            E[:, 3 * k_ch], E[:, 3 * k_ch + 1], E[:, 3 * k_ch + 2] = e.ravel(), st.e_der.ravel(), st.e_int.ravel()
            U = f_out(X, None, E, t, r, C)
            U[:, j] = u_pid.reshape(N)
            U = np.minimum(np.maximum(U, L.u_lo), L.u_hi)
            holder["s"] = pid_track(st, U[:, j].reshape(P, S))  # = the PID's own saturation: no change
            return U
        return control


def _const(v: Number, env: dict[str, Any]) -> np.ndarray:
    if isinstance(v, (int, float)):
        return np.asarray(float(v))
    return compile_expr(str(v), list(env))(env)


__all__ = ["CompiledController", "ControllerSpec", "ErrorSpec", "GAIN_INDEX", "Law", "SIGNAL_INDEX",
           "channel_names", "check_controller", "signal_names", "vector_function"]
