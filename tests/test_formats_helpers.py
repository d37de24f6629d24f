"""Helpers for checking exported FIS files with the real tools (pyfuzzylite, fuzzylite CLI, Octave, gcc).

Tolerances. fuzzylite and Octave defuzzify the *same* aggregated output set g(y) as gfstool but integrate it
with their own rule: fuzzylite's Centroid takes the midpoint rule on ``N`` cells
(y_j = lo + (j + 1/2)(hi - lo)/N), Octave's ``defuzz`` takes ``trapz`` on ``linspace(lo, hi, N)``, gfstool sums
``g`` at ``linspace(lo, hi, resolution)`` with full end weights (or integrates exactly). So a tool is checked
against the tool's quadrature applied to gfstool's own aggregated set (``tool_centroid``), which leaves only
float rounding (pyfuzzylite/Octave: 1e-9; fuzzylite CLI prints 12 decimals and compares MF corners with
its 1e-6 ``macheps``: 1e-6). The remaining tool-vs-gfstool difference is then exactly the quadrature
difference |Q_tool(g) - Q_gfstool(g)|, which is O((hi - lo) / N) (end weights of a non-zero g at lo/hi),
e.g. 0.0017 for the fan at x = 10 (g = 1 at y = 0, N = 201 / 1000).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from gfstool.fis.compiled import CompiledFis
from gfstool.fis.evaluate import _aggregate_grid, _onehot, firing
from gfstool.fis.membership import membership

#: numpy >= 2.0 names it trapezoid (trapz is gone in 2.4); numpy 1.x only has trapz
_trapezoid = getattr(np, "trapezoid", None) or np.trapz

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / "tests" / "corpus"


def require(tool: str, package: str) -> str:
    """Path of ``tool``; fails (never skips) naming the package to install."""
    path = shutil.which(tool)
    if path is None:
        raise AssertionError(f"{tool!r} not found on PATH: install the Debian package {package!r} "
                             f"(apt-get install -y {package})")
    return path


def aggregated(c: CompiledFis, x: np.ndarray, o: int, y: np.ndarray) -> np.ndarray:
    """gfstool's aggregated output set of output ``o`` at nodes ``y (N,)`` for inputs ``x (B, n_in)``: (B, N)."""
    p = c.params(1)
    w = firing(c, p.in_params, np.asarray(x, float)[None])
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    mu = np.stack([membership(int(c.out_type[m]), p.out_params[0, m], y) for m in range(s0, s1)])[None]
    return _aggregate_grid(c, w, mu, _onehot(p.cons[:, :, o], s1 - s0))[0]


def tool_centroid(c: CompiledFis, x: np.ndarray, rule: str, n: int, empty_nan: bool = False) -> np.ndarray:
    """Centroid of gfstool's aggregated sets under a tool's quadrature: ``midpoint`` (fuzzylite) or ``trapz``
    (Octave), ``n`` nodes/cells. No area -> the output default (fuzzylite; NaN with ``empty_nan``, as
    fuzzylite reads a .fis, which has no default) / NaN (Octave). (B, n_out)."""
    out = np.empty((len(x), c.n_out))
    for o in range(c.n_out):
        lo, hi = c.out_range[o]
        if rule == "midpoint":
            y = lo + (np.arange(n) + 0.5) * (hi - lo) / n
            g = aggregated(c, x, o, y)
            area = g.sum(-1)
            val = (g * y).sum(-1) / np.where(area > 0, area, 1.0)
            out[:, o] = np.where(area > 0, val, np.nan if empty_nan else c.default[o])
        else:
            y = np.linspace(lo, hi, n)
            g = aggregated(c, x, o, y)
            area = _trapezoid(g, y, axis=-1)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, o] = _trapezoid(g * y, y, axis=-1) / area
    return out


def inside_points(spec, n: int, seed: int = 0) -> np.ndarray:
    """``n`` input vectors strictly inside the ranges (readers other than gfstool do not clip inputs)."""
    rng = np.random.default_rng(seed)
    lo = np.array([v.range[0] for v in spec.inputs])
    hi = np.array([v.range[1] for v in spec.inputs])
    return lo + (hi - lo) * rng.uniform(0.001, 0.999, (n, len(lo)))


