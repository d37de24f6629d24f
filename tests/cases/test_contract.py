"""The case contract (``gfstool.cases.base``): every registered case class implements ``Case`` completely, with
the base's typed signatures, and no module of gfstool asks a case, problem or executor what it has (``hasattr``
or a ``getattr`` with a default)."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cases.base import Case, Problem, Report
from gfstool.errors import SpecError
from gfstool.experiment import CASES, load_experiment

REPO = Path(__file__).resolve().parents[2]
#: the bundled spec of every registered case (a new case needs a line here)
BUNDLED = {"cart": "specs/cart.yaml", "f4": "specs/f4.yaml", "landing": "specs/landing.yaml",
           "ode": "examples/dc_motor.yaml"}
#: the methods of the contract (everything the CLI and the library call on a case)
CONTRACT = ("problem", "simulate", "sweep", "plot", "after_tune", "study_targets", "supports_traces",
            "trace_scenarios", "rule_traces")


def _params(fn) -> list[inspect.Parameter]:
    return list(inspect.signature(fn).parameters.values())


def _norm(annotation) -> str:
    return re.sub(r"\s+", "", str(annotation))


def signature_problems(cls: type, base: type = Case) -> list[str]:
    """How ``cls``'s methods depart from ``base``'s: a parameter renamed, moved, retyped or given another default
    or kind, a ``*args``/``**kwargs`` bag, an extra parameter without a default, a missing annotation."""
    out = []
    for name in CONTRACT:
        mine, theirs = _params(getattr(cls, name)), _params(getattr(base, name))
        for i, b in enumerate(theirs):
            if i >= len(mine):
                out.append(f"{cls.__name__}.{name}: no parameter {b.name!r}")
                continue
            m = mine[i]
            if (m.name, m.kind, m.default) != (b.name, b.kind, b.default):
                out.append(f"{cls.__name__}.{name}: parameter {i} is {m} where the base has {b}")
            elif b.name != "self" and _norm(m.annotation) != _norm(b.annotation):
                out.append(f"{cls.__name__}.{name}: {m.name} annotated {m.annotation!s} where the base has "
                           f"{b.annotation!s}")
        for m in mine[len(theirs):]:
            if m.kind in (m.VAR_KEYWORD, m.VAR_POSITIONAL) or m.default is m.empty:
                out.append(f"{cls.__name__}.{name}: extra parameter {m} (only optional typed ones may follow)")
            elif m.annotation is m.empty:
                out.append(f"{cls.__name__}.{name}: extra parameter {m.name} has no annotation")
    return out


@pytest.fixture(scope="module", params=sorted(CASES))
def loaded(request):
    name = request.param
    assert name in BUNDLED, f"case {name!r} is registered but has no bundled spec in this test"
    exp = load_experiment(str(REPO / BUNDLED[name]))
    return name, exp.load_case()


def test_every_registered_case_implements_the_base_class(loaded):
    name, case = loaded
    cls = type(case)
    assert isinstance(case, Case) and not inspect.isabstract(cls)
    assert cls.name == name == case.name
    assert signature_problems(cls) == []
    problem = case.problem()
    assert isinstance(problem, Problem)
    x = problem.repair(problem.initial()[:1])[0] if problem.initial() is not None else problem.space.lower
    header = problem.fis_header(x)
    assert header is None or isinstance(header, dict)
    assert isinstance(case.supports_traces(), bool)
    names = case.trace_scenarios()
    assert isinstance(names, list) and all(isinstance(n, str) for n in names)
    assert bool(names) == case.supports_traces()  # a case that traces has something to trace, and vice versa


def test_the_toy_case_of_the_runner_tests_keeps_the_contract():
    import toycase

    assert signature_problems(toycase.ToyCase) == [] and not inspect.isabstract(toycase.ToyCase)
    assert isinstance(toycase.ToyProblem(), Problem)


def test_the_signature_check_finds_a_departure():
    class Loose(Case):
        name = "loose"

        def problem(self):
            raise NotImplementedError

        def simulate(self, fis=None, controller=None, **options):  # the bag this contract replaced
            raise NotImplementedError

        def plot(self, out_dir, fis=None, run_dir=None, formats=("png",)):
            return []

    found = signature_problems(Loose)
    assert any("Loose.simulate" in p and "options" in p for p in found)
    assert any("Loose.plot" in p and "formats" in p for p in found)
    assert not any("Loose.problem" in p for p in found)  # problem() has only self

    class Missing(Case):
        name = "missing"

        def problem(self):
            raise NotImplementedError

    with pytest.raises(TypeError, match="abstract"):
        Missing()


def test_the_defaults_say_the_case_has_nothing_to_offer():
    landing = load_experiment(str(REPO / BUNDLED["landing"])).load_case()
    assert type(landing).study_targets is Case.study_targets
    assert landing.study_targets(None, np.zeros(1)) == {"met": None, "checks": []}  # type: ignore[arg-type]
    assert landing.supports_traces() is False and landing.trace_scenarios() == []
    with pytest.raises(SpecError, match="case 'landing' does not record rule traces"):
        landing.rule_traces()
    with pytest.raises(SpecError, match=r"^--sweep is not available for the landing case"):
        landing.sweep("degradation=0:1:3")


@pytest.mark.parametrize("name", ["cart", "ode", "landing"])
def test_sweep_is_rejected_in_one_line_naming_the_case(name):
    from gfstool.cli.main import app

    r = CliRunner().invoke(app, ["simulate", str(REPO / BUNDLED[name]), "--sweep", "degradation=0:1:3"])
    assert r.exit_code == SpecError.exit_code, r.output
    assert r.output.strip().splitlines() == [f"error: --sweep is not available for the {name} case (only case: f4 "
                                             "has a sweep)"]


def test_no_case_takes_an_options_bag():
    for name in CASES:
        cls = type(load_experiment(str(REPO / BUNDLED[name])).load_case())
        for meth in CONTRACT:
            kinds = {p.kind for p in _params(getattr(cls, meth))}
            assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{cls.__name__}.{meth} takes **kwargs"


# ---------------------------------------------------------------------------- no capability probing

#: an expression naming a case, study, problem or executor (``case``, ``result.case``, ``self.problem``, ``ex``)
PROBED = re.compile(r"(^|[._])(case|study|problem|prob|executor|ex)$")


def probes(source: str) -> list[str]:
    """``hasattr(X, ...)`` and ``getattr(X, name, default)`` calls whose X names a case, problem or executor."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.args:
            fn, target = node.func.id, ast.unparse(node.args[0])
            if (fn == "hasattr" or (fn == "getattr" and len(node.args) == 3)) and PROBED.search(target):
                out.append(f"line {node.lineno}: {ast.unparse(node)}")
    return out


