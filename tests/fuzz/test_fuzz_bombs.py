"""Inputs built to exhaust memory or time: each is a clear one-line error or a bounded (chunked) run."""

from __future__ import annotations

import importlib
import time
import tracemalloc

import numpy as np
import pytest
from typer.testing import CliRunner

import fuzzlib
from gfstool.formats import notation
from gfstool.cli.eval_cmd import read_points
from gfstool.cli.main import app
from gfstool.fis import compile_fis, evaluate
from gfstool.formats import import_text
from gfstool.io import load_fis

runner = CliRunner()


def _many_terms_fis(k: int, resolution: int) -> str:
    mfs = "\n".join(f"MF{j}='T{j}':'trimf',[{j} {j + 1} {j + 2}]" for j in range(1, k + 1))
    head = f"% gfstool: resolution={resolution}\n[System]\nName='a'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n"
    var = f"Range=[0 {k + 3}]\nNumMFs={k}\n{mfs}\n"
    rules = "\n".join(f"{j}, {j} (1) : 1" for j in range(1, k + 1))
    return f"{head}[Input1]\nName='x'\n{var}[Output1]\nName='y'\n{var}[Rules]\n{rules}\n"


def test_many_output_terms_at_max_resolution_is_bounded(tmp_path):
    """1000 output terms x resolution 100001 (a 97 KB file): 3.1 GB and 77 s for 3 points before the bound.
    ``gfstool eval`` runs the numba kernel, whose working set is one output grid (bounded: a chunked run); the
    numpy evaluator, which holds a (terms x resolution) array per point, refuses it in one line."""
    p = tmp_path / "big.fis"
    p.write_text(_many_terms_fis(1000, 100001))
    with fuzzlib.memory_cap(512 * 2**20):
        r = runner.invoke(app, ["eval", str(p), "1.5"])
    assert r.exit_code == 0, r.output
    # x = 1.5 fires T1 = tri(1, 2, 3) at 0.5 alone: the clipped triangle's centroid is 2, to the grid step
    y = float(r.stdout.splitlines()[-1].split(",")[-1])
    assert abs(y - 2.0) <= (1000 + 3) / 100000
    spec = load_fis(str(p)).spec
    with pytest.raises(Exception) as exc:
        evaluate(compile_fis(spec), None, np.array([[1.5]]))
    assert str(exc.value) == ("resolution: evaluating this FIS needs 763 MiB per point (1000 output terms x "
                              "resolution 100001), over the 256 MiB bound: lower the resolution or use fewer "
                              "terms or rules")


def test_num_inputs_of_a_billion_is_an_error_at_once():
    text = _many_terms_fis(1, 201).replace("NumInputs=1", "NumInputs=1000000000")
    t0 = time.process_time()
    with pytest.raises(Exception, match=r"big.fis:5: NumInputs=1000000000 is too large \(at most 100000\)"):
        import_text(text, "matlab", "big.fis")
    assert time.process_time() - t0 < 1


def _fan(repo, resolution: int):
    spec = load_fis(repo / "specs/fan.yaml").spec
    return spec.model_copy(update={"resolution": resolution})


def _peak_mib(fn) -> float:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def test_max_resolution_is_a_chunked_run_whose_memory_does_not_grow_with_the_points(repo):
    c = compile_fis(_fan(repo, 100001))
    peaks = [_peak_mib(lambda n=n: evaluate(c, None, np.linspace(0, 100, n)[:, None])) for n in (60, 240)]  # both past one 27-point chunk
    assert peaks[1] < 1.2 * peaks[0] + 8 and peaks[1] < 200, peaks  # measured: 87 and 85 MiB


def test_population_slices_give_the_same_numbers(repo, monkeypatch):
    """P individuals at one point pass CHUNK_BYTES: they are evaluated in slices, with identical results."""
    c = compile_fis(_fan(repo, 100001))
    P = 30  # 30 x 3 terms x 100001 x 8 B = 69 MiB at one point > 64 MiB
    params = c.params(P)
    params.out_params[:, :, :] *= np.linspace(0.9, 1.1, P)[:, None, None]
    x = np.random.default_rng(0).uniform(0, 100, (P, 1, 1))
    sliced = evaluate(c, params, x)
    monkeypatch.setattr(importlib.import_module("gfstool.fis.evaluate"), "CHUNK_BYTES", 2**40)
    whole = evaluate(c, params, x)
    np.testing.assert_array_equal(sliced, whole)


def test_csv_points_are_read_in_bounded_memory(tmp_path):
    rng = np.random.default_rng(0)
    p = tmp_path / "pts.csv"
    x = np.c_[rng.uniform(0, 101, 50_000), rng.uniform(-6, 6, 50_000)]
    with open(p, "w") as fh:
        fh.write("x2,v2\n")
        np.savetxt(fh, x, delimiter=",", fmt="%.6g")
    size = p.stat().st_size / 2**20
    warm = tmp_path / "warm.csv"
    warm.write_text("x2,v2\n1,2\n")
    read_points(str(warm), 2, ["x2", "v2"])  # the numba reader's code is loaded once per process (~20 MiB)
    got = []
    peak = _peak_mib(lambda: got.append(read_points(str(p), 2, ["x2", "v2"])))
    assert got[0][0].shape == (50_000, 2)  # (x, the data lines as written)
    assert peak < 8 * size + 8, (peak, size)  # 10^6 points: 94 MiB for 16 MiB (a list of rows: 525 MiB)


@pytest.mark.slow
def test_million_cell_rule_grid_loads_and_evaluates_in_bounded_memory():
    """6 inputs x 10 MFs: a 10^6-cell grid in the thesis notation (3 MB): measured 364 MiB RSS, 16 s."""
    var = " ".join(f"({j}, {j + 1}, {j + 2})" for j in range(10))
    text = " ; ".join([var] * 6) + " | " + var + " [" + ", ".join(str(i % 10) for i in range(10**6)) + "]"
    with fuzzlib.memory_cap(1536 * 2**20):
        spec = notation.from_string(text, "grid.fis")
        c = compile_fis(spec)
        y = evaluate(c, None, np.full((3, 6), 1.5))
    assert c.n_rules == 10**6 and np.isfinite(y).all()
