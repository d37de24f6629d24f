"""Genome templates compiled against a FIS: genes (P, G) -> FisParams, scaling factors, a FisSpec.

``build_genome(genome_spec, fis_spec)`` checks the template against the FIS and returns a ``Genome``.
Decoding is vectorized over the population (loops run over terms and genes, never individuals) and
always yields a valid FIS: genes are clipped into their bounds, then every templated MF is repaired
(``gfstool.genome.repair``): points sorted, inside the variable's universe, support width > 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gfstool.errors import SpecError
from gfstool.expr import Expr, compile_expr
from gfstool.fis import registry as REG
from gfstool.fis.compiled import CompiledFis, FisParams, compile_fis
from gfstool.ga.space import GeneSpace
from gfstool.genome.repair import clip_genes, min_width, repair_params
from gfstool.spec.base import format_loc, validate
from gfstool.spec.fis import N_PARAMS, FisSpec, RuleGrid, VariableSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.yamlload import LineMap

#: shapes whose every parameter can be a free gene (registry entries with ``free_bounds``)
FREE_SHAPES = REG.FREE_SHAPES


@dataclass(frozen=True)
class _Slot:
    """One templated term: where its parameters go and where they come from.

    side 'in'/'out'; var, term: indices in spec.inputs/outputs; mf: global MF index in in/out params;
    col0: first parameter column (constant terms sit in the last column); lo, hi: the universe.
    sources: per parameter a float (constant), an Expr of named genes, or an int (gene column).
    """

    side: str
    var: int
    term: int
    mf: int
    kind: str
    col0: int
    lo: float
    hi: float
    sources: tuple[Any, ...]
    key: str

    @property
    def n(self) -> int:
        return len(self.sources)


@dataclass(frozen=True, eq=False)
class Genome:
    """A compiled genome template.

    space: the GeneSpace (G genes); fis: the FIS structure decoded parameters belong to (the template
    may change a term's shape, e.g. tri -> trap); compiled: ``compile_fis(fis)``, the structure
    ``decode`` returns parameters for; spec, source: the genome spec and the FIS it was built on.
    """

    spec: GenomeSpec
    source: FisSpec = field(repr=False)
    fis: FisSpec = field(repr=False)
    compiled: CompiledFis = field(repr=False)
    space: GeneSpace
    slots: tuple[_Slot, ...] = field(repr=False)
    named: dict[str, int] = field(repr=False)
    free_groups: tuple[tuple[np.ndarray, str, float, float], ...] = field(repr=False)
    rule_cols: np.ndarray = field(repr=False)
    rule_cells: np.ndarray = field(repr=False)
    scale_cols: dict[str, int] = field(repr=False)
    _initial: np.ndarray | None = field(repr=False, default=None)
    initial_error: float | None = None

    @property
    def size(self) -> int:
        """Number of genes G."""
        return self.space.size

    # ------------------------------------------------------------------------------------ arrays

    def _as_2d(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None]
        if X.ndim != 2 or X.shape[1] != self.size:
            raise SpecError(f"genome: expected shape (P, {self.size}), got {np.shape(X)}")
        return X

    def _clip(self, X: np.ndarray) -> np.ndarray:
        sp = self.space
        return clip_genes(self._as_2d(X), sp.lower, sp.upper, sp.integer)

    def repair(self, X: np.ndarray) -> np.ndarray:
        """A repaired copy of X (P, G): genes inside their bounds (nan -> midpoint, integers rounded),
        the free points of each tri/trap MF sorted with a support > 0. ``decode(X) == decode(repair(X))``."""
        X = self._clip(X)
        for cols, kind, lo, hi in self.free_groups:
            X[:, cols] = repair_params(kind, X[:, cols], lo, hi)
        return X

    def _slot_raw(self, slot: _Slot, X: np.ndarray, env: dict[str, np.ndarray]) -> np.ndarray:
        """(P, n) parameters of one slot before repair."""
        P = X.shape[0]
        out = np.empty((P, slot.n))
        for k, src in enumerate(slot.sources):
            if isinstance(src, Expr):
                out[:, k] = np.broadcast_to(src(env), (P,))
            elif isinstance(src, int):
                out[:, k] = X[:, src]
            else:
                out[:, k] = src
        return out

    def _env(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {name: X[:, col] for name, col in self.named.items()}

    def decode(self, X: np.ndarray) -> FisParams:
        """X (P, G) -> FisParams for ``self.compiled``: in_params (P, Mi, 4), out_params (P, Mo, K),
        cons (P, R, n_out). Genes are clipped into bounds first; every templated MF is repaired."""
        X = self._clip(X)
        P = X.shape[0]
        params = self.compiled.params(P)
        env = self._env(X)
        for slot in self.slots:
            vals = repair_params(slot.kind, self._slot_raw(slot, X, env), slot.lo, slot.hi)
            target = params.in_params if slot.side == "in" else params.out_params
            target[:, slot.mf, slot.col0: slot.col0 + slot.n] = vals
        if self.rule_cols.size:
            params.cons[:, self.rule_cells[:, 0], self.rule_cells[:, 1]] = X[:, self.rule_cols].astype(np.int64)
        return params

    def scales(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Scaling factors ``{name: (P,)}`` (clipped into their bounds), in the order of ``spec.scales``."""
        X = self._clip(X)
        return {name: X[:, col].copy() for name, col in self.scale_cols.items()}

    def initial_genes(self) -> np.ndarray | None:
        """(1, G) genes of the source FIS when ``initial: true``, else None (see docs/genome.md)."""
        return None if self._initial is None else self._initial.copy()

    # ------------------------------------------------------------------------------------- specs

    def to_fis_spec(self, x: np.ndarray, name: str | None = None) -> FisSpec:
        """A new validated FisSpec with the decoded parameters and rules of one genome x (G,)."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            raise SpecError(f"to_fis_spec takes one genome of shape ({self.size},), got {x.shape}")
        params = self.decode(x[None])
        data = self.fis.model_dump(by_alias=True)
        if name is not None:
            data["name"] = name
        for slot in self.slots:
            if slot.side == "in":
                row = params.in_params[0, slot.mf]
            else:
                row = params.out_params[0, slot.mf]
            vals = row[slot.col0: slot.col0 + slot.n]
            term = data["inputs" if slot.side == "in" else "outputs"][slot.var]["terms"][slot.term]
            term["type"], term["params"] = slot.kind, [float(v) for v in vals]
        if self.rule_cols.size:
            cons = params.cons[0]
            if isinstance(self.fis.rules, RuleGrid):
                grid = {o.name: [int(c) if c >= 0 else "none" for c in cons[:, j]]
                        for j, o in enumerate(self.fis.outputs)}
                data["rules"] = {"grid": grid}
            else:
                for r, rule in enumerate(data["rules"]):
                    for j, o in enumerate(self.fis.outputs):
                        if cons[r, j] >= 0:
                            rule["then"][o.name] = self.fis.outputs[j].terms[int(cons[r, j])].name
        return validate(FisSpec, data)


# ----------------------------------------------------------------------------------------- build


class _Err:
    def __init__(self, lines: LineMap | None, prefix: tuple[Any, ...]):
        self.lines, self.prefix = lines, prefix

    def __call__(self, path: tuple[Any, ...], msg: str) -> SpecError:
        loc = self.prefix + path
        where = self.lines.where(loc) if self.lines is not None else "<genome>"
        return SpecError(f"{where}: {format_loc(loc)}: {msg}")


def _shape_for(tmpl_type: str | None, n: int, term_type: str, n_in: int) -> str | None:
    """The shape a template of n points gives a term of ``term_type`` (None: not determinable)."""
    def arity(shape: str) -> int:
        if shape == "discrete":  # x/y pairs: as many as the template gives
            return n if n >= 2 and n % 2 == 0 else -1
        return n_in + 1 if shape == "linear" else N_PARAMS[shape]

    if tmpl_type is not None:
        return tmpl_type if arity(tmpl_type) == n else None
    if arity(term_type) == n:
        return term_type
    return {3: "tri", 4: "trap"}.get(n)


def _check_side(fis: FisSpec, side: str, kind: str) -> str | None:
    sugeno_shape = kind in REG.SUGENO_SHAPES
    if side == "in" and sugeno_shape:
        return f"{kind} is a Sugeno consequent, not an input MF"
    if side == "out" and fis.type == "sugeno" and not sugeno_shape:
        return f"Sugeno outputs take constant or linear terms, got {kind}"
    if side == "out" and fis.type in ("mamdani", "tsukamoto") and sugeno_shape:
        return f"{kind} terms need a Sugeno FIS"
    return None


def _locate(fis: FisSpec) -> dict[str, tuple[str, int, VariableSpec]]:
    out: dict[str, tuple[str, int, VariableSpec]] = {}
    for i, v in enumerate(fis.inputs):
        out[v.name] = ("in", i, v)
    for i, v in enumerate(fis.outputs):
        out[v.name] = ("out", i, v)
    return out


def _mf_index(fis: FisSpec, side: str, var: int, term: int) -> int:
    variables = fis.inputs if side == "in" else fis.outputs
    return sum(len(v.terms) for v in variables[:var]) + term


class _Genes:
    """The genes in the order they are added: names, bounds, integer flags."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.lower: list[float] = []
        self.upper: list[float] = []
        self.integer: list[bool] = []

    def add(self, name: str, lo: float, hi: float, is_int: bool = False) -> int:
        """Append a gene; its column."""
        self.names.append(name)
        self.lower.append(float(lo))
        self.upper.append(float(hi))
        self.integer.append(is_int)
        return len(self.names) - 1

    def space(self, err: "_Err") -> GeneSpace:
        try:
            return GeneSpace(np.array(self.lower, float), np.array(self.upper, float), np.array(self.integer, bool),
                             tuple(self.names))
        except SpecError as exc:
            raise err((), str(exc)) from None


def _template_slots(g: GenomeSpec, fis: FisSpec, where: dict, K: int, err: "_Err") -> list[_Slot]:
    """The ``terms:`` templates (expressions of named genes), checked against the FIS; K: output parameter
    slots."""
    n_in = len(fis.inputs)
    slots: list[_Slot] = []
    for key, tmpl in g.terms.items():
        var_name, term_name = key.split(".")
        if var_name not in where:
            raise err(("terms", key), f"unknown variable {var_name!r}; variables are {list(where)}")
        side, vi, var = where[var_name]
        if term_name not in var.labels:
            raise err(("terms", key), f"{var_name} has no term {term_name!r}; its terms are {var.labels}")
        if var_name in g.free:
            raise err(("terms", key), f"{var_name} is listed in free: its terms cannot also be templated")
        ti = var.labels.index(term_name)
        old = var.terms[ti]
        kind = _shape_for(tmpl.type, len(tmpl.points), old.type, n_in)
        if kind is None:
            want = f"{tmpl.type} takes {N_PARAMS.get(tmpl.type, n_in + 1)}" if tmpl.type else \
                "give 3 (tri) or 4 (trap) points, or name the shape, e.g. {gauss: [...]};"
            raise err(("terms", key), f"{want} parameters, got {len(tmpl.points)}")
        bad = _check_side(fis, side, kind)
        if kind == "linear" and K != n_in + 1:
            bad = "a linear term of a hybrid FIS (outputs with 4 parameter slots) cannot be templated"
        if bad:
            raise err(("terms", key), bad)
        sources: list[Any] = []
        for i, p in enumerate(tmpl.points):
            if isinstance(p, str):
                e = compile_expr(p, g.genes)  # validated by GenomeSpec; cannot fail here
                sources.append(float(e({})) if e.is_constant else e)
            else:
                sources.append(float(p))
        lo, hi = var.range
        col0 = K - 1 if kind == "constant" else 0
        slots.append(_Slot(side, vi, ti, _mf_index(fis, side, vi, ti), kind, col0, lo, hi, tuple(sources), key))
    return slots


def _free_slots(g: GenomeSpec, fis: FisSpec, where: dict, K: int, genes: _Genes,
                err: "_Err") -> tuple[list[_Slot], list[tuple[np.ndarray, str, float, float]]]:
    """The free encoding: every parameter of these variables' MFs is a gene; (slots, repair groups)."""
    slots: list[_Slot] = []
    free_groups: list[tuple[np.ndarray, str, float, float]] = []
    for fi, var_name in enumerate(g.free):
        if var_name not in where:
            raise err(("free", fi), f"unknown variable {var_name!r}; variables are {list(where)}")
        side, vi, var = where[var_name]
        lo, hi = var.range
        for ti, t in enumerate(var.terms):
            if t.type not in FREE_SHAPES:
                raise err(("free", fi), f"free encoding supports {', '.join(FREE_SHAPES)} terms; "
                          f"{var_name}.{t.name} is {t.type}: write a terms: template for it")
            bounds = REG.BY_NAME[t.type].free_bounds(lo, hi)
            cols = [genes.add(f"{var_name}.{t.name}[{k}]", b0, b1) for k, (b0, b1) in enumerate(bounds)]
            mf = _mf_index(fis, side, vi, ti)
            col0 = K - 1 if t.type == "constant" else 0
            slots.append(_Slot(side, vi, ti, mf, t.type, col0, lo, hi, tuple(cols), f"{var_name}.{t.name}"))
            free_groups.append((np.array(cols, dtype=np.int64), t.type, lo, hi))
    return slots, free_groups


def _rule_genes(g: GenomeSpec, fis: FisSpec, base: CompiledFis, genes: _Genes,
                err: "_Err") -> tuple[list[int], list[tuple[int, int]]]:
    """Rule consequents as integer genes: (gene columns, (rule, output) cells)."""
    rule_cols: list[int] = []
    rule_cells: list[tuple[int, int]] = []
    if g.rules:
        outputs = [o.name for o in fis.outputs]
        chosen = outputs if g.rules is True else list(g.rules)
        for i, o in enumerate(chosen):
            if o not in outputs:
                raise err(("rules", i), f"unknown output {o!r}; outputs are {outputs}")
        grid = isinstance(fis.rules, RuleGrid)
        for r in range(base.n_rules):
            for j, o in enumerate(fis.outputs):
                if o.name not in chosen or (not grid and base.cons[r, j] < 0):
                    continue
                rule_cols.append(genes.add(f"rule[{r}].{o.name}", 0, len(o.terms) - 1, True))
                rule_cells.append((r, j))
    return rule_cols, rule_cells


def build_genome(genome_spec: GenomeSpec, fis_spec: FisSpec, *, lines: LineMap | None = None,
                 prefix: tuple[Any, ...] = ("genome",)) -> Genome:
    """Check ``genome_spec`` against ``fis_spec`` and compile it. Errors name ``genome.<field>`` (and the
    YAML line when ``lines`` is given). Genes: the named ones, the free encoding's, the rules', the scales'."""
    err = _Err(lines, prefix)
    g = genome_spec
    fis = fis_spec
    where = _locate(fis)
    K = compile_fis(fis).out_params.shape[1]  # output parameter slots (n_in + 1 for Sugeno, else 4 or more)
    genes = _Genes()
    named = {name: genes.add(name, lo, hi) for name, (lo, hi) in g.genes.items()}
    slots = _template_slots(g, fis, where, K, err)
    free, free_groups = _free_slots(g, fis, where, K, genes, err)
    slots += free
    base = compile_fis(fis)
    rule_cols, rule_cells = _rule_genes(g, fis, base, genes, err)
    scale_cols = {name: genes.add(name, lo, hi) for name, (lo, hi) in g.scales.items()}
    space = genes.space(err)

    proto = Genome(
        spec=g, source=fis, fis=fis, compiled=base, space=space, slots=tuple(slots), named=named,
        free_groups=tuple(free_groups), rule_cols=np.array(rule_cols, dtype=np.int64),
        rule_cells=np.array(rule_cells, dtype=np.int64).reshape(-1, 2), scale_cols=scale_cols,
    )
    # The structure: the source FIS with the template's shapes. Its parameters are those of a reference
    # genome (the initial genes when derivable, else the middle of the gene box).
    from gfstool.genome.initial import derive_initial  # local: initial imports this module's types

    _check_finite_at_centre(proto, err)
    x0, fit_error = derive_initial(proto)
    structure = _structure(proto, x0)
    compiled = compile_fis(structure)
    return Genome(
        spec=g, source=fis, fis=structure, compiled=compiled, space=space, slots=tuple(slots), named=named,
        free_groups=tuple(free_groups), rule_cols=proto.rule_cols, rule_cells=proto.rule_cells,
        scale_cols=scale_cols, _initial=x0[None] if g.initial else None,
        initial_error=fit_error if g.initial else None,
    )


def _check_finite_at_centre(proto: Genome, err: "_Err") -> None:
    """Every templated point is a finite number at the centre of the gene box (where the initial fit starts
    and a population is drawn around), or an error at the term (e.g. ``1/0`` or ``log(iTrap1 - 1)``)."""
    x = 0.5 * (proto.space.lower + proto.space.upper)[None]
    env = proto._env(x)
    for slot in proto.slots:
        with np.errstate(all="ignore"):
            vals = np.asarray(proto._slot_raw(slot, x, env), dtype=float)[0]
        bad = [k for k, v in enumerate(vals) if not np.isfinite(v)]
        if bad:
            var = (proto.source.inputs if slot.side == "in" else proto.source.outputs)[slot.var]
            key = f"{var.name}.{var.labels[slot.term]}"
            raise err(("terms", key, bad[0]), f"gives {vals[bad[0]]} at the centre of the gene box (a division by "
                                              "zero or a function outside its domain?): every point must be finite")


def _structure(proto: Genome, x: np.ndarray) -> FisSpec:
    """The source FIS with each templated term's shape and the parameters decoded from x (G,)."""
    X = proto.repair(x[None])
    env = proto._env(X)
    data = proto.source.model_dump(by_alias=True)
    for slot in proto.slots:
        vals = repair_params(slot.kind, proto._slot_raw(slot, X, env), slot.lo, slot.hi)[0]
        term = data["inputs" if slot.side == "in" else "outputs"][slot.var]["terms"][slot.term]
        term["type"], term["params"] = slot.kind, [float(v) for v in vals]
    return validate(FisSpec, data)


__all__ = ["FREE_SHAPES", "Genome", "build_genome"]
