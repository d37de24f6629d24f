"""Every reader under hypothesis (CI budget; the long campaign is scripts/fuzz_campaign.py): an input loads into
a valid, evaluable spec or fails with a GfsError naming its place; never another exception, a case past the
CPU-time limit or an allocation past the address-space cap. ``REGRESSIONS`` holds each fault fuzzing found."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzzlib

CASES_PER_READER = 200  # 9 readers: 1800 cases, about a minute on this machine


@pytest.fixture(scope="module", autouse=True)
def _warm():
    fuzzlib.warm_up()


@pytest.fixture(scope="module")
def wd():
    with fuzzlib.workdir() as d:
        yield d


def check(reader: fuzzlib.Reader, data: bytes, wd: str) -> fuzzlib.Outcome:
    with fuzzlib.memory_cap():
        outcome = fuzzlib.run_case(reader, data, wd)
    assert outcome.kind != "bug", f"{reader.name}: {outcome.detail}\ninput: {data[:2000]!r}"
    return outcome


@pytest.mark.parametrize("name", list(fuzzlib.READERS))
@settings(max_examples=CASES_PER_READER, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_reader_loads_or_names_the_place(name, data, wd):
    reader = fuzzlib.READERS[name]
    check(reader, data.draw(fuzzlib.inputs(reader), label="input"), wd)


def test_every_seed_file_loads(wd):
    """The seeds themselves (corpus, specs, fuzzylite's examples when installed) are no bugs either."""
    for reader in fuzzlib.READERS.values():
        seeds = fuzzlib.seeds(reader)
        assert seeds, reader.name
        for s in seeds:
            check(reader, s, wd)


_FIS = """[System]
Name='a'
Type='mamdani'
NumInputs=1
NumOutputs=1
[Input1]
Name='x'
Range={range}
NumMFs={n}
MF1='A':'trimf',[0 0.5 1]
[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='A':'trimf',[0 0.5 1]
[Rules]
{rule}, 1 (1) : 1
"""
_FLL = """{meta}Engine: a
InputVariable: x
  range: 0 1
  term: A Triangle 0 0.5 1
OutputVariable: y
  range: 0 1
  defuzzifier: Centroid {res}
  term: A Triangle 0 0.5 1
RuleBlock: r
  rule: if x is A then y is A
"""

#: (reader, input, a piece of the expected one-line error) for every fault fuzzing found; "" = loads fine
REGRESSIONS = [
    ("yaml", b"\x00case: cart\n", ":1: YAML error: unacceptable character #x0000"),
    ("thesis", b"# name: fan\x0b\n(0, 1, 2) | (0, 1, 2) [0]\n", ":1: YAML error: unacceptable character #x000b"),
    ("csv", b"x2,v2\n", ": no rows after the header"),
    ("csv", b"1,2\n\n\n3,x\n", ":4: not a number"),
    ("csv", b"1,2\n3,nan\n", ":2: inputs must be finite numbers"),
    ("csv", b"x2,v2\n- - -,1\n", ":2: not a number"),  # numpy 2's fromstring raises (campaign on main)
    ("matlab", _FIS.format(range="[0 1]", n=1, rule="inf").encode(), ":17: expected an integer for the antecedent"),
    ("matlab", _FIS.format(range="[0 1]", n="nan", rule=1).encode(), ":9: expected a non-negative integer for NumMFs"),
    ("matlab", _FIS.format(range="[0 1]", n=10**9, rule=1).encode(), ":9: NumMFs=1000000000 is too large (at most 100000)"),
    ("matlab", _FIS.format(range="[" + "1," * 30000 + "x", n=1, rule=1).encode(), ":8: expected Range=[lo hi]"),
    ("fll", _FLL.format(meta="", res="inf").encode(), ":7: expected an integer resolution, got 'inf'"),
    ("fll", _FLL.format(meta="# gfstool: resolution=1e999\n", res=201).encode(), ":1: expected an integer for resolution"),
    ("fll", _FLL.format(meta="# gfstool: resolution=nan\n", res=201).encode(), ":1: expected an integer for resolution"),
    ("json", b'{"name": "a", "a\\nb": 1}', ":1: 'a\\nb': unknown key 'a\\nb'"),
    ("fcl", b"(*" * 30000, ":1: expected FUNCTION_BLOCK"),
    ("fml", b"<!--" * 30000, ":1: XML syntax error"),
    ("fml", '<?xml version="1.0" encoding="UTF-8"?>\n<fuzzySystem xmlns="http://www.ieee1855.org" name="s">\n  <knowledgeBase>\n    <fuzzyVariable name="x" domainleft="0" domainright="1" type="input">\n      <fuzzyTerm name="A" complement="false">\n        <triangularShape param1="0" param2="0" param3="1"/>\n      </fuzzyTerm>\n    </fuzzyVariable>\n    <tskVariable name="y" domainleft="0" domainright="1" type="output" combination="WA" defaultValue="0.5">\n      <tskTerm name="c" order="0">\n        <tskValue>- - -</tskValue>\n      </tskTerm>\n    </tskVariable>\n  </knowledgeBase>\n</fuzzySystem>\n'.encode(), ":11: expected a number in <tskValue>"),  # campaign on main
    ("yaml", b"fis:\n  rules: ['if" + b" " * 4000 + b"x']\n", ": fis.inputs: missing required key 'inputs'"),
    ("yaml", b'name: "\\U11000000"\n', ":1: YAML error: chr() arg not in range(0x110000)"),
    ("yaml", b"case: cart\nname: 2001-13-45\n", ":2: YAML error: month must be in 1..12"),
    ("json", b"[" * 20000, ": JSON nested too deeply"),
    ("json", b'{"a":' * 5000, ": JSON nested too deeply"),
    ("yaml", b"[" * 20000, ": YAML error: nested too deeply"),
    ("yaml", b"- " * 3000 + b"1", ": YAML error: nested too deeply"),
    ("thesis", b"# " + b"[" * 5000 + b"\n(0, 1, 2) | (0, 1, 2) [0]\n", ": YAML error: nested too deeply"),
    ("matlab", b"% gfstool: default.F=NaN\n" + (fuzzlib.REPO / "tests/corpus/cart.fis").read_bytes().split(b"\n", 1)[1],
     "outputs[0].default: default must be a finite number"),
    ("yaml", b"fis:\n  inputs: [{name: x, range: [0, 1], terms: [{name: A, tri: [0, 0.5, 1]}]}]\n"
             b"  outputs: [{name: y, range: [0, 1], default: .nan, terms: [{name: A, tri: [0, 0.5, 1]}]}]\n"
             b"  rules: {grid: [A]}\n", ":3: fis.outputs[0].default: default must be a finite number"),
    ("yaml", (fuzzlib.REPO / "specs" / "landing.yaml").read_bytes().replace(
        b"    static:\n    - [2.1, 0.015, 0.2]\n", b"    static:\n    - [2.1, 0.015]\n", 1), "pid.static: expected 4 rows"),
    # campaign seed 2028: a key of spaces printed as blanks after file:line (the place looked missing)
    ("json", b'{\n  "' + b" " * 40 + b'": 1, "name": "a"}', ":2: '" + " " * 40 + "': unknown key"),
    # CI fuzz runs: a thesis header whose inputs are not mappings (or whose terms are not names) crashed
    ("thesis", b"# gfstool-fis: 1\n# inputs: [1]\n(0, 1, 2) | (0, 1, 2) [0]\n", ": header inputs: expected a list"),
    ("thesis", b"# gfstool-fis: 1\n# outputs: [{terms: 5}]\n(0, 1, 2) | (0, 1, 2) [0]\n",
     ": header outputs[0].terms: expected a list of term names"),
    # CI fuzz run: a genome template point 1/0 crashed the initial fit ("Residuals are not finite")
    ("yaml", (fuzzlib.REPO / "specs" / "cart.yaml").read_bytes().replace(
        b"v2.Zero: [0 - iTriBase2, 0, 0 + iTriBase2]", b"v2.Zero: [1/0, 0, 0 + iTriBase2]", 1),
     "genome.terms.v2.Zero[0]: gives inf at the centre of the gene box"),
    # campaign seed 2027: a cart cost naming no plant param was a SpecError without a place
    ("yaml", (fuzzlib.REPO / "specs" / "cart.yaml").read_bytes().replace(b"masses: [m1, m2]", b"masses: ['', m2]", 1),
     "cart.masses[0]: '' is not a plant param"),
    ("yaml", (fuzzlib.REPO / "specs" / "cart.yaml").read_bytes().replace(b"  masses: [m1, m2]", b"  positions: [x3, x2]\n  masses: [m1, m2]", 1),
     "cart.positions[0]: 'x3' is not a plant state"),
]


@pytest.mark.parametrize("name,data,expected", REGRESSIONS, ids=[f"{r[0]}-{i}" for i, r in enumerate(REGRESSIONS)])
def test_regressions(name, data, expected, wd):
    outcome = check(fuzzlib.READERS[name], data, wd)
    if expected:
        assert outcome.kind == "error" and expected in outcome.detail, outcome.detail
    else:
        assert outcome.kind == "ok", outcome.detail
