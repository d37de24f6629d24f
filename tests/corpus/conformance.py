"""The conformance corpus: every FIS example Debian's ``fuzzylite`` and ``octave-fuzzy-logic-toolkit`` packages
install, evaluated by gfstool and compared with fuzzylite's own output table (``.fld``) and, for ``.fis``
files, Octave's ``evalfis`` (golden CSVs under ``tests/corpus/octave/``, made by ``make_conformance.py``).

Tolerance: an output is *within* when max |gfstool - reference| <= tol * (hi - lo) of that output's range,
tol = 1e-3 (the issue's bound); ``TIGHT`` = 1e-6 is reported where the two tools' discretisations agree.
Rows where fuzzylite writes ``nan`` (no rule fired, fuzzylite's default ``nan``) must be rows where no rule
fired in gfstool either (gfstool then returns the output default, a number).
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FUZZYLITE = Path("/usr/share/doc/fuzzylite/examples")
OCTAVE_PKG = sorted(Path("/usr/share/octave/packages").glob("fuzzy-logic-toolkit-*"))
HERE = Path(__file__).resolve().parent
OCTAVE_GOLDEN = HERE / "octave"
TOL = 1e-3
TIGHT = 1e-6
_LOST = ("fuzzylite's FIS exporter writes an antecedent on an output (its chained rules, e.g. 'if Power is "
         "LOW then InversePower is HIGH') as 0, so the .fis rules for {out} have no antecedent and the file "
         "cannot express that output (MATLAB skips such rules: gfstool gives the mid-range default); "
         "only {kept} is compared")
#: key -> (outputs compared, why): files that cannot express some outputs of the system their table is from
PARTIAL: dict[str, tuple[tuple[str, ...], str]] = {
    "fuzzylite/mamdani/SimpleDimmerChained.fis": (("Power",), _LOST.format(out="InversePower", kept="Power")),
    "fuzzylite/mamdani/SimpleDimmerInverse.fis": (("Power",), _LOST.format(out="InversePower", kept="Power")),
    "fuzzylite/mamdani/Laundry.fis": (("Detergent",), _LOST.format(out="Cycle", kept="Detergent")),
}
#: every n-th .fld row is also evaluated by Octave (evalfis runs ~85 evaluations/s, formats-notes)
OCTAVE_STRIDE = 8


def corpus_files() -> list[Path]:
    """Every .fis/.fll/.fcl example of the two packages (fails, never skips, when a package is missing)."""
    if not FUZZYLITE.is_dir():
        raise AssertionError(f"{FUZZYLITE} missing: apt-get install -y fuzzylite (.ci/run installs it)")
    if not OCTAVE_PKG:
        raise AssertionError("Octave fuzzy-logic-toolkit missing: apt-get install -y octave-fuzzy-logic-toolkit")
    files = sorted(p for p in FUZZYLITE.rglob("*") if p.suffix in (".fis", ".fll", ".fcl"))
    files += sorted(OCTAVE_PKG[-1].glob("*.fis"))
    return files


def key(path: Path) -> str:
    """A stable id: ``fuzzylite/<path under examples>`` or ``octave/<file>``."""
    if FUZZYLITE in path.parents:
        return "fuzzylite/" + str(path.relative_to(FUZZYLITE))
    return "octave/" + path.name


def fld_of(path: Path) -> Path | None:
    """fuzzylite's table for a file: beside it, or (``original/...`` and the Octave package's files) beside
    the same system in fuzzylite's translated examples."""
    cands = [path.with_suffix(".fld")]
    if FUZZYLITE in path.parents:
        rel = path.relative_to(FUZZYLITE)
        if rel.parts[0] == "original":
            cands.append(FUZZYLITE.joinpath(*rel.parts[1:]).with_suffix(".fld"))
    else:
        for kind in ("mamdani", "takagi-sugeno"):
            cands.append(FUZZYLITE / kind / "octave" / path.with_suffix(".fld").name)
    return next((c for c in cands if c.exists()), None)


def read_fld(path: Path) -> tuple[list[str], np.ndarray]:
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    return lines[0], np.array(lines[1:], dtype=float)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


@dataclass
class Result:
    key: str
    status: str  # "ok" | "refused" | "off"
    reason: str = ""
    errors: dict[str, float] = field(default_factory=dict)  # reference -> max error / output range
    rows: int = 0


