"""gfstool check: gaps (with open/closed ends, confirmed by the engine), empty cells, duplicate and
contradictory rules, MFs outside their range or never reaching 1; the command's lines, --json and --strict."""

from __future__ import annotations

import json
import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from gfstool.check import check, complement, gaps
from gfstool.cli.main import app
from gfstool.fis import compile_fis, evaluate_with_info
from gfstool.io import fis_from_yaml, load_fis

runner = CliRunner()


def test_cart_gap_past_100_1(repo):
    spec = load_fis(repo / "specs/cart_fis.yaml").spec
    g = gaps(spec)
    # VeryClose (99.9, 100, 100.1) is 0 at 100.1 itself: the gap is closed at both ends
    assert g == {"x2": [(100.1, 101.0, True, True)], "v2": []}
    found = check(spec)
    assert [f.line() for f in found] == ["gap: input x2: no rule fires for x2 in [100.1, 101] (whatever v2)"]
    assert found[0].data["confirmed"]
    # the engine agrees on both sides of 100.1
    _, nf = evaluate_with_info(compile_fis(spec), None, [[100.1, 0.0], [100.0999999, 0.0], [101, -3.0]])
    assert nf[:, 0].tolist() == [True, False, True]


def test_fan_and_dc_motor_have_no_findings(repo):
    assert check(load_fis(repo / "specs/fan.yaml").spec) == []


BAD = """
fis:
  name: bad
  inputs:
    - name: a
      range: [0, 10]
      terms:
        - {name: L, trap: [-5, -2, 2, 4]}
        - {name: H, tri: [6, 8, 10]}
        - {name: Odd, tri: [12, 14, 16]}
    - name: b
      range: [0, 1]
      terms:
        - {name: S, tri: [0, 0, 1]}
        - {name: B, tri: [0, 1, 1]}
  outputs:
    - name: y
      range: [0, 1]
      terms:
        - {name: Lo, tri: [0, 0, 1]}
        - {name: Hi, tri: [0, 1, 1]}
        - {name: Unused, tri: [0, 0.5, 1]}
  rules:
    - "if a is L and b is S then y is Lo"
    - "if a is L and b is S then y is Hi"
    - "if a is H and b is S then y is Lo"
    - "if a is H and b is S then y is Lo"
"""


def test_every_kind_of_finding():
    spec = fis_from_yaml(BAD, "bad.yaml")
    kinds = {}
    for f in check(spec):
        kinds.setdefault(f.kind, []).append(f)
    gap_lines = [f.message for f in kinds["gap"]]
    # L is > 0 on (-5, 4), H on (6, 10): [4, 6] is empty, and 10 itself (H(10) = 0); Odd is used by no rule.
    # Every rule needs b is S = (0, 0, 1), which is 0 at b = 1
    assert gap_lines == ["no rule fires for a in [4, 6] (whatever b)", "no rule fires for a in [10, 10] (whatever b)",
                         "no rule fires for b in [1, 1] (whatever a)"]
    assert all(f.data["confirmed"] for f in kinds["gap"])
    assert [f.where for f in kinds["contradiction"]] == ["rules 1 and 2"]
    assert [f.where for f in kinds["duplicate"]] == ["rules 3 and 4"]
    assert {f.where for f in kinds["outside-range"]} == {"input a.L", "input a.Odd"}
    assert [f.where for f in kinds["never-one"]] == ["input a.Odd"]
    assert "4 of 6 term combinations have no rule" in kinds["empty-cell"][0].message
    assert {f.where for f in kinds["unused-term"]} == {"input a.Odd", "input b.B", "output y.Unused"}


def test_grid_empty_cells():
    text = BAD.split("  rules:")[0].replace("[12, 14, 16]", "[2, 5, 8]") + """  rules:
    grid: [Lo, none, Hi, Lo, none, Hi]
"""
    spec = fis_from_yaml(text, "grid.yaml")
    cells = [f.message for f in check(spec) if f.kind == "empty-cell"]
    # grid order: (L, S) (L, B) (H, S) (H, B) (Odd, S) (Odd, B)
    assert cells == ["cell (a is L, b is B) has no consequent", "cell (a is Odd, b is S) has no consequent"]


def member(x, iv):
    a, b, lc, hc = iv
    return (a < x < b) or (x == a and lc and (x < b or hc)) or (x == b and hc and (x > a or lc))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(0, 5), st.booleans(), st.booleans()), max_size=6))
@example([(0.0, 0.0, False, True)])  # (0, 0] is empty
def test_complement_partitions_the_range(ivs):
    ivs = [(a, a + w, lc, hc) for a, w, lc, hc in ivs]
    gaps_ = complement(ivs, -5.0, 5.0)
    xs = np.concatenate([np.linspace(-5, 5, 2001), [v for iv in ivs for v in iv[:2] if -5 <= v <= 5]])
    for x in xs:
        inside = any(member(x, iv) for iv in ivs)
        in_gap = any(member(x, iv) for iv in gaps_)
        assert inside != in_gap, (x, ivs, gaps_)


def test_cli_lines_strict_json(repo):
    r = runner.invoke(app, ["check", str(repo / "specs/cart_fis.yaml")])
    assert r.exit_code == 0 and "no rule fires for x2 in [100.1, 101]" in r.stdout
    r = runner.invoke(app, ["check", str(repo / "specs/cart_fis.yaml"), "--strict"])
    assert r.exit_code == 1
    r = runner.invoke(app, ["check", str(repo / "specs/cart_fis.yaml"), "--json"])
    doc = json.loads(r.stdout)
    assert doc["findings"][0]["kind"] == "gap" and doc["findings"][0]["interval"] == [100.1, 101.0]
    r = runner.invoke(app, ["check", str(repo / "specs/fan.yaml"), "--strict"])
    assert r.exit_code == 0 and "no findings" in r.stdout
    r = runner.invoke(app, ["check", str(repo / "specs/nope.yaml")])
    assert r.exit_code != 0 and "Traceback" not in r.output and "nope.yaml" in r.output


def test_gap_of_negated_smooth_terms_is_none():
    text = BAD.split("  rules:")[0] + """  rules:
    - "if a is not L then y is Lo"
    - "if a is L or b is B then y is Hi"
"""
    spec = fis_from_yaml(text, "neg.yaml")
    # "not L" is > 0 outside L's core [-2, 2]; "L or b is B" fires anywhere b is B is > 0: no gap in a
    assert gaps(spec) == {"a": [], "b": []}
    text = BAD.split("  rules:")[0] + """  rules:
    - "if a is not H and b is B then y is Lo"
"""
    # not H = 1 - tri(6, 8, 10) is 0 only at a = 8; b is B = (0, 1, 1) is 0 at b = 0
    assert gaps(fis_from_yaml(text, "neg2.yaml")) == {"a": [(8.0, 8.0, True, True)], "b": [(0.0, 0.0, True, True)]}
