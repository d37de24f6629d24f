"""The generated wiring of a ``case: ode`` controller: expressions -> three numba cfuncs (``measure``,
``observe``, ``outputs``) with the plant's right-hand-side signature (``gfstool.plants.ode.RHS_SIGNATURE``).

Layouts (what ``gfstool.sim.ode_kernel`` reads):

- ``p`` (n_c,): the plant params, the controller's gains, the genome's scales, then the reference selector
  (index of the scenario's reference among the distinct ones);
- ``measure(t, x, p, _, m)``: ``m = [r, y, y_0, ref_0, y_1, ref_1, ...]`` (y = ``cost.output``; per error
  channel its output and reference);
- ``E = [r, e_0, de_0, ie_0, e_1, ...]``: the reference and the channels' signals (wiring names ``c``, ``dc``,
  ``ic``); ``observe(t, x, p, E, xin)`` the FIS inputs;
- ``YE = [FIS outputs..., E...]``; ``outputs(t, x, p, YE, u)`` the plant inputs before saturation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gfstool.expr import to_python_source
from gfstool.plants.ode import wiring_module


@dataclass(frozen=True)
class WiringSource:
    """The names of a spec's wiring and what the generated code reads them from."""

    states: list[str]
    consts: list[str]  # params, gains, scales (p[0..])
    signals: dict[str, tuple[str, int, int]]  # wiring name -> (channel, kind 0 e / 1 de / 2 ie, channel index)
    fis_out: list[str]


def _function(name: str, args: str, lines: list[str]) -> str:
    return "\n".join([f"def {name}({args}):"] + [f"    {ln}" for ln in lines] + ["    return 0"]) + "\n"


def _reference_lines(refs: list[Any], params: list[str], rename: dict[str, str], i_sel: int) -> list[str]:
    """``r = ...`` for each distinct reference (``ReferenceSpec``), chosen by p[i_sel]."""
    out = []
    for k, ref in enumerate(refs):
        if ref.signal is not None:
            src = to_python_source(ref.signal, params + ["t"], rename=rename)
        else:
            amp = ref.step
            a = repr(float(amp)) if isinstance(amp, (int, float)) else to_python_source(str(amp), params,
                                                                                        rename=rename)
            src = f"({a}) if t >= {float(ref.at)!r} else 0.0"
        out.append(("if" if k == 0 else "elif") + f" p[{i_sel}] == {float(k)!r}:")
        out.append(f"    r = {src}")
    out.append("else:")
    out.append("    r = math.nan")
    return out


def build_wiring(spec: Any, ws: WiringSource, refs: list[Any], channels: list[Any], inputs_text: list[str],
                 outputs_text: list[str]):
    """The generated module (``measure``, ``observe``, ``outputs`` cfuncs) of a spec: ``refs`` the distinct
    references, ``channels`` the ``ErrorSpec`` of each channel, ``inputs_text`` one expression per FIS input,
    ``outputs_text`` one per plant input."""
    params = list(spec.plant.params)
    states = ws.states
    xr = {s: f"x[{i}]" for i, s in enumerate(states)}
    pr = {c: f"p[{k}]" for k, c in enumerate(ws.consts)}
    i_sel = len(ws.consts)
    gains = list(spec.controller.gains)
    meas = _reference_lines(refs, params, {q: pr[q] for q in params}, i_sel)
    meas.append("m[0] = r")
    sy = states + params + ["t"]
    ry = {**xr, **{q: pr[q] for q in params}}
    meas.append(f"m[1] = {to_python_source(spec.cost.output, sy, rename=_used(spec.cost.output, sy, ry))}")
    cref = params + gains + ["t", "r"]
    rc = {**{q: pr[q] for q in params + gains}, "r": "r"}
    for k, ch in enumerate(channels):
        y = ch.output if ch.output is not None else spec.cost.output
        meas.append(f"m[{2 + 2 * k}] = {to_python_source(y, sy, rename=_used(y, sy, ry))}")
        meas.append(f"m[{3 + 2 * k}] = {to_python_source(ch.reference, cref, rename=_used(ch.reference, cref, rc))}")
    names = states + ws.consts + ["t", "r"] + list(ws.signals)
    ren = {**xr, **pr, "r": "E[0]"}
    ren.update({n: f"E[{1 + 3 * k + kind}]" for n, (_, kind, k) in ws.signals.items()})
    obs = [f"xin[{i}] = {to_python_source(text, names, rename=_used(text, names, ren))}"
           for i, text in enumerate(inputs_text)] or ["pass"]
    no = len(ws.fis_out)
    names_o = names + ws.fis_out
    ren_o = {**xr, **pr, "r": f"YE[{no}]"}
    ren_o.update({n: f"YE[{no + 1 + 3 * k + kind}]" for n, (_, kind, k) in ws.signals.items()})
    ren_o.update({o: f"YE[{j}]" for j, o in enumerate(ws.fis_out)})
    outs = [f"u[{j}] = {to_python_source(text, names_o, rename=_used(text, names_o, ren_o))}"
            for j, text in enumerate(outputs_text)] or ["pass"]
    return wiring_module(_function("measure", "t, x, p, a, m", meas), _function("observe", "t, x, p, E, xin", obs),
                         _function("outputs", "t, x, p, YE, u", outs))


def _used(text: str, names: list[str], rename: dict[str, str]) -> dict[str, str]:
    """The part of ``rename`` the expression uses (to_python_source refuses names it does not know)."""
    from gfstool.expr import compile_expr

    used = set(compile_expr(text, names).names)
    return {k: v for k, v in rename.items() if k in used}


__all__ = ["WiringSource", "build_wiring"]