def evaluate_file(path: Path):
    """(spec, inputs x, gfstool y, no_fire mask, fld outputs) for a corpus file; raises GfsError when refused."""
    from gfstool.fis import compile_fis, evaluate_with_info
    from gfstool.io import load_fis

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = load_fis(path).spec
    fld = fld_of(path)
    if fld is None:
        raise AssertionError(f"{path}: no .fld table beside it or its translation")
    head, table = read_fld(fld)
    n_in = len(spec.inputs)
    if len(head) != n_in + len(spec.outputs):
        raise AssertionError(f"{path}: {fld.name} has {len(head)} columns, the FIS {n_in}+{len(spec.outputs)}")
    x, ref = table[:, :n_in], table[:, n_in:]
    y, no_fire = evaluate_with_info(compile_fis(spec), None, x)
    return spec, x, y, no_fire, ref


def max_error(spec, y, no_fire, ref) -> tuple[float, str]:
    """Largest |y - ref| relative to the output range over rows where ref is a number, and a message when
    a NaN row of ``ref`` is a row where gfstool fired a rule and gave a number (a NaN on both sides, e.g. a
    formula's 0/0, agrees), or gfstool gives no number where ref has one."""
    worst, msg = 0.0, ""
    for o, v in enumerate(spec.outputs):
        width = (v.range[1] - v.range[0]) or 1.0
        nan = np.isnan(ref[:, o])
        fired = ~no_fire[:, o] if no_fire.ndim == 2 else ~no_fire
        fired_nan = nan & fired & np.isfinite(y[:, o])
        if fired_nan.any():
            msg = f"{int(fired_nan.sum())} rows where fuzzylite gives nan but gfstool fired a rule ({v.name})"
        lost = ~nan & ~np.isfinite(y[:, o])
        if lost.any():
            msg = f"{int(lost.sum())} rows where gfstool gives no number but the reference does ({v.name})"
        ok = ~nan & np.isfinite(y[:, o])
        if ok.any():
            worst = max(worst, float(np.max(np.abs(y[ok, o] - ref[ok, o]))) / width)
    return worst, msg


def octave_golden(path: Path) -> Path:
    return OCTAVE_GOLDEN / (key(path).replace("/", "__") + ".csv")


def n_inputs_of_fis(path: Path) -> int:
    import re

    m = re.search(r"^\s*NumInputs\s*=\s*(\d+)", path.read_text(), re.M)
    if not m:
        raise AssertionError(f"{path}: no NumInputs=")
    return int(m.group(1))


def reference_fld(path: Path) -> Path | None:
    """The fuzzylite table a file is compared with: the one beside it; for fuzzylite's ``original/`` files
    (its own systems), the table of the same system's translation. ``original/`` .fis files
    under ``octave/`` and the Octave package's files are Octave's systems (e.g. ``AggMethod='sum'``, which fuzzylite's
    translation turned into probor): they are compared with Octave only."""
    beside = path.with_suffix(".fld")
    if beside.exists():
        return beside
    if FUZZYLITE in path.parents:
        rel = path.relative_to(FUZZYLITE)
        if path.suffix == ".fll" or "octave" not in rel.parts:
            return fld_of(path)
    return None


def _resolution_of_table(path: Path, spec) -> int:
    """The centroid resolution fuzzylite computed the table with: the FLL's own, else its sibling FLL's."""
    if path.suffix == ".fll":
        return spec.resolution
    import re

    fll = path.with_suffix(".fll")
    m = re.search(r"defuzzifier:\s*\w+\s+(\d+)", fll.read_text()) if fll.exists() else None
    return int(m.group(1)) if m else 100


def _errors(spec, x, y, no_fire, ref, matched=None) -> tuple[float, float | None, str]:
    """(raw max error, quadrature-matched max error, message) relative to each output's range."""
    raw, msg = max_error(spec, y, no_fire, ref)
    tight = None
    if matched is not None:
        tight, _ = max_error(spec, matched, no_fire, ref)
    return raw, tight, msg


