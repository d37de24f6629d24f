"""The batched entry of the ``case: ode`` closed loop on the compiled engine (``gfstool.sim.ode_kernel``).

``OdeEngine(loop)`` compiles a spec's wiring once (``gfstool.sim.ode_wiring``); ``run(...)`` runs the
N = P x S simulations (individual-major) on a pool of threads (the kernel releases the GIL) and returns an
``EngineResult`` and the metrics {name: (N,)}:

iae = int |e|, ise = int e^2, itae = int t |e| (e = r - y, integrated with the states); overshoot =
max(0, max_t s (y - r_f)) / |r_f - y(0)| with s = sign(r_f - y(0)) (the absolute peak deviation when
r_f = y(0)); settling_time = the last time with |y - r| > band (0 if none; adaptive steps: found by bisection
on the step's interpolant), ``settled`` 0 when the run ends outside the band (then settling_time = t_end);
band = the absolute band; final_error = |r - y| at t_end; max_error = max |e|; effort_j = int |u_j|,
energy_j = int u_j^2 (summed: effort, energy); max_abs_i = max |x_i|.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

from gfstool.errors import SimulationError
from gfstool.fis.compiled import CompiledFis, FisParams, compile_fis
from gfstool.fis.fast import RES, WORK, fast_params, fast_structure, output_table, table_ok
from gfstool.sim import kernel as kn
from gfstool.sim import ode_exact as oe
from gfstool.sim import ode_kernel as ok
from gfstool.sim.lockstep import n_steps_of
from gfstool.sim.rk import TABLEAU
from gfstool.sim.settings import METHODS

OK, NONFINITE, BOUND, SMALL_STEP, MAX_STEPS = ok.OK, ok.NONFINITE, ok.BOUND, ok.SMALL_STEP, ok.MAX_STEPS
REASONS = {OK: "ok", NONFINITE: "non-finite state", BOUND: "state bound exceeded", SMALL_STEP: "step too small",
           MAX_STEPS: "too many steps"}
#: metric names that need no state or input name
BASE_METRICS = ("iae", "ise", "itae", "overshoot", "settling_time", "settled", "final_error", "max_error",
                "effort", "energy")
FIXED = ("rk4", "euler")
#: a FIS for the pid controller, which has none (the kernel's FIS block is typed, never evaluated)
_NO_FIS = {"name": "none", "type": "sugeno", "defuzzification": "wtaver",
           "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "t", "trap": [0, 0, 1, 1]}]}],
           "outputs": [{"name": "b", "range": [0, 1], "terms": [{"name": "c", "constant": [0.0]}]}],
           "rules": {"grid": {"b": ["c"]}}}


@dataclass
class EngineResult:
    """x_final (N, n); failed (N,) bool; reason (N,) (REASONS); t_fail (N,) (nan if ok); n_steps (N,) accepted
    steps, nfev (N,); t_end; records t (K,), X (K, N, n), U (K, N, n_u), fis_in (K, N, n_in), E (K, N,
    1 + 3 n_ch) when asked for."""

    x_final: np.ndarray
    failed: np.ndarray
    reason: np.ndarray
    t_fail: np.ndarray
    n_steps: np.ndarray
    nfev: np.ndarray
    t_end: float
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    U: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    fis_in: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    E: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))


def control_period(sim: Any) -> float | None:
    """The controller's sample period of a ``SimSpec``: control_dt, dt for ``zoh``, None when continuous."""
    if sim.control_dt is not None:
        return float(sim.control_dt)
    return float(sim.dt) if sim.method == "zoh" else None


def record_times(sim: Any, t_end: float, record: int) -> tuple[float, np.ndarray]:
    """(rec_dt, the recorded times) for about ``record`` rows: every ceil(K / record)-th fixed step, or the
    same share of the control samples / of [0, t_end] for the adaptive methods; always t_end last."""
    if record <= 0:
        return 0.0, np.zeros(0)
    if sim.method in FIXED:
        K = n_steps_of(t_end, sim.dt)
        every = max(1, math.ceil(K / record))
        ks = list(range(0, K + 1, every))
        if ks[-1] != K:
            ks.append(K)
        return every * sim.dt, np.array(ks) * sim.dt
    period = control_period(sim)
    if period is not None:
        Ks = max(1, int(math.floor(t_end / period + 1e-9)))
        rec_dt = max(1, math.ceil(Ks / record)) * period
    else:
        rec_dt = t_end / record
    g = np.arange(0, int(math.floor(t_end / rec_dt * (1 + 1e-12))) + 1) * rec_dt
    g = g[g < t_end * (1 - 1e-12)]
    return rec_dt, np.append(g, t_end)