def test_the_probe_finder_finds_probes():
    src = ("hasattr(case, 'after_tune')\nhasattr(result.case, 'x')\ngetattr(self.problem, 'fis_header', None)\n"
           "hasattr(executor, 'describe')\nhasattr(o, 'item')\ngetattr(self, key)\ngetattr(spec, 'x', None)\n")
    assert [p.split(":")[0] for p in probes(src)] == ["line 1", "line 2", "line 3", "line 4"]


def test_no_module_probes_a_case_problem_or_executor():
    found = {}
    for path in sorted((REPO / "gfstool").rglob("*.py")):
        hits = probes(path.read_text())
        if hits:
            found[str(path.relative_to(REPO))] = hits
    assert found == {}


def test_the_cli_leaves_after_tune_to_the_library():
    cli = REPO / "gfstool" / "cli"
    for path in cli.glob("*.py"):
        text = path.read_text()
        assert "after_tune(" not in text, f"{path.name} calls after_tune itself (TuneResult.report has it)"
    tune_cmd = (cli / "tune_cmd.py").read_text()
    assert "simulate_cmd" not in tune_cmd  # shared rendering lives in gfstool.cli.render


def test_tune_result_carries_the_after_tune_report(tmp_path, monkeypatch):
    """The library's tune returns the case's after-tune report (the toy case gets one here), and skips it when
    asked (what a seed study does)."""
    import toycase  # tests/ is on sys.path (tests/conftest.py's directory)

    from gfstool.tune import run_tune

    seen = []

    def after_tune(self, best, x):
        seen.append(np.array(x))
        return Report({"peak": float(x[0])}, [("toy after tune", ["quantity", "value"], [["peak", float(x[0])]])])

    monkeypatch.setitem(CASES, "toy", "toycase")
    monkeypatch.setattr(toycase.ToyCase, "after_tune", after_tune)
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nga: {population: 6, seed: 2, termination: {generations: 2}}\n")
    res = run_tune(load_experiment(str(spec)), str(tmp_path / "a"))
    assert res.report is not None and len(seen) == 1
    np.testing.assert_array_equal(seen[0], res.ga.best_x)
    assert res.summary()["report"] == {"peak": float(res.ga.best_x[0])}
    again = run_tune(load_experiment(str(spec)), str(tmp_path / "b"), after_tune=False)
    assert again.report is None and len(seen) == 1 and "report" not in again.summary()