def check_file(path: Path) -> Result:
    """Import and evaluate one corpus file and compare it with every reference it has."""
    import re
    import sys

    from gfstool.errors import GfsError
    from gfstool.fis import compile_fis, evaluate_with_info
    from gfstool.io import load_fis

    sys.path.insert(0, str(HERE.parent))
    from test_formats_helpers import tool_centroid

    res = Result(key(path), "ok")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            spec = load_fis(path).spec
    except GfsError as exc:
        res.status, res.reason = "refused", str(exc).splitlines()[0].replace(str(path), path.name)
        return res
    c = compile_fis(spec)
    # the 'same rule' recomputation (test_formats_helpers.aggregated) takes rules that read inputs only
    centroid = spec.type == "mamdani" and spec.defuzzification == "centroid" and c.n_levels == 1
    fld = reference_fld(path)
    if fld is not None:
        head, table = read_fld(fld)
        x, ref = table[:, :len(spec.inputs)], table[:, len(spec.inputs):]
        y, no_fire = evaluate_with_info(c, None, x)
        if res.key in PARTIAL:  # drop the outputs the file cannot express (NaN on both sides, no rule fired)
            drop = [o for o, v in enumerate(spec.outputs) if (v.label or v.name) not in PARTIAL[res.key][0]]
            ref = ref.copy()
            ref[:, drop] = np.nan
            no_fire = np.array(np.broadcast_to(no_fire, y.shape) if no_fire.ndim == 2 else
                               np.repeat(no_fire[:, None], y.shape[1], 1))
            no_fire[:, drop] = True
        matched = (fuzzylite_lock_previous(path, spec, c, x, y, no_fire) if locked_outputs(path)
                   else tool_centroid(c, x, "midpoint", _resolution_of_table(path, spec), empty_nan=True) if centroid
                   else fuzzylite6_tsukamoto(c, x) if spec.type == "tsukamoto"
                   else hybrid_centroid(c, spec, x, y, _resolution_of_table(path, spec)) if spec.type == "hybrid"
                   else fuzzylite_mom(c, spec, x, y, _resolution_of_table(path, spec))
                   if spec.type == "mamdani" and spec.defuzzification == "mom"
                   else None)
        raw, tight, msg = _errors(spec, x, y, no_fire, ref, matched)
        res.errors["fuzzylite"] = raw
        if tight is not None:
            res.errors["fuzzylite (same rule)"] = tight
        res.rows += len(x)
        if msg:
            res.status, res.reason = "off", msg
    golden = octave_golden(path)
    if path.suffix == ".fis":
        if golden.with_suffix(".err").exists():
            res.errors["octave refuses"] = float("nan")
            res.reason = res.reason or "Octave: " + golden.with_suffix(".err").read_text().splitlines()[1][:120]
        elif golden.exists():
            lines = golden.read_text().splitlines()
            if f"sha256[:16]={digest(path)}" not in lines[0]:
                raise AssertionError(f"{golden.name} was made from another {path.name}: run tests/corpus/make_conformance.py")
            data = np.array([ln.split() for ln in lines[1:]], dtype=float)
            x, ref = data[:, :len(spec.inputs)], data[:, len(spec.inputs):]
            y, no_fire = evaluate_with_info(c, None, x)
            sugeno_max = spec.type == "sugeno" and spec.aggregation == "max" and spec.defuzzification == "wtaver"
            hedged = bool(re.search(r"\.[1-9]", path.read_text().split("[Rules]", 1)[1]))
            matched = (octave_hedged(path, spec, c, x) if hedged else
                       tool_centroid(c, x, "trapz", 201) if centroid else
                       octave_sugeno(spec, c, x) if sugeno_max else None)
            raw, tight, msg = _errors(spec, x, y, no_fire, ref, matched)
            res.errors["octave"] = raw
            if tight is not None:
                res.errors["octave (same rule)"] = tight
            res.rows += len(x)
            if msg and res.status == "ok":
                res.status, res.reason = "off", "Octave: " + msg
    if not res.errors:
        res.status, res.reason = "off", "no reference (no .fld table and no Octave golden)"
    return res


def hybrid_centroid(c, spec, x: np.ndarray, y: np.ndarray, n: int) -> np.ndarray:
    """gfstool's outputs ``y (B, n_out)`` with every centroid (Mamdani) output of a hybrid FIS replaced by
    fuzzylite's midpoint rule on ``n`` cells applied to gfstool's aggregated set (NaN where it is empty)."""
    from test_formats_helpers import aggregated

    out = np.array(y, dtype=float, copy=True)
    for o, v in enumerate(spec.outputs):
        if spec.output_kind(v) != "mamdani" or spec.output_defuzz(v) != "centroid":
            continue
        lo, hi = c.out_range[o]
        nodes = lo + (np.arange(n) + 0.5) * (hi - lo) / n
        g = aggregated(c, x, o, nodes)
        area = g.sum(-1)
        out[:, o] = np.where(area > 0, (g * nodes).sum(-1) / np.where(area > 0, area, 1.0), np.nan)
    return out


