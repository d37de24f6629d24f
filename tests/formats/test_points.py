"""``gfstool.formats.points``: the numba CSV writer gives the bytes the former Python formatting gave, the JSON
writer the bytes of ``json_text``; the reader equals ``float`` per cell with the rows' text kept; comments,
quotes, blank lines, CRLF and a byte-order mark are read; errors name the line and the cell's column."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.formats.points import Points, csv_bytes, json_bytes, read_points
from gfstool.rundir import json_text

runner = CliRunner()
NAMES, OUTS = ["x2", "v2"], ["F"]


def _old_csv(names, outs, lines, y):
    """The writer ``gfstool eval`` had before the numba one (commit 3065a9a), the oracle."""
    cols = [list(map(repr, y[:, o].tolist())) for o in range(y.shape[1])]
    body = "\n".join(map(",".join, zip(lines, *cols)))
    return ",".join(names + outs) + "\n" + body + ("\n" if lines else "")


def _old_json(names, outs, x, y, n_empty):
    rows = [{**dict(zip(names, xi)), **dict(zip(outs, yi))} for xi, yi in zip(x.tolist(), y.tolist())]
    return json_text({"inputs": names, "outputs": outs, "rows": rows, "no_rule_fired": n_empty})


SPECIAL = [0.0, -0.0, 1e-310, -5e-324, 2.2250738585072014e-308, 1e16, 1e-5, 0.1, 1 / 3, 1.7976931348623157e308,
           float("inf"), float("-inf"), float("nan")]


def _random_y(rng, n, k):
    y = rng.integers(0, 2**64 - 1, (n, k), dtype=np.uint64, endpoint=True).view(np.float64).copy()
    y[: n // 2] = rng.normal(size=(n // 2, k)) * 10.0 ** rng.integers(-8, 8, (n // 2, k))
    y.flat[: len(SPECIAL)] = SPECIAL[: y.size]
    return y


def test_csv_writer_equals_the_former_formatting_on_random_floats(tmp_path):
    rng = np.random.default_rng(3)
    for n, k in ((1, 1), (7, 3), (5000, 2)):
        x = rng.uniform(-100, 100, (n, 2))
        text = "\n".join(f"{a!r}, {b!r} " for a, b in x.tolist()) + "\n"
        p = tmp_path / "p.csv"
        p.write_text(text)
        pts = read_points(str(p), 2, NAMES)
        y = _random_y(rng, n, k)
        outs = [f"y{i}" for i in range(k)]
        assert bytes(csv_bytes(NAMES, outs, pts, y)).decode() == _old_csv(NAMES, outs, text.splitlines(), y)


def test_json_writer_equals_json_text():
    rng = np.random.default_rng(4)
    x = rng.uniform(-100, 100, (300, 2))
    x[0] = [-0.0, 1e-310]
    y = _random_y(rng, 300, 2)
    y[~np.isfinite(y)] = 0.5
    pts = Points.from_values(x)
    for outs, yy in ((["F", "G"], y), (["F", "é \"q\""], y), (["F", "x2"], y)):  # unicode, quotes, shared name
        assert bytes(json_bytes(NAMES, outs, pts.x, yy, 3)).decode() == _old_json(NAMES, outs, x, yy, 3)
    y[5, 1] = float("nan")  # the non-finite rule (null plus F_nonfinite) is json_text's own
    assert bytes(json_bytes(NAMES, ["F", "G"], x, y, 0)).decode() == _old_json(NAMES, ["F", "G"], x, y, 0)
    json.loads(bytes(json_bytes(NAMES, ["F", "G"], x, y, 0)))


_CELL = st.one_of(st.floats(allow_nan=False, allow_infinity=False).map(repr),
                  st.floats(-1e6, 1e6).map(lambda v: "%.17g" % v), st.integers(-10**6, 10**6).map(str))
_PAD = st.sampled_from(["", " ", "\t", "  "])


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(rows=st.lists(st.tuples(_PAD, _CELL, _PAD, _CELL, _PAD, st.booleans()), min_size=1, max_size=20),
       header=st.booleans(), blank=st.booleans(), eol=st.sampled_from(["\n", "\r\n"]))
@example(rows=[("", "1e-310", "", "-0.0", "", False)], header=False, blank=False, eol="\n")
def test_reader_equals_float_per_cell_and_keeps_the_text(tmp_path_factory, rows, header, blank, eol):
    lines = [f"{a}{c}{b},{d}{e}" for a, c, b, d, e, _ in rows]
    written = ["x2,v2"] if header else []
    for r, ln in zip(rows, lines):
        written += [ln, ""] if blank and r[5] else [ln]  # a blank line after some rows
    p = tmp_path_factory.mktemp("pts") / "p.csv"
    p.write_bytes((eol.join(written) + eol).encode())
    pts = read_points(str(p), 2, NAMES)
    want = np.array([[float(c), float(d)] for _, c, _, d, _, _ in rows])
    assert np.array_equal(pts.x.view(np.uint64), want.view(np.uint64))
    skipped = blank and any(r[5] for r in rows)
    assert pts.texts() == [ln.strip() if skipped else ln for ln in lines]  # trimmed when lines were skipped


def test_comments_quotes_bom_crlf_and_labels(tmp_path):
    p = tmp_path / "p.csv"
    p.write_bytes(b'\xef\xbb\xbf# exported by a spreadsheet\r\n"x2", "v2"\r\n\r\n"1.5", 2\r\n'
                  b'  # a note\r\n 3 ,"-4e-1"\r')
    pts = read_points(str(p), 2, NAMES)
    assert pts.x.tolist() == [[1.5, 2.0], [3.0, -0.4]] and pts.lines.tolist() == [4, 6]
    assert pts.texts() == ['"1.5", 2', '3 ,"-4e-1"']
    p.write_text("Position,Velocity\n1,2\n")
    assert read_points(str(p), 2, NAMES, ["Position", "Velocity"]).x.tolist() == [[1.0, 2.0]]


@pytest.mark.parametrize("text,message", [
    ("x2,v2\n1,2\n3,4x\n", "p.csv:3: not a number at column 3 (input v2): '4x'"),
    ("1,2\n\n# c\n  -1 , - 2\n", "p.csv:4: not a number at column 8 (input v2): '- 2'"),
    ('1,"x"\n', "p.csv:1: header ['1', 'x'] does not match the FIS inputs ['x2', 'v2']"),
    ('0,0\n1,"x"\n', "p.csv:2: not a number at column 4 (input v2): 'x'"),
    ("1,2\n3,4,5\n", "p.csv:2: expected 2 values (inputs x2, v2), got 3"),
    ("1,x,5\n", "p.csv:1: header ['1', 'x', '5'] does not match"),
    ("0,0\n1,x,5\n", "p.csv:2: expected 2 values (inputs x2, v2), got 3"),  # the count first, as before
    ("0,0\n1e999,1\n", "p.csv:2: inputs must be finite numbers: column 1 (input x2) is '1e999'"),
    ("0,0\n1,  -inf\n", "p.csv:2: inputs must be finite numbers: column 5 (input v2) is '-inf'"),
    ("0,0\n1;2\n", "p.csv:2: expected 2 values (inputs x2, v2), got 1"),
    ("# only a comment\n\n", "p.csv: no rows"),
    ("x2,v2\n# c\n", "p.csv: no rows after the header"),
])
def test_errors_name_the_line_and_column(tmp_path, text, message):
    p = tmp_path / "p.csv"
    p.write_text(text)
    with pytest.raises(SpecError) as exc:
        read_points(str(p), 2, NAMES)
    assert str(exc.value).startswith(f"{tmp_path}/{message}") and "\n" not in str(exc.value)


def test_long_bad_cell_is_cut(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("0,0\n1," + "9" * 50 + "x\n")
    with pytest.raises(SpecError, match=r"p.csv:2: not a number at column 3 \(input v2\): '9{40}\.\.\.'$"):
        read_points(str(p), 2, NAMES)


def test_cli_csv_output_is_the_former_text(repo, tmp_path):
    """End to end through the CLI: the csv equals the former formatting of the same outputs, npy holds them."""
    from gfstool.fis import compile_fis, evaluate_with_info
    from gfstool.io import load_fis

    rng = np.random.default_rng(8)
    x = np.c_[rng.uniform(0, 101, 2000), rng.uniform(-6, 6, 2000)]
    text = "x2,v2\n" + "\n".join(f"{a!r},{b!r}" for a, b in x.tolist()) + "\n"
    p = tmp_path / "p.csv"
    p.write_text(text)
    spec = str(repo / "specs/cart_fis.yaml")
    r = runner.invoke(app, ["eval", spec, "--csv", str(p)])
    assert r.exit_code == 0, r.output
    from gfstool.fis.rows import evaluate_rows

    y, _ = evaluate_rows(compile_fis(load_fis(spec).spec), x)
    assert r.stdout == _old_csv(NAMES, OUTS, text.splitlines()[1:], y)
    want, _ = evaluate_with_info(compile_fis(load_fis(spec).spec), None, x)
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-12)
