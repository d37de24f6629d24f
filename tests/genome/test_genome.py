"""Genome templates: the thesis's 7-gene cart reduction, free points, rule genes, scales, repair, validity."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gfstool.errors import SpecError
from gfstool.fis import compile_fis, evaluate
from gfstool.genome import Genome, build_genome, repair_points
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.yamlload import load_yaml, loads_yaml

from conftest import REPO

HAND = np.array([0.15, 49.95, 0.1, 0.2792, 0.2792, 0.05, 1.0])  # oTrap's lower bound: the hand FIS has 0
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@cache
def cart_fis() -> FisSpec:
    data, lines = load_yaml(REPO / "specs" / "cart_fis.yaml")
    return validate(FisSpec, data["fis"], lines, ("fis",))


@cache
def cart_genome() -> Genome:  # immutable: decode never writes into it (tested)
    data, lines = load_yaml(REPO / "specs" / "cart_genome.yaml")
    return build_genome(validate(GenomeSpec, data["genome"], lines, ("genome",)), cart_fis(), lines=lines)


def genome_from(text: str, fis: FisSpec | None = None) -> Genome:
    data, lines = loads_yaml(text, "g.yaml")
    return build_genome(validate(GenomeSpec, data["genome"], lines, ("genome",)), fis or cart_fis(), lines=lines)


FREE_TEXT = """
genome:
  free: [x2, F]
  rules: true
  scales: {e: [0.1, 10], u: [0.5, 2]}
  initial: true
"""
MIXED_TEXT = """
genome:
  genes: {c: [-10, 110], w: [-5, 5]}
  terms:
    x2.Far: [0, 0, c - w, 49.8]           # unsorted for c - w > 49.8, outside the universe for c < w
    x2.VeryClose: {tri: [c + w, 100, c * 2]}
    v2.Zero: [0 - w, 0, 0 + w]            # zero width at w = 0, reversed for w < 0
  free: [F]
  rules: [F]