class OdeEngine:
    """The compiled closed loop of an ``OdeLoop`` (gfstool.cases.ode.model): its wiring cfuncs and tables."""

    def __init__(self, loop: Any):
        from gfstool.sim.ode_wiring import WiringSource, build_wiring

        self.loop = loop
        spec, ctl = loop.spec, loop.control
        self.ctype = {"fis": ok.T_FIS, "pid": ok.T_PID, "fuzzy_pid": ok.T_FUZZY_PID}[ctl.type]
        self.refs: list[Any] = []
        self.ref_idx = []
        for ref in loop.refs:
            ids = [k for k, r in enumerate(self.refs) if r is ref]
            if not ids:
                self.refs.append(ref)
            self.ref_idx.append(ids[0] if ids else len(self.refs) - 1)
        chans = list(ctl.chans.values())
        ws = WiringSource(list(loop.states), list(loop.const_names), dict(ctl.sig), list(ctl.fis_out))
        texts_in = [spec.controller.inputs[n] for n in ctl.in_names] if ctl.type == "fis" else []
        self.module = build_wiring(spec, ws, self.refs, chans, texts_in,
                                   [spec.controller.outputs.get(u, "0") for u in loop.inputs])
        self.continuous = control_period(spec.sim) is None
        nch = len(chans)
        self.ch_i = np.zeros((nch, 4), dtype=np.int64)
        self.ch_f = np.zeros((nch, 4))
        self.zidx = np.full(nch, -1, dtype=np.int64)
        stateful = set(ctl._stateful()) if ctl.type == "fis" else {list(ctl.chans).index(ctl.channel)}
        names = list(ctl.chans)
        nz = 0
        for k, ch in enumerate(chans):
            used_ie = "i" + names[k] in ctl.used
            aw = {"none": ok.AW_NONE, "clamp": ok.AW_CLAMP, "backcalc": ok.AW_BACKCALC}[ch.anti_windup]
            if ctl.type == "fis" and not used_ie:
                aw = ok.AW_NONE
            act = -1
            if aw != ok.AW_NONE or ctl.type != "fis":
                from gfstool.cases.ode.control import _actuator

                act = loop.inputs.index(_actuator(ch, spec.plant, ()))
            self.ch_i[k] = (int(ch.derivative == "error"), aw, act, int(k in stateful))
            lo, hi = ch.limit if ch.limit is not None else (-math.inf, math.inf)
            self.ch_f[k] = (math.nan if ch.n_filter is None else ch.n_filter,
                            math.nan if ch.tracking_time is None else ch.tracking_time, lo, hi)
            if self.continuous and k in stateful:
                self.zidx[k] = nz
                nz += 1
        self.n_z = 2 * nz
        self.n, self.nu = len(loop.states), len(loop.inputs)
        self.n_q = 3 + 2 * self.nu

    @cached_property
    def exact_tables(self) -> list:
        """Per scenario the exact hold's tables (``gfstool.sim.ode_exact``) of ``sim.method: exact``."""
        from gfstool.sim.ode_affine import affine_model

        loop = self.loop
        models = [affine_model(loop.plant, loop.spec.cost.output, row) for row in loop.PS]
        for name, mdl in zip(loop.scenarios, models):
            if not all(np.isfinite(a).all() for a in (mdl.A, mdl.B, mdl.c, mdl.cy)):
                raise SimulationError(f"sim.method exact: the plant's derivatives are not finite in scenario "
                                      f"{name!r} (a division by zero?); an integrator (sim.method rk4 or dop853) "
                                      "reports where the state fails")
        M = oe.substeps([mdl.A for mdl in models], loop.period)
        return [oe.tables(mdl.A, mdl.B, mdl.c, mdl.cy, loop.period, M) for mdl in models]

    # ---------------------------------------------------------------------------------------- one batch

    def _gains(self, env0: dict[str, Any], N: int) -> np.ndarray:
        """(N, 19) the pid / fuzzy_pid constants of ``ode_kernel.sample`` per simulation."""
        from gfstool.cases.ode.control import GAIN_INDEX, SIGNAL_INDEX, _const

        G = np.zeros((N, 19))
        ctl = self.loop.spec.controller
        c = self.loop.control
        bc = lambda v: np.broadcast_to(np.asarray(_const(v, env0), dtype=float), (N,))  # noqa: E731
        if c.type == "pid":
            G[:, 0], G[:, 1], G[:, 2] = bc(ctl.kp), bc(ctl.ki), bc(ctl.kd)
        elif c.type == "fuzzy_pid":
            for g, gi in GAIN_INDEX.items():
                G[:, gi] = bc(ctl.out_scale.get(g, 1.0))
            for i, name in enumerate(c.in_names):
                G[:, 6 + i] = bc(ctl.in_offset.get(name, 0.0))
                G[:, 9 + i] = bc(ctl.in_scale.get(name, 1.0))
                G[:, 12 + i] = SIGNAL_INDEX[name]
            for o, v in enumerate(self.loop.spec.fis.outputs):
                G[:, 15 + o] = GAIN_INDEX[v.name]
        if c.type != "fis":
            G[:, 18] = list(c.chans).index(c.channel)
        return G

    def run(self, fis: CompiledFis | None, params: FisParams | None, env0: dict[str, Any], P: int,
            band: np.ndarray, r_final: np.ndarray, bounds: np.ndarray, record: int = 0,
            needed: Any = None) -> tuple[EngineResult, dict[str, np.ndarray], np.ndarray]:
        """N = P x S loops. ``env0``: {const name: float or (N,)}; band (N,) absolute; r_final (N,);
        bounds (N, n); ``needed``: the metric names the caller reads (None: all; ``sim.method: exact``
        computes only those, the others are nan). Returns the result, the raw monitors and the final
        quadratures (N, n_q)."""
        loop, sim = self.loop, self.loop.spec.sim
        S = len(loop.scenarios)
        N = P * S
        n, nu = self.n, self.nu
        if fis is None:
            fis = compile_fis(_validated_no_fis())
            params = fis.params(1)
        s_fis = kn.writable(fast_structure(fis))
        ip, op, cons = (np.array(a, order="C") for a in fast_params(params))
        pidx = np.repeat(np.arange(P) if ip.shape[0] == P else np.zeros(P, dtype=int), S)
        n_c = len(loop.const_names)
        PC = np.zeros((N, n_c + 1))
        for k, name in enumerate(loop.const_names):
            PC[:, k] = np.broadcast_to(np.asarray(env0[name], dtype=float), (N,))
        PC[:, n_c] = np.tile(np.array(self.ref_idx, dtype=float), P)
        rep = lambda a: np.repeat(np.asarray(a, dtype=float)[None], P, axis=0).reshape((N,) + np.shape(a)[1:])  # noqa: E731
        X0 = rep(loop.x0)
        m = n + self.n_z + self.n_q
        W0 = np.zeros((N, m))
        W0[:, :n] = X0
        u_lo, u_hi = rep(loop.u_lo), rep(loop.u_hi)
        G = self._gains(env0, N)
        t_end = loop.t_end
        rec_dt, t_rec = record_times(sim, t_end, record)
        nch = self.ch_i.shape[0]
        n_in, n_out = s_fis.ints[0], s_fis.ints[1]
        ncols = 1 + n + nu + n_in + 1 + 3 * nch
        R = len(t_rec) + 2 if record else 0
        OUT, XABS, WFIN = np.zeros((N, ok.O_N)), np.zeros((N, n)), np.zeros((N, m))
        REC, NREC = np.zeros((N, R, ncols)), np.zeros(N, dtype=np.int64)
        ZD = np.zeros((N, nch, 5))
        method = ok.M_EULER if sim.method == "euler" else \
            METHODS["dop853" if sim.method in ("zoh", "exact") else sim.method]
        ctl_dt = control_period(sim) or 0.0
        st = ok.OdeSettings(method, float(sim.rtol), float(sim.atol), float(sim.dt), float(t_end),
                            float(sim.max_step), int(sim.max_steps), float(ctl_dt), self.ctype, float(rec_dt), 0.0)
        mod = self.module
        plant_fn = loop.plant.rhs_cfunc
        if plant_fn is None:
            raise SimulationError("a 'python' plant has no compiled right-hand side")
        no_ye = n_out if self.ctype == ok.T_FIS else 0
        tabs = [np.zeros((0, 0))] * op.shape[0]
        if table_ok(fis):  # the output MFs on the grid once per individual (fis_eval_table: the same numbers)
            tabs = [np.zeros((op.shape[1], s_fis.ints[RES])) for _ in range(op.shape[0])]
            for p, tab in enumerate(tabs):
                output_table(s_fis, op[p], tab)
        bundles = []
        for q in range(N if sim.method != "exact" else 0):  # the exact hold builds its tuples in the kernel
            p = pidx[q]
            H = ok.Hot(mod.measure, plant_fn, PC[q], np.zeros(2 + 2 * nch), n, self.n_z)
            C = ok.Cold(mod.observe, mod.outputs, s_fis, ip[p], op[p], cons[p], u_lo[q], u_hi[q], self.ch_i.copy(),
                        self.ch_f.copy(), self.zidx.copy(), np.zeros(1 + 3 * nch), np.zeros(n_in), np.zeros(n_out),
                        np.zeros(no_ye + 1 + 3 * nch), np.zeros(nu), np.zeros(s_fis.ints[WORK]),
                        tabs[p])
            bundles.append((H if not self.continuous else (H, C), H, C))
        band = np.ascontiguousarray(band, dtype=float)
        r_final = np.ascontiguousarray(r_final, dtype=float)
        bounds = np.ascontiguousarray(np.broadcast_to(bounds, (N, n)), dtype=float)

        if sim.method == "exact":
            need = exact_needs(needed)
            Ts = tuple(self.exact_tables)
            TAB = np.ascontiguousarray(np.stack(tabs))
            dims = np.array([n, self.n_z, n_in, n_out, no_ye + 1 + 3 * nch, nu, s_fis.ints[WORK]], dtype=np.int64)
            wiring = (mod.measure, plant_fn, mod.observe, mod.outputs)

            def chunk(q0: int, q1: int) -> None:
                with warnings.catch_warnings():  # numba's note on the cfuncs in ``wiring``: they are typed as such
                    warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
                    oe.simulate_exact_batch(q0, q1, S, wiring, s_fis, ip, op, cons, TAB, pidx, PC, u_lo, u_hi,
                                            self.ch_i, self.ch_f, self.zidx, dims, st, Ts, W0, ZD, G, band,
                                            r_final, bounds, OUT, XABS, WFIN, REC, NREC, need)
            _run_chunks(chunk, N, oe.simulate_exact_batch)
            WFIN[:, n + self.n_z + 1] = WFIN[:, n + self.n_z + 1] if need & oe.NEED_ISE else np.nan
            WFIN[:, n + self.n_z + 2] = WFIN[:, n + self.n_z + 2] if need & oe.NEED_ITAE else np.nan
            XABS[:] = XABS if need & oe.NEED_XABS else np.nan
        else:
            def one(q: int) -> None:
                NREC[q] = ok.simulate_ode(*bundles[q], st, TABLEAU, W0[q], ZD[q], G[q], band[q], r_final[q],
                                          bounds[q], OUT[q], XABS[q], WFIN[q], REC[q])
            _run_all(one, N, ok.simulate_ode)
        status = OUT[:, ok.O_STATUS].astype(np.int64)
        res = EngineResult(WFIN[:, :n].copy(), status != OK, status, OUT[:, ok.O_TFAIL].copy(),
                           OUT[:, ok.O_NSTEP].astype(np.int64), OUT[:, ok.O_NFEV].astype(np.int64), t_end)
        if record:
            K = len(t_rec)
            rows = np.empty((K, N, ncols))
            for q in range(N):
                k = min(int(NREC[q]), K)
                rows[:k, q] = REC[q, :k]
                if k < K:  # a failed run: frozen at its last row, no input
                    rows[k:, q] = REC[q, max(k - 1, 0)]
                    rows[k:, q, 1 + n:1 + n + nu] = 0.0
            res.t = t_rec
            res.X = rows[:, :, 1:1 + n]
            res.U = rows[:, :, 1 + n:1 + n + nu]
            res.fis_in = rows[:, :, 1 + n + nu:1 + n + nu + n_in]
            res.E = rows[:, :, 1 + n + nu + n_in:]
        return res, {"out": OUT, "xabs": XABS}, WFIN[:, n + self.n_z:]


