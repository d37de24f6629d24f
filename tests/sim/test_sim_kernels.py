"""The split closed-loop kernels: the matrix-exponential step against scipy, the templates, one compiled kernel
for every plant, results independent of the thread count, and the compile notice."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
import scipy.linalg
from rich.console import Console

from gfstool.fis import compile_fis
from gfstool.plants.ode import RHS_TEMPLATE, OdePlantSpec, compile_plant
from gfstool.sim import kernel as kn
from gfstool.sim import notice
from gfstool.sim.closed_loop import Monitor, SimSpec, Wiring, simulate
from gfstool.sim.expm import augmented, expm, expm_step
from gfstool.spec.fis import FisSpec


def _fis(n_terms: int = 3) -> FisSpec:
    """A Mamdani FIS on one input e in [-2, 2] with n_terms triangles and three output terms."""
    c = np.linspace(-2, 2, n_terms)
    w = c[1] - c[0]
    out = ["Neg", "Zero", "Pos"]
    return FisSpec.model_validate({
        "inputs": [{"name": "e", "range": [-2, 2],
                    "terms": [{"name": f"T{k}", "tri": [float(x - w), float(x), float(x + w)]} for k, x in enumerate(c)]}],
        "outputs": [{"name": "u", "range": [-1, 1],
                     "terms": [{"name": n, "tri": [float(m - 1), float(m), float(m + 1)]}
                               for n, m in zip(out, (-1.0, 0.0, 1.0))]}],
        "rules": {"grid": [out[min(2, 2 * (n_terms - 1 - k) // max(1, n_terms - 1))] for k in range(n_terms)]},
    })


@pytest.mark.parametrize("seed", range(6))
def test_expm_step_matches_scipy(seed):
    """exp(s Mu) z by scaling and squaring with a degree-18 Taylor polynomial, against scipy's Pade expm:
    relative 1e-12 of the largest entry (rounding of up to ~10 squarings of a 5 x 5 product)."""
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.normal(scale=10.0 ** rng.uniform(-2, 1.5), size=(n, n))
    f0 = rng.normal(size=n)
    Mu = augmented(A, f0)
    s = float(rng.uniform(0.01, 2.0))
    want = scipy.linalg.expm(s * Mu)
    got = expm(Mu, s)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    z = np.zeros(n + 1)
    z[n] = 1.0
    zn = np.empty(n + 1)
    expm_step(Mu, s, z, zn)
    np.testing.assert_allclose(zn, want @ z, rtol=0, atol=1e-12 * np.abs(want).max())


def test_templates_render_to_python():
    src = kn.kernel_source()
    assert "$" not in src and "simulate_individual = entry_for(PHASES, FIS_PATHS, " in src
    compile(src, "batch_kernel", "exec")  # valid Python
    text = RHS_TEMPLATE.read_text()
    assert "$rhs_source" in text and "rhs_cfunc" in text


def _plant(k: float, stiff: bool):
    deriv = {"x": "v", "v": f"-{k} * x - 0.5 * v + u"} if stiff else {"x": "v", "v": f"-{k} * sin(x) + u"}
    return compile_plant(OdePlantSpec.model_validate(
        {"states": ["x", "v"], "inputs": ["u"], "derivatives": deriv, "saturation": {"u": [-1, 1]},
         "initial": {"x": 1.0}}))


def test_one_compiled_kernel_serves_every_plant():
    """Two plants with different equations run through the same compiled kernel (one signature)."""
    fis = compile_fis(_fis())
    for plant in (_plant(4.0, True), _plant(2.0, False)):
        r = simulate(fis, fis.params(2), plant, SimSpec(t_end=3.0, rtol=1e-8, atol=1e-8),
                     Wiring.by_name(fis, plant, inputs={"e": "x"}))
        assert r.status.tolist() == [kn.ST_OK] * 2
    assert len(kn.batch_kernel().signatures) == 1


def test_results_do_not_depend_on_threads(monkeypatch):
    """Individuals are independent: one thread and several give bit-identical results."""
    fis = compile_fis(_fis(5))
    plant = _plant(3.0, True)
    rng = np.random.default_rng(3)
    params = fis.params(7)
    params.in_params[:] = params.in_params + rng.uniform(-0.05, 0.05, params.in_params.shape)
    wiring = Wiring.by_name(fis, plant, inputs={"e": "x"})
    sim = SimSpec(t_end=5.0, rtol=1e-9, atol=1e-9)
    x0 = np.column_stack([rng.uniform(-1.5, 1.5, 7), np.zeros(7)])
    runs = []
    for k in (1, 3):
        monkeypatch.setattr(kn, "threads", lambda k=k: k)
        runs.append(simulate(fis, params, plant, sim, wiring, Monitor(track=0, target=0.0, band=0.05), x0=x0,
                             record=50))
    a, b = runs
    for name in ("status", "t_out", "nfev", "x_final", "x_max", "effort"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for ta, tb in zip(a.trajectories, b.trajectories):
        np.testing.assert_array_equal(ta, tb)


def test_compile_notice_reports_and_is_counted(monkeypatch):
    buf = io.StringIO()
    monkeypatch.setitem(notice._state, "seconds", 0.0)
    notice.show_compile_notice(Console(file=buf, force_terminal=False, width=200))
    try:
        with notice.compiling("/some/dir"):
            pass
    finally:
        notice.set_reporter(None)
    text = buf.getvalue()
    assert "compiling kernels for this machine (first run only, cached in /some/dir)" in text
    assert "compiled kernels in" in text
    assert 0.0 <= notice.compile_seconds() < 5.0


def test_compile_notice_on_a_narrow_terminal_shows_the_whole_cache_path(monkeypatch):
    """On a terminal the spinner is one live line, cut at the width: the message with the cache path is printed
    whole before it (the trial's 80 columns read 'cached in /tmp/trial-s5/ca...')."""
    buf = io.StringIO()
    monkeypatch.setitem(notice._state, "seconds", 0.0)
    where = "/a/rather/long/cache/directory/of/a/new/user/gfstool/kernels"
    notice.show_compile_notice(Console(file=buf, force_terminal=True, width=60, highlight=False))  # as the CLI's
    try:
        with notice.compiling(where):
            pass
    finally:
        notice.set_reporter(None)
    text = "".join(re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", buf.getvalue()).split())  # wrapped lines joined
    assert "".join(where.split()) in text and "compiledkernelsin" in text