"""


def assert_valid(genome: Genome, X: np.ndarray) -> None:
    """Every individual of decode(X) is a valid FIS of genome.compiled."""
    p = genome.decode(X)
    c = genome.compiled
    P = X.shape[0]
    assert p.in_params.shape == (P,) + c.in_params.shape
    assert p.out_params.shape == (P,) + c.out_params.shape
    assert p.cons.shape == (P,) + c.cons.shape
    for side, types, var, rng, params in (("in", c.in_type, c.in_var, c.in_range, p.in_params),
                                         ("out", c.out_type, c.out_var, c.out_range, p.out_params)):
        for m, t in enumerate(types):
            n = {0: 3, 1: 4}.get(int(t))
            if n is None:
                continue
            pts = params[:, m, :n]
            lo, hi = rng[var[m]]
            assert np.all(np.isfinite(pts)), (side, m)
            assert np.all(np.diff(pts, axis=1) >= 0), (side, m, pts)
            assert np.all(pts >= lo) and np.all(pts <= hi), (side, m)
            assert np.all(pts[:, -1] - pts[:, 0] > 0), (side, m)
    k = c.out_sizes
    assert np.all(p.cons < k[None, None, :]) and np.all((p.cons >= 0) | (c.cons[None] < 0))


# ------------------------------------------------------------------------------- the cart reduction


def test_cart_space_is_the_thesis_individual():
    g = cart_genome()
    assert g.space.names == ("iTrap1", "center", "iTriBase1", "iTrap2", "iTriBase2", "oTrap", "oTriBase")
    np.testing.assert_array_equal(g.space.lower, [0.05, 45, 0.05, 0.05, 0.05, 0.05, 0.05])
    np.testing.assert_array_equal(g.space.upper, [1, 55, 1, 2, 2, 0.95, 1])
    assert not g.space.integer.any()
    assert [t.type for t in g.fis.outputs[0].terms] == ["trap", "tri", "trap"]  # the reduction's shapes


def test_cart_hand_tuned_genes_decode_to_the_hand_tuned_fis():
    g = cart_genome()
    hand = compile_fis(cart_fis())
    p = g.decode(HAND[None])
    # positions and velocities: exactly the hand-tuned FIS (up to the rounding of 49.95 +- 0.15)
    np.testing.assert_allclose(p.in_params[0], hand.in_params, rtol=0, atol=1e-12)
    # force Zero is the erratum's symmetric [-oTriBase, 0, oTriBase] = [-1, 0, 1]
    np.testing.assert_array_equal(p.out_params[0, 1, :3], [-1, 0, 1])
    # force Negative/Positive are trapezoids; the hand-tuned triangles are oTrap = 0, below its range
    np.testing.assert_allclose(p.out_params[0, 0], [-2, -1.05, -0.95, 0])
    np.testing.assert_allclose(p.out_params[0, 2], [0, 0.95, 1.05, 2])
    np.testing.assert_array_equal(p.cons[0], hand.cons)


def test_cart_initial_genes_are_derived_from_the_hand_tuned_fis():
    g = cart_genome()
    x0 = g.initial_genes()
    assert x0.shape == (1, 7)
    np.testing.assert_allclose(x0[0], HAND, atol=1e-9)
    assert g.initial_error == pytest.approx(0.05 / 4)  # oTrap at 0.05 instead of 0, over the force universe 4


@SETTINGS
@given(st.data())
def test_cart_decode_follows_the_printed_formulas(data):
    g = cart_genome()
    X = data.draw(hnp.arrays(float, (5, 7), elements=st.floats(0, 1))) * (g.space.upper - g.space.lower) + g.space.lower
    X = np.clip(X, g.space.lower, g.space.upper)
    i1, c, tb1, i2, tb2, ot, otb = X.T
    p = g.decode(X)
    z, o = np.zeros(5), np.ones(5)
    np.testing.assert_allclose(p.in_params[:, 0], np.stack([z, z, c - i1, c + i1], 1))
    np.testing.assert_allclose(p.in_params[:, 1], np.stack([c - i1, c + i1, 99.9 * o, 100 * o], 1))
    # VeryClose's right foot 100 + iTriBase1 stays inside the universe [0, 101] (clipped only beyond it)
    np.testing.assert_allclose(p.in_params[:, 2, :3], np.stack([100 - tb1, 100 * o, np.minimum(100 + tb1, 101)], 1))
    np.testing.assert_allclose(p.in_params[:, 3], np.stack([-6 * o, -6 * o, -i2, z], 1))
    np.testing.assert_allclose(p.in_params[:, 4, :3], np.stack([-tb2, z, tb2], 1))
    np.testing.assert_allclose(p.in_params[:, 5], np.stack([z, i2, 6 * o, 6 * o], 1))
    np.testing.assert_allclose(p.out_params[:, 0], np.stack([-2 * o, -1 - ot, -1 + ot, z], 1))
    np.testing.assert_allclose(p.out_params[:, 1, :3], np.stack([-otb, z, otb], 1))
    np.testing.assert_allclose(p.out_params[:, 2], np.stack([z, 1 - ot, 1 + ot, 2 * o], 1))


def test_cart_decoded_population_evaluates():
    g = cart_genome()
    X = g.space.sample(np.random.default_rng(1), 8)
    x = np.stack(np.meshgrid(np.linspace(0, 100.1, 7), np.linspace(-6, 6, 5)), -1).reshape(1, -1, 2)
    y = evaluate(g.compiled, g.decode(X), np.repeat(x, 8, axis=0))
    assert y.shape == (8, 35, 1) and np.all(np.isfinite(y)) and np.all(np.abs(y) <= 2)
    # individual 3 alone gives the same as in the population: no coupling between individuals
    y3 = evaluate(g.compiled, g.decode(X[3:4]), x)
    np.testing.assert_allclose(y3[0], y[3])


# ---------------------------------------------------------------------------------------- validity

GENOMES = {"cart": cart_genome, "free": lambda: genome_from(FREE_TEXT), "mixed": lambda: genome_from(MIXED_TEXT)}


@pytest.fixture(scope="module", params=sorted(GENOMES))
def genome(request) -> Genome:
    return GENOMES[request.param]()


@SETTINGS
@given(u=st.data())
def test_any_in_bounds_genome_decodes_to_a_valid_fis(genome, u):
    G = genome.size
    U = u.draw(hnp.arrays(float, (6, G), elements=st.floats(0, 1)))
    X = genome.space.lower + U * (genome.space.upper - genome.space.lower)
    X = genome.space.clip(X)  # integer genes on their values
    assert_valid(genome, X)


@SETTINGS
@given(u=st.data())
def test_anything_an_operator_can_produce_decodes_to_a_valid_fis(genome, u):
    """Out of bounds (a BLX-alpha child), non-integral rule genes, infinities, NaN: still a valid FIS."""
    G = genome.size
    el = st.one_of(st.floats(-3, 4), st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300]))
    U = u.draw(hnp.arrays(float, (6, G), elements=el))
    X = genome.space.lower + U * (genome.space.upper - genome.space.lower)
    assert_valid(genome, X)
    R = genome.repair(X)
    assert np.all(R >= genome.space.lower) and np.all(R <= genome.space.upper)
    np.testing.assert_array_equal(R[:, genome.space.integer], np.round(R[:, genome.space.integer]))
    for a, b in zip(genome.decode(X), genome.decode(R)):
        np.testing.assert_array_equal(a, b)


@SETTINGS
@given(u=st.data())
def test_repair_is_pure_idempotent_and_sorts_free_points(u):
    g = genome_from(FREE_TEXT)
    U = u.draw(hnp.arrays(float, (4, g.size), elements=st.floats(-1, 2)))
    X = g.space.lower + U * (g.space.upper - g.space.lower)
    before = X.copy()
    R = g.repair(X)
    np.testing.assert_array_equal(X, before)
    np.testing.assert_array_equal(g.repair(R), R)
    for cols, kind, lo, hi in g.free_groups:
        if kind in ("tri", "trap"):
            assert np.all(np.diff(R[:, cols], axis=1) >= 0)
            assert np.all(R[:, cols[-1]] - R[:, cols[0]] > 0)


def test_decode_is_vectorized_over_the_population(genome):
    X = genome.space.sample(np.random.default_rng(7), 5)
    whole = genome.decode(X)
    for i in range(5):
        one = genome.decode(X[i])
        for a, b in zip(whole, one):
            np.testing.assert_array_equal(a[i], b[0])


def test_decode_does_not_touch_its_input_or_the_compiled_fis():
    g = genome_from(MIXED_TEXT)
    X = g.space.sample(np.random.default_rng(3), 4)
    X0 = X.copy()
    base = g.compiled.in_params.copy()
    g.decode(X)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(g.compiled.in_params, base)


def test_repair_points_cases():
    p = np.array([[5.0, 1.0, 3.0], [2.0, 2.0, 2.0], [20.0, 30.0, 40.0], [np.nan, -np.inf, np.inf], [10.0, 10.0, 10.0]])
    r = repair_points(p, 0.0, 10.0)
    np.testing.assert_array_equal(r[0], [1, 3, 5])
    assert r[1, 0] < 2 < r[1, 2] and r[1, 1] == 2  # widened about its middle
    assert r[2, -1] == 10 and r[2, 0] < 10  # moved inside at the edge, width kept
    np.testing.assert_array_equal(r[3], [0, 5, 10])
    assert r[4, -1] == 10 and r[4, -1] - r[4, 0] > 0


# ------------------------------------------------------------------------------------ to_fis_spec


@pytest.mark.parametrize("name", sorted(GENOMES))
def test_to_fis_spec_round_trips_through_compile(name):
    g = GENOMES[name]()
    X = g.space.sample(np.random.default_rng(11), 4)
    X[0, :] = g.space.lower
    X[1, :] = g.space.upper
    for x in X:
        spec = g.to_fis_spec(x)
        assert isinstance(spec, FisSpec)
        c = compile_fis(spec)
        p = g.decode(x)
        np.testing.assert_array_equal(c.in_params, p.in_params[0])
        np.testing.assert_array_equal(c.out_params, p.out_params[0])
        np.testing.assert_array_equal(c.cons, p.cons[0])
        np.testing.assert_array_equal(c.in_type, g.compiled.in_type)
        np.testing.assert_array_equal(c.out_type, g.compiled.out_type)
    assert g.to_fis_spec(X[2], name="best").name == "best"


def test_to_fis_spec_with_explicit_rules_changes_consequents():
    fis = cart_fis().model_dump(by_alias=True)
    fis["rules"] = ["if x2 is Far then F is Positive", "if x2 is Close and v2 is not Zero then F is Zero with 0.5"]
    spec = validate(FisSpec, fis)
    g = genome_from("genome: {rules: true}", spec)
    assert g.space.names == ("rule[0].F", "rule[1].F")
    out = g.to_fis_spec(np.array([0.0, 2.0]))
    assert out.rules[0].then == {"F": "Negative"} and out.rules[1].then == {"F": "Positive"}
    assert out.rules[1].weight == 0.5 and out.rules[1].if_ == {"x2": "Close", "v2": "not Zero"}


# -------------------------------------------------------------------------- free, rules, scales


def test_free_rules_scales_layout_and_initial():
    fis = cart_fis()
    g = genome_from(FREE_TEXT, fis)
    names = g.space.names
    assert names[:4] == ("x2.Far[0]", "x2.Far[1]", "x2.Far[2]", "x2.Far[3]")
    n_points = 4 + 4 + 3 + 3 * 3
    assert sum(1 for n in names if "[" in n and not n.startswith("rule")) == n_points
    rules = [i for i, n in enumerate(names) if n.startswith("rule[")]
    assert len(rules) == 9 and names[rules[0]] == "rule[0].F"
    assert np.all(g.space.integer[rules]) and np.all(g.space.upper[rules] == 2) and np.all(g.space.lower[rules] == 0)
    assert names[-2:] == ("e", "u")
    x2 = [i for i, n in enumerate(names) if n.startswith("x2.")]
    np.testing.assert_array_equal(g.space.lower[x2], 0)
    np.testing.assert_array_equal(g.space.upper[x2], 101)
    # initial genes: the spec's own points, rule base and unit scales
    x0 = g.initial_genes()[0]
    assert g.initial_error == 0
    p = g.decode(x0)
    hand = compile_fis(fis)
    np.testing.assert_array_equal(p.in_params[0, :3], hand.in_params[:3])
    np.testing.assert_array_equal(p.in_params[0, 3:], hand.in_params[3:])  # v2 untouched
    np.testing.assert_array_equal(p.out_params[0], hand.out_params)
    np.testing.assert_array_equal(p.cons[0], hand.cons)
    assert g.scales(x0[None]) == {"e": np.array([1.0]), "u": np.array([1.0])}


def test_rule_genes_decode_to_consequents_and_scales_are_separate():
    g = genome_from(FREE_TEXT)
    X = g.space.sample(np.random.default_rng(5), 3)
    rules = np.array([n.startswith("rule[") for n in g.space.names])
    X[:, rules] = [[0, 1, 2, 2, 1, 0, 0, 0, 0], [2] * 9, [1] * 9]
    X[:, -2:] = [[0.1, 2], [10, 0.5], [20, -1]]
    p = g.decode(X)
    np.testing.assert_array_equal(p.cons[:, :, 0], X[:, rules].astype(int))
    s = g.scales(X)
    np.testing.assert_array_equal(s["e"], [0.1, 10, 10])  # clipped into bounds
    np.testing.assert_array_equal(s["u"], [2, 0.5, 0.5])
    assert g.to_fis_spec(X[1]).rules.grid == {"F": [2] * 9}


def test_initial_is_none_unless_asked():
    assert genome_from("genome: {free: [v2]}").initial_genes() is None


def test_gauss_and_sugeno_templates():
    fis = validate(FisSpec, {
        "name": "s", "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": "e", "range": [-1, 1], "terms": [{"name": "N", "gauss": [0.3, -1]}, {"name": "P", "gauss": [0.3, 1]}]}],
        "outputs": [{"name": "u", "range": [-5, 5], "terms": [{"name": "A", "constant": [-1]}, {"name": "B", "linear": [2, 0]}]}],
        "rules": {"grid": [0, 1]},
    })
    g = genome_from("""