def aggregated(c, x: np.ndarray, o: int, y: np.ndarray) -> np.ndarray:
    """gfstool's aggregated set of output ``o`` at nodes ``y (N,)`` for inputs ``x (B, n_in)`` (B, N); as
    test_formats_helpers.aggregated, with the consequents that rules reading outputs (chained) need."""
    from gfstool.fis.evaluate import _aggregate_grid, _onehot, conclusion_strengths, firing
    from gfstool.fis.membership import membership

    p = c.params(1)
    w = conclusion_strengths(c, firing(c, p.in_params, np.asarray(x, float)[None], p.cons), o)
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    mu = np.stack([membership(int(c.out_type[m]), p.out_params[0, m], y) for m in range(s0, s1)])[None]
    return _aggregate_grid(c, w, mu, _onehot(p.cons[:, :, o], s1 - s0), int(c.out_agg[o]))[0]


def fuzzylite_mom(c, spec, x: np.ndarray, y: np.ndarray, n: int) -> np.ndarray:
    """fuzzylite's MeanOfMaximum (v6.0 src/defuzzifier/MeanOfMaximum.cpp) on gfstool's aggregated set: the
    middle of the *first* plateau at the maximum over ``n`` midpoint cells (equality to 1e-6), where MATLAB
    and gfstool average every grid point at the maximum. Other outputs keep gfstool's ``y``. (B, n_out)."""

    out = np.array(y, dtype=float, copy=True)
    for o, v in enumerate(spec.outputs):
        if spec.output_defuzz(v) != "mom":
            continue
        lo, hi = c.out_range[o]
        nodes = lo + (np.arange(n) + 0.5) * (hi - lo) / n
        g = aggregated(c, x, o, nodes)
        for b, row in enumerate(g):
            ymax, xs, xl, same = -1.0, lo, hi, False
            for xv, mv in zip(nodes, row):
                if mv > ymax + 1e-6:
                    ymax, xs, xl, same = mv, xv, xv, True
                elif same and abs(mv - ymax) <= 1e-6:
                    xl = xv
                elif mv < ymax - 1e-6:
                    same = False
            out[b, o] = 0.5 * (xs + xl) if ymax > 0 else np.nan
    return out


