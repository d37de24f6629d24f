"""gfstool.fis.cachekey: a cached numba function that inlines another file's code is recompiled when that
file changes (numba alone keys the cache by the function's own file and loads the old machine code)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from gfstool.fis import cachekey

ROOT = Path(__file__).resolve().parents[2]

_DEP = """
import numba as nb

@nb.njit(inline="always")
def value():
    return {value}
"""

_USER = """
import numba as nb

from pkgdep.dep import value

@nb.njit(cache=True)
def call():
    return value()
"""

#: a fresh process: import the user module (with or without the keyed locators) and print call()
_RUN = """
import sys
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from gfstool.fis import cachekey
if sys.argv[2] == "keyed":
    cachekey.DEPENDENCIES["pkgdep"] = Path(sys.argv[1]) / "pkgdep"
else:
    del cachekey._INSTALLED[:]  # numba's own locators only
    from numba.core import caching
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    impl._locator_classes[:] = [c for c in impl._locator_classes if not c.__name__.startswith("DependencyKeyed")]
import pkgdep.user
print(pkgdep.user.call())
"""


def _call(tmp: Path, mode: str) -> int:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env["PYTHONPATH"] = str(ROOT)
    out = subprocess.run([sys.executable, "-c", _RUN, str(tmp), mode], capture_output=True, text=True, env=env,
                         cwd=tmp, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return int(out.stdout.split()[-1])


def _package(tmp: Path, value: int) -> None:
    pkg = tmp / "pkgdep"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "dep.py").write_text(_DEP.format(value=value))
    (pkg / "user.py").write_text(_USER)


def test_an_edit_of_an_inlined_dependency_recompiles(tmp_path):
    _package(tmp_path, 1)
    assert _call(tmp_path, "keyed") == 1
    (tmp_path / "pkgdep" / "dep.py").write_text(_DEP.format(value=22))  # user.py untouched
    assert _call(tmp_path, "keyed") == 22


def test_numba_alone_loads_the_stale_code(tmp_path):
    """The failure the keyed locators prevent (if numba ever keys by dependencies itself, this test says so)."""
    _package(tmp_path, 1)
    assert _call(tmp_path, "plain") == 1
    (tmp_path / "pkgdep" / "dep.py").write_text(_DEP.format(value=22))
    assert _call(tmp_path, "plain") == 1


def test_the_fis_kernels_dependents_are_keyed():
    """The F-4 loop, the landing kernel and the ode kernel (which inline fis/fast.py) and fis/fast.py itself get
    the keyed locator and a stamp holding the hash of gfstool/fis; a module that does not import it keeps
    numba's own."""
    assert cachekey.install()
    for rel in ("gfstool/controllers/fused.py", "gfstool/fis/fast.py", "gfstool/fis/norms.py"):
        assert cachekey.depends_on(str(ROOT / rel)) == ("gfstool.fis",), rel
    # the landing kernel inlines its sensing steps from a second file of its package: keyed by that package too
    landing = ("gfstool.fis", "gfstool.cases.landing")
    assert cachekey.depends_on(str(ROOT / "gfstool/cases/landing/kernel.py")) == landing
    assert cachekey.depends_on(str(ROOT / "gfstool/cases/landing/kernel_sensing.py")) == ("gfstool.cases.landing",)
    # the closed-loop kernels of gfstool/sim inline each other's steppers and monitors: keyed by gfstool/sim too
    for rel in ("gfstool/sim/ode_kernel.py", "gfstool/sim/ode_control.py"):
        assert cachekey.depends_on(str(ROOT / rel)) == ("gfstool.fis", "gfstool.sim"), rel
    assert cachekey.depends_on(str(ROOT / "gfstool/sim/stepping.py")) == ("gfstool.sim",)
    assert cachekey.depends_on(str(ROOT / "gfstool" / "plants" / "lti.py")) == ()
    from gfstool.cases.landing import kernel
    from gfstool.controllers import fused
    from gfstool.fis import fast

    for disp in (fast.fis_eval, fused._loop, kernel._wp):
        loc = disp._cache._impl._locator
        assert type(loc).__name__.startswith("DependencyKeyed"), type(loc)
        stamp = loc.get_source_stamp()
        keys = (("gfstool.fis", cachekey.sources_hash("gfstool.fis")),)
        if disp is kernel._wp:
            keys += (("gfstool.cases.landing", cachekey.sources_hash("gfstool.cases.landing")),)
        assert stamp[1] == keys


def test_every_kernel_module_is_hashed_and_keyed():
    """Every module of the split FIS kernel (fast.py and the fast_*.py it imports) is in the hash, so an edit of
    any of them changes the stamp of every dependant; their own kernels carry the keyed stamp."""
    from gfstool.fis import fast, fast_defuzz, fast_firing, fast_layout, fast_mf, fast_outputs, fast_table

    hashed = {f.name for f in cachekey.DEPENDENCIES["gfstool.fis"].glob("*.py")}
    for mod, disp in ((fast, fast.fis_eval), (fast_defuzz, fast_defuzz._grid_defuzz),
                      (fast_firing, fast_firing._firing_any), (fast_layout, fast_layout.private_copy),
                      (fast_mf, fast_mf.mf_any), (fast_outputs, fast_outputs._mamdani_out),
                      (fast_table, fast_table.output_table)):
        assert Path(mod.__file__).name in hashed, mod.__name__
        loc = disp._cache._impl._locator
        assert type(loc).__name__.startswith("DependencyKeyed"), mod.__name__
        assert loc.get_source_stamp()[1] == (("gfstool.fis", cachekey.sources_hash("gfstool.fis")),)


def test_the_batch_kernel_entry_is_keyed(tmp_path):
    """The closed-loop batch kernel's entry is ``gfstool/sim/driver.py``'s code renamed into a generated file
    (``gfstool.sim.phases.entry_for``) that imports nothing of gfstool.fis; it inlines the FIS kernel, so it is
    keyed through the file of its globals (driver.py imports gfstool.fis)."""
    import numba as nb

    from gfstool.sim import driver

    assert cachekey.install()
    both = ("gfstool.fis", "gfstool.sim")
    assert cachekey.depends_on(driver.__file__) == both
    gen = tmp_path / "gfstool_batch_test.py"
    gen.write_text("import math\n")
    assert cachekey.depends_on(str(gen)) == ()
    py = driver.simulate_one.py_func
    f = type(py)(py.__code__.replace(co_filename=str(gen)), py.__globals__, "simulate_individual")
    assert cachekey.function_depends_on(f, str(gen)) == both
    loc = nb.njit(cache=True)(f)._cache._impl._locator
    assert type(loc).__name__.startswith("DependencyKeyed"), type(loc)
    assert loc.get_source_stamp()[1] == tuple((p, cachekey.sources_hash(p)) for p in both)


def test_the_hash_follows_the_contents(tmp_path, monkeypatch):
    pkg = tmp_path / "p"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    monkeypatch.setitem(cachekey.DEPENDENCIES, "p", pkg)
    h1 = cachekey.sources_hash("p")
    cachekey._HASHES.pop("p")
    (pkg / "a.py").write_text("x = 2\n")
    h2 = cachekey.sources_hash("p")
    cachekey._HASHES.pop("p")
    assert h1 != h2 and len(h1) == 32