genome:
  genes: {s: [0, 1], k: [-3, 3]}
  terms:
    e.N: [s, -1]
    e.P: {gauss: [s, 1]}
    u.B: [k, k / 2]
  free: [u]
""".replace("free: [u]", "scales: {gain: [1, 2]}"), fis)
    X = np.array([[0.0, 3.0, 1.5], [0.5, -1.0, 1.0]])
    p = g.decode(X)
    assert np.all(p.in_params[:, :, 0] > 0)  # sigma repaired away from 0
    np.testing.assert_array_equal(p.in_params[1, :, :2], [[0.5, -1], [0.5, 1]])
    np.testing.assert_array_equal(p.out_params[:, 1, :2], [[3, 1.5], [-1, -0.5]])
    np.testing.assert_array_equal(p.out_params[:, 0, -1], [-1, -1])
    compile_fis(g.to_fis_spec(X[0]))
    free = genome_from("genome: {free: [e, u]}", validate(FisSpec, {**fis.model_dump(by_alias=True),
        "outputs": [{"name": "u", "range": [-5, 5], "terms": [{"name": "A", "constant": [-1]}, {"name": "B", "constant": [4]}]}]}))
    assert free.space.names == ("e.N[0]", "e.N[1]", "e.P[0]", "e.P[1]", "u.A[0]", "u.B[0]")
    assert free.space.lower[0] > 0
    x = free.space.sample(np.random.default_rng(0), 3)
    np.testing.assert_array_equal(free.decode(x).out_params[:, :, -1], x[:, 4:])


# ------------------------------------------------------------------------------------------ errors


@pytest.mark.parametrize("text, match", [
    ("genome: {genes: {a: [0, 1]}, terms: {x2.Far: [0, 0, a + b, 50]}}", r"g.yaml:1: genome.terms.x2.Far\[2\]: .*unknown name 'b'"),
    ("genome: {genes: {a: [0, 1]}, terms: {x2.Far: [0, 0, 'a +', 50]}}", r"genome.terms.x2.Far\[2\]: .*column 4: syntax error"),
    ("genome: {genes: {a: [0, 1]}, terms: {x2.Far: [0, 0, '__import__(\"os\")', a]}}", r"calling '__import__' is not allowed"),
    ("genome:\n  genes: {a: [0, 1], b: [0, 1]}\n  terms: {x2.Far: [0, 0, a, 50]}", r"g.yaml:2: genome.genes.b: gene 'b' is not used"),
    ("genome: {genes: {a: [1, 0]}}", r"genome.genes.a: a: lower bound 1.0 exceeds upper bound 0.0"),
    ("genome: {genes: {2a: [0, 1]}}", r"genome.genes.2a: gene name '2a' must be an identifier"),
    ("genome: {genes: {a: [0, 1]}, scales: {a: [0, 1]}, terms: {x2.Far: [0, 0, a, 50]}}", r"genome.scales.a: 'a' is both"),
    ("genome: {terms: {Far: [0, 0, 1, 2]}}", r"genome.terms.Far: a term is addressed as variable.term"),
    ("genome: {terms: {x2.Far: [0, 0, true, 2]}}", r"genome.terms.x2.Far\[2\]: a point is a number"),
    ("genome: {terms: {x2.Far: {bell: [1, 2]}}}", r"a term template is a list of points or one shape"),
    ("genome: {free: [v2, v2]}", r"genome.free\[1\]: variable 'v2' listed twice"),
    ("genome: {bogus: 1}", r"genome.bogus: unknown key 'bogus'"),
])
def test_spec_errors_name_the_field(text, match):
    with pytest.raises(SpecError, match=match):
        genome_from(text)


@pytest.mark.parametrize("text, match", [
    ("genome:\n  terms:\n    x3.Far: [0, 0, 1, 2]", r"g.yaml:3: genome.terms.x3.Far: unknown variable 'x3'"),
    ("genome:\n  terms:\n    x2.Near: [0, 0, 1, 2]", r"g.yaml:3: genome.terms.x2.Near: x2 has no term 'Near'"),
    ("genome: {terms: {x2.Far: [0, 1]}}", r"genome.terms.x2.Far: give 3 \(tri\) or 4 \(trap\) points"),
    ("genome: {terms: {x2.Far: {gauss: [0, 1, 2]}}}", r"genome.terms.x2.Far: gauss takes 2 parameters, got 3"),
    ("genome: {terms: {F.Zero: {constant: [1]}}}", r"genome.terms.F.Zero: constant terms need a Sugeno FIS"),
    ("genome: {terms: {x2.Far: [0, 0, 1, 2]}, free: [x2]}", r"genome.terms.x2.Far: x2 is listed in free"),
    ("genome:\n  free: [x9]", r"g.yaml:2: genome.free\[0\]: unknown variable 'x9'"),
    ("genome: {rules: [G]}", r"genome.rules\[0\]: unknown output 'G'"),
])
def test_build_errors_name_the_field(text, match):
    with pytest.raises(SpecError, match=match):
        genome_from(text)


def test_free_rejects_shapes_it_cannot_bound():
    fis = cart_fis().model_dump(by_alias=True)
    fis["inputs"][1]["terms"][0] = {"name": "Negative", "sigmoid": [-5, -0.1]}
    with pytest.raises(SpecError, match=r"genome.free\[0\]: free encoding supports .*v2.Negative is sigmoid"):
        genome_from("genome: {free: [v2]}", validate(FisSpec, fis))


def test_decode_rejects_wrong_shapes():
    g = cart_genome()
    with pytest.raises(SpecError, match=r"expected shape \(P, 7\)"):
        g.decode(np.zeros((3, 6)))
    with pytest.raises(SpecError, match="one genome"):
        g.to_fis_spec(np.zeros((2, 7)))


def test_cart_reduction_with_otrap_zero_evaluates_like_the_hand_tuned_fis():
    """Widen oTrap's range to include 0: the reduction then is the hand-tuned FIS (trap b == c is the tri)."""
    data, lines = load_yaml(REPO / "specs" / "cart_genome.yaml")
    data["genome"]["genes"]["oTrap"] = [0, 0.95]
    g = build_genome(validate(GenomeSpec, data["genome"]), cart_fis())
    x0 = g.initial_genes()
    np.testing.assert_allclose(x0[0], [0.15, 49.95, 0.1, 0.2792, 0.2792, 0.0, 1.0], atol=1e-9)
    assert g.initial_error < 1e-12
    pts = np.stack(np.meshgrid(np.linspace(0, 100.1, 41), np.linspace(-1, 1, 41)), -1).reshape(1, -1, 2)
    pts = np.concatenate([pts, [[[99.95, 0.1], [50.0, -0.1], [49.9, 0.2], [100.05, -0.05]]]], axis=1)
    hand = compile_fis(cart_fis())
    want = evaluate(hand, hand.params(1), pts)
    got = evaluate(g.compiled, g.decode(x0), pts)
    np.testing.assert_allclose(got, want, atol=1e-9)