def _fl6_inverse(kind: str, q: np.ndarray, w: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """fuzzylite 6.0's ``Term::tsukamoto(w, min, max)`` (git tag v6.0, src/term/*.cpp), which wrote the
    Debian package's .fld tables; fuzzylite 7 / pyfuzzylite 8 and gfstool use the exact inverses instead.
    SShape/ZShape take the nearer of two candidates (one past the end), Concave evaluates the MF at w,
    Sigmoid returns the range end at w = 1 / w = 0 (Op::isEq, macheps 1e-6)."""
    from gfstool.fis.registry import BY_NAME

    mf = lambda x: BY_NAME[kind].np(q, x)  # noqa: E731
    with np.errstate(all="ignore"):
        if kind == "ramp":
            return q[0] + w * (q[1] - q[0])
        if kind == "sigmoid":
            a, b = q
            z = b + np.log(1.0 / w - 1.0) / -a
            z = np.where(np.abs(w - 1.0) < 1e-6, hi if a >= 0 else lo, z)
            return np.where(np.abs(w) < 1e-6, lo if a >= 0 else hi, z)
        if kind in ("sshape", "zshape"):
            s_, e_ = q
            d2 = (e_ - s_) ** 2
            if kind == "sshape":
                a, b = s_ + np.sqrt(0.5 * w * d2), e_ + np.sqrt(-0.5 * (w - 1.0) * d2)
            else:
                a, b = s_ + np.sqrt(-0.5 * (w - 1.0) * d2), e_ + np.sqrt(0.5 * w * d2)
            return np.where(np.abs(w - mf(a)) < np.abs(w - mf(b)), a, b)
        if kind == "concave":
            i, e = q
            return (i - e) / mf(w) + 2 * e - i
    raise ValueError(f"no fuzzylite 6 Tsukamoto inverse for {kind}")


def fuzzylite6_tsukamoto(c, x: np.ndarray) -> np.ndarray:
    """The weighted average of fuzzylite 6.0's Tsukamoto inverses at gfstool's firing strengths (each rule's
    activated term once, fuzzylite's WeightedAverage): (B, n_out), NaN where no rule fires."""
    from gfstool.fis.evaluate import firing

    p = c.params(1)
    w = firing(c, p.in_params, np.asarray(x, float)[None])[0]  # (B, R)
    out = np.full((len(x), c.n_out), np.nan)
    for o in range(c.n_out):
        lo, hi = c.out_range[o]
        num = np.zeros(len(x))
        den = np.zeros(len(x))
        for r in range(w.shape[1]):
            k = int(p.cons[0, r, o])
            if k < 0:
                continue
            m = int(c.out_start[o]) + k
            kind = c.spec.outputs[o].terms[k].type
            q = p.out_params[0, m, :2]
            z = _fl6_inverse(kind, q, w[:, r], lo, hi)
            num += np.where(w[:, r] > 0, w[:, r] * z, 0.0)
            den += w[:, r]
        with np.errstate(all="ignore"):
            out[:, o] = np.where(den > 0, num / den, np.nan)
    return out


def octave_sugeno(spec, c, x: np.ndarray) -> np.ndarray:
    """Octave's Sugeno evaluation on gfstool's firing strengths: rules concluding the same output term are
    aggregated with AggMethod (max here) before the weighted average (fuzzy-logic-toolkit 0.4.6 evalfis;
    MATLAB, fuzzylite and gfstool weight each rule). NaN where no rule fires. (B, n_out)."""
    from gfstool.fis.evaluate import firing

    p = c.params(1)
    w = firing(c, p.in_params, np.asarray(x, float)[None])[0]  # (B, R)
    out = np.full((len(x), len(spec.outputs)), np.nan)
    xs = np.clip(x, c.in_range[:, 0], c.in_range[:, 1]) if c.clip_inputs else x
    for o, v in enumerate(spec.outputs):
        num = den = 0.0
        for m, t in enumerate(v.terms):
            rules = c.cons[:, o] == m
            if not rules.any():
                continue
            wm = w[:, rules].max(axis=1)
            z = t.params[0] if t.type == "constant" else xs @ np.array(t.params[:-1]) + t.params[-1]
            num, den = num + wm * z, den + wm
        with np.errstate(invalid="ignore", divide="ignore"):
            out[:, o] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    return out


def locked_outputs(path: Path) -> set[str]:
    """Outputs with fuzzylite's ``lock-previous: true`` in the FLL the table was made from (the file itself or
    its sibling .fll)."""
    import re

    fll = path if path.suffix == ".fll" else path.with_suffix(".fll")
    if not fll.exists():
        return set()
    blocks = re.split(r"^(?=OutputVariable:|RuleBlock:|InputVariable:)", fll.read_text(), flags=re.M)
    return {b.split()[1] for b in blocks if b.startswith("OutputVariable:") and re.search(r"lock-previous:\s*true", b)}


def fuzzylite_lock_previous(path: Path, spec, c, x: np.ndarray, y: np.ndarray, no_fire: np.ndarray) -> np.ndarray:
    """fuzzylite's ``lock-previous`` (v6.0 OutputVariable::defuzzify) on gfstool's outputs, row by row in the
    table's order: a locked output that no rule fires keeps the previous row's value (NaN on the first row),
    and outputs whose formulas read outputs are recomputed from the held values (gfstool's own
    ``_weighted_one`` with those values). (B, n_out)."""
    from gfstool.fis.evaluate import _weighted_one, firing

    locked = locked_outputs(path)
    names = [v.label or v.name for v in spec.outputs]
    reads = [bool(r) for r in __import__("gfstool.spec.fis", fromlist=["formula_reads"]).formula_reads(spec)]
    p = c.params(1)
    w = firing(c, p.in_params, np.asarray(x, float)[None])  # (1, B, R)
    nf = np.broadcast_to(no_fire, y.shape) if no_fire.ndim == 2 else np.repeat(no_fire[:, None], y.shape[1], 1)
    out = np.array(y, dtype=float, copy=True)
    for b in range(len(x)):
        for o in c.out_order:
            if names[o] in locked and nf[b, o]:
                out[b, o] = out[b - 1, o] if b else np.nan
            elif reads[o]:
                done = {v.name: out[None, b:b + 1, q] for q, v in enumerate(spec.outputs)}
                val, empty = _weighted_one(c, p, w[:, b:b + 1], x[None, b:b + 1], o, int(c.out_kind[o]),
                                           int(c.out_agg[o]), int(c.out_defuzz[o]), done)
                out[b, o] = np.nan if empty[0, 0] else val[0, 0]
    return out


def _fis_rule_codes(path: Path) -> list[tuple[list[float], list[float], float]]:
    """The [Rules] lines of a .fis file as (antecedent codes, consequent codes, weight), as Octave reads them."""
    import re

    text = path.read_text().split("[Rules]", 1)[1]
    out = []
    for ln in text.splitlines():
        m = re.match(r"^\s*([-\d.\s]+),([-\d.\s]+)\(([\d.]+)\)\s*:\s*\d", ln)
        if m:
            out.append(([float(t) for t in m.group(1).split()], [float(t) for t in m.group(2).split()],
                        float(m.group(3))))
    return out


def _octave_code(code: float) -> tuple[int, float, bool]:
    """Octave's get_mf_index_and_hedge: (MF index, power 10 * fraction (0: none), not)."""
    k = int(abs(code))
    return k, round(100 * (abs(code) - k)) / 10, code < 0


def octave_hedged(path: Path, spec, c, x: np.ndarray) -> np.ndarray:
    """Octave's evaluation of a .fis file with hedge codes, on gfstool's memberships (fuzzy-logic-toolkit 0.4.6
    private/get_mf_index_and_hedge.m, fuzzify_input.m, eval_rules_sugeno.m, aggregate_output_sugeno.m): an
    antecedent code k.f is mu_k^(10 f) (then NOT for a negative code), where fuzzylite (and gfstool) read .3
    as its 'extremely'; a Sugeno conclusion's code makes the singleton's height w^(1 / (10 f)) of that
    conclusion alone, where fuzzylite hedges the degree and carries it on to the next conclusions; singletons
    at one place are aggregated with AggMethod. Mamdani: antecedent hedges only. (B, n_out), NaN: no rule."""
    from gfstool.fis.membership import membership_mixed
    from gfstool.fis.norms import np_snorm_reduce, np_tnorm_reduce
    from gfstool.fis.registry import AGG_SNORM

    codes = _fis_rule_codes(path)
    if len(codes) != c.n_rules:
        raise AssertionError(f"{path.name}: {len(codes)} rule lines, {c.n_rules} rules")
    p = c.params(1)
    xs = np.clip(x, c.in_range[:, 0], c.in_range[:, 1]) if c.clip_inputs else x
    mu = membership_mixed(c.in_type, p.in_params[0][None], xs[:, c.in_var])  # (B, Mi)
    w = np.empty((len(x), c.n_rules))
    for r, (ante, _, weight) in enumerate(codes):
        cols = []
        for i, code in enumerate(ante):
            k, h, neg = _octave_code(code)
            if k == 0:
                continue
            m = mu[:, c.in_start[i] + k - 1]
            m = m ** h if h else m
            cols.append(1.0 - m if neg else m)
        m = np.stack(cols, -1)
        w[:, r] = weight * (np_tnorm_reduce(c.and_op, m) if c.conn[r] == 0 else np_snorm_reduce(c.or_op, m))
    out = np.full((len(x), c.n_out), np.nan)
    if not c.is_sugeno:
        if any(_octave_code(t)[1] for _, cons, _ in codes for t in cons):
            raise AssertionError(f"{path.name}: Octave's hedges on Mamdani conclusions are not reproduced here")
        from test_formats_helpers import _trapezoid
        from gfstool.fis.evaluate import _aggregate_grid, _onehot
        from gfstool.fis.membership import membership

        for o in range(c.n_out):
            lo, hi = c.out_range[o]
            y = np.linspace(lo, hi, 201)
            s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
            mo = np.stack([membership(int(c.out_type[m]), p.out_params[0, m], y) for m in range(s0, s1)])[None]
            g = _aggregate_grid(c, w[None], mo, _onehot(p.cons[:, :, o], s1 - s0))[0]
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, o] = _trapezoid(g * y, y, axis=-1) / _trapezoid(g, y, axis=-1)
        return out
    for o, v in enumerate(spec.outputs):
        heights = np.zeros((len(x), len(v.terms)))
        for r, (_, cons, _) in enumerate(codes):
            k, h, neg = _octave_code(cons[o])
            if k == 0:
                continue
            hr = w[:, r] ** (1.0 / h) if h else w[:, r]
            hr = 1.0 - hr if neg else hr
            heights[:, k - 1] = np_snorm_reduce(int(AGG_SNORM[c.agg_op]), np.stack([heights[:, k - 1], hr], -1))
        z = np.array([t.params[0] for t in v.terms])  # the corpus's hedged Sugeno files have constant terms
        den = heights.sum(-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[:, o] = np.where(den > 0, (heights * z).sum(-1) / np.where(den > 0, den, 1.0), np.nan)
    return out


def write_docs_table(doc: Path) -> None:
    """Replace the section between the conformance markers of docs/formats.md with the per-file numbers."""
    import sys

    sys.path.insert(0, str(HERE.parent / "formats"))
    from test_conformance import DEFINITION, EXPECTED_REFUSALS, OCTAVE_DEFINITION, WIDER

    results = [check_file(p) for p in corpus_files()]
    ok = [r for r in results if r.status == "ok"]
    refused = [r for r in results if r.status == "refused"]

    def fmt(v: float | None) -> str:
        return "-" if v is None else ("refuses" if v != v else f"{v:.1e}")

    raw = [[v for k, v in r.errors.items() if v == v and "same" not in k] for r in ok]
    within = sum(all(v <= TOL for v in e) for e in raw)
    tight = sum(all(v <= TIGHT for v in e) for e in raw)
    defined = sum(r.key in DEFINITION or r.key in OCTAVE_DEFINITION for r in ok)
    wider = len(ok) - within - defined
    same = [v for r in ok for k, v in r.errors.items() if "same" in k]
    n_fis = sum(r.key.endswith(".fis") for r in results)
    lines = ["<!-- conformance:begin (generated by python tests/corpus/make_conformance.py --docs) -->", "",
             f"**{len(results)} files** ({n_fis} `.fis`, the rest `.fll` / `.fcl`): **{len(ok)} imported and "
             f"evaluated**, {len(refused)} refused, each on the test's explicit list with its reason. Of the "
             f"{len(ok)}: {tight} agree with every reference to {TIGHT:g} of the output range, {within} within "
             f"{TOL:g}, {wider} within the wider bound stated in the note (from the two tools' "
             f"discretisations or rules), and {defined} differ by definition (the note says how; the reference "
             f"tool's definition applied to gfstool's firing strengths reproduces its table to {TIGHT:g}). "
             f"{len(PARTIAL)} `.fis` files are compared on the outputs they can express (note). "
             f"The 'same rule' columns apply the reference tool's own quadrature "
             f"(fuzzylite: midpoint on its resolution; Octave: trapz on 201 points), Octave's Sugeno "
             f"aggregation or Octave's hedge codes to gfstool's aggregated sets / memberships: max {max(same):.1e} over {len(same)} comparisons, so "
             f"what remains in the raw columns is the discretisation (or the definition, where the note says so). "
             f"Errors are max |gfstool - reference| / "
             f"(hi - lo) over the reference's rows (.fld: 1024; Octave: every {OCTAVE_STRIDE}th of them).", "",
             "| file | rows | fuzzylite .fld | same rule | Octave evalfis | same rule | note |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        if r.status == "refused":
            why = EXPECTED_REFUSALS.get(r.key, ("NOT ON THE LIST", ""))[0]
            lines.append(f"| `{r.key}` | - | - | - | - | - | refused: {why} |")
            continue
        e = r.errors
        note = (WIDER[r.key][1] if r.key in WIDER else DEFINITION[r.key] if r.key in DEFINITION
                else OCTAVE_DEFINITION[r.key] if r.key in OCTAVE_DEFINITION else r.reason)
        if r.key in PARTIAL:
            note = "; ".join(n for n in (PARTIAL[r.key][1], note) if n)
        lines.append(f"| `{r.key}` | {r.rows} | {fmt(e.get('fuzzylite'))} | {fmt(e.get('fuzzylite (same rule)'))} "
                     f"| {fmt(e.get('octave', e.get('octave refuses')))} | {fmt(e.get('octave (same rule)'))} | {note} |")
    lines += ["", "<!-- conformance:end -->"]
    text = doc.read_text()
    begin, end = text.find("<!-- conformance:begin"), text.find("<!-- conformance:end -->")
    block = "\n".join(lines)
    if begin >= 0 and end >= 0:
        text = text[:begin] + block + text[end + len("<!-- conformance:end -->"):]
    else:
        text = text.rstrip("\n") + "\n\n## Conformance corpus (real files)\n\n" + block + "\n"
    doc.write_text(text)