def fuzzylite_cli(path: Path, fmt: str, x: np.ndarray, names: list[str], workdir: Path) -> np.ndarray:
    """Evaluate a file with the fuzzylite 6 CLI (``-of fld -d inputs``): (B, n_out)."""
    exe = require("fuzzylite", "fuzzylite")
    fld = workdir / "inputs.fld"
    fld.write_text(" ".join(names) + "\n" + "\n".join(" ".join(repr(float(v)) for v in row) for row in x) + "\n")
    out = workdir / "outputs.fld"
    r = subprocess.run([exe, "-i", str(path), "-if", fmt, "-of", "fld", "-o", str(out), "-d", str(fld),
                        "-decimals", "12", "-dheader", "false", "-dinputs", "false"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and out.exists(), f"fuzzylite failed on {path}: {r.stdout}{r.stderr}"
    rows = [ln.split() for ln in out.read_text().splitlines() if ln.strip()]
    assert len(rows) == len(x), f"fuzzylite wrote {len(rows)} rows for {len(x)} inputs: {out.read_text()[:500]}"
    return np.array([[float(v) for v in row] for row in rows])


OCTAVE_SCRIPT = """pkg load fuzzy-logic-toolkit
fis = readfis(getenv('GFS_FIS'));
X = load(getenv('GFS_X'));
Y = evalfis(X, fis, str2num(getenv('GFS_N')));
fid = fopen(getenv('GFS_Y'), 'w');
fprintf(fid, [repmat('%.17g ', 1, columns(Y)) '\\n'], Y');
fclose(fid);
"""


def octave_evalfis(fis_path: Path, x: np.ndarray, n_points: int, workdir: Path) -> np.ndarray:
    """``readfis`` + ``evalfis(x, fis, n_points)`` in Octave with the fuzzy-logic-toolkit: (B, n_out)."""
    exe = require("octave-cli", "octave")
    toolkit = list(Path("/usr/share/octave/packages").glob("fuzzy-logic-toolkit-*"))
    if not toolkit:
        raise AssertionError("Octave fuzzy-logic-toolkit not installed: apt-get install -y octave-fuzzy-logic-toolkit")
    script = workdir / "gfs_eval.m"
    script.write_text(OCTAVE_SCRIPT)
    xin, yout = workdir / "x.txt", workdir / "y.txt"
    np.savetxt(xin, np.atleast_2d(x), fmt="%.17g")
    env = dict(os.environ, GFS_FIS=str(fis_path), GFS_X=str(xin), GFS_N=str(n_points), GFS_Y=str(yout))
    r = subprocess.run([exe, "-q", "--no-gui", str(script)], capture_output=True, text=True, env=env, timeout=300)
    assert yout.exists(), f"Octave failed on {fis_path}: {r.stdout}{r.stderr}"
    return np.loadtxt(yout, ndmin=2)


C_DRIVER = r"""#include <stdio.h>
void %(name)s_eval(const double *in, double *out);
int main(void)
{
    double in[%(n_in)d], out[%(n_out)d];
    int i;
    for (;;) {
        for (i = 0; i < %(n_in)d; i++)
            if (scanf("%%lf", &in[i]) != 1) return 0;
        %(name)s_eval(in, out);
        for (i = 0; i < %(n_out)d; i++) printf("%%.17g%%c", out[i], i + 1 < %(n_out)d ? ' ' : '\n');
    }
}
"""


def run_c(source: str, name: str, n_in: int, n_out: int, x: np.ndarray, workdir: Path) -> np.ndarray:
    """Compile the exported C with ``gcc -std=c99 -Wall -Wextra -Werror -pedantic`` plus a driver; run on x."""
    gcc = require("gcc", "gcc")
    (workdir / "fis.c").write_text(source)
    (workdir / "main.c").write_text(C_DRIVER % {"name": name, "n_in": n_in, "n_out": n_out})
    exe = workdir / "fis_eval"
    r = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-o", str(exe),
                        str(workdir / "fis.c"), str(workdir / "main.c"), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, f"gcc rejected the exported C:\n{r.stderr}"
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in x) + "\n"
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return np.array([[float(v) for v in ln.split()] for ln in r.stdout.splitlines()]).reshape(len(x), n_out)


def bundled_examples() -> dict:
    """Every bundled spec under specs/ that holds a FIS, by FIS name."""
    from gfstool.errors import SpecError
    from gfstool.io import load_fis

    out = {}
    for p in sorted((REPO / "specs").glob("*.yaml")):
        try:
            spec = load_fis(p).spec
        except SpecError:
            continue
        out[spec.name] = spec
    return out


def export_or_refusal(spec, fmt: str, **opts):
    """The export text, or None when the exporter refuses with ExportError for a documented reason
    (Mamdani wtaver has no equivalent in .fis/FLL/FCL/FML). Any other refusal fails the test."""
    from gfstool.errors import ExportError
    from gfstool.formats import export

    try:
        return export(spec, fmt, **opts)
    except ExportError as exc:
        assert spec.type == "mamdani" and spec.defuzzification == "wtaver" and "wtaver" in str(exc), str(exc)
        return None