def exact_needs(needed: Any) -> int:
    """The ``gfstool.sim.ode_exact`` NEED_* bits of a set of metric names (None: every metric)."""
    if needed is None:
        return oe.NEED_ALL
    names = set(needed)
    return ((oe.NEED_ISE if "ise" in names else 0) | (oe.NEED_ITAE if "itae" in names else 0)
            | (oe.NEED_XABS if any(k.startswith("max_abs") for k in names) else 0))


def _validated_no_fis():
    from gfstool.spec.base import validate
    from gfstool.spec.fis import FisSpec

    return validate(FisSpec, _NO_FIS)


def _run_all(one, N: int, kernel) -> None:
    """one(q) for q < N on the engine's thread pool (the first call alone: it may compile ``kernel``)."""
    from gfstool.sim.notice import compiling, kernel_cached

    if N == 0:
        return
    first = 0
    if not kernel_cached(kernel):
        import warnings

        from numba.core.errors import NumbaIRAssumptionWarning

        with compiling(kn.cache_location()), warnings.catch_warnings():
            # numba's own pedantic check on the inlined overload (ode_kernel.loop_rhs); the code is right
            warnings.simplefilter("ignore", NumbaIRAssumptionWarning)
            one(0)
        first = 1
    k = min(kn.threads(), N - first)
    if k <= 1:
        for q in range(first, N):
            one(q)
        return
    for _ in kn._pool(k).map(one, range(first, N)):
        pass


def _run_chunks(chunk, N: int, kernel) -> None:
    """chunk(q0, q1) over [0, N) in one contiguous range per thread of the engine's pool (the first
    simulation alone when ``kernel`` may compile)."""
    from gfstool.sim.notice import compiling, kernel_cached

    if N == 0:
        return
    first = 0
    if not kernel_cached(kernel):
        with compiling(kn.cache_location()):
            chunk(0, 1)
        first = 1
    k = min(kn.threads(), N - first)
    if k <= 1:
        chunk(first, N)
        return
    edges = np.linspace(first, N, k + 1).round().astype(int)
    for _ in kn._pool(k).map(lambda j: chunk(int(edges[j]), int(edges[j + 1])), range(k)):
        pass


def metrics(raw: dict[str, np.ndarray], quad: np.ndarray, y0: np.ndarray, r_final: np.ndarray, band: np.ndarray,
            t_end: float, states: tuple[str, ...], inputs: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Every metric by name, each (N,) (see the module docstring)."""
    out = raw["out"]
    nu = len(inputs)
    step = r_final - y0
    sign = np.where(step < 0, -1.0, 1.0)
    dev = np.where(sign > 0, out[:, ok.O_YMAX], out[:, ok.O_YMIN])
    t_out = out[:, ok.O_TOUT]
    m = {"iae": quad[:, 0], "ise": quad[:, 1], "itae": quad[:, 2],
         "overshoot": np.maximum(dev, 0.0) / np.where(np.abs(step) > 0, np.abs(step), 1.0),
         "settling_time": np.maximum(t_out, 0.0), "settled": (t_out < t_end).astype(float), "band": band,
         "final_error": out[:, ok.O_EFIN], "max_error": out[:, ok.O_EMAX],
         "effort": quad[:, 3:3 + nu].sum(axis=1), "energy": quad[:, 3 + nu:3 + 2 * nu].sum(axis=1)}
    for j, u in enumerate(inputs):
        m[f"effort.{u}"] = quad[:, 3 + j]
        m[f"energy.{u}"] = quad[:, 3 + nu + j]
    for i, x in enumerate(states):
        m[f"max_abs.{x}"] = raw["xabs"][:, i]
    return {k: np.array(v, dtype=float) for k, v in m.items()}


__all__ = ["BASE_METRICS", "EngineResult", "OdeEngine", "REASONS", "control_period", "metrics", "n_steps_of",
           "record_times"]
