"""CLI behaviour with typer's CliRunner: outputs, exit codes, one-line errors without tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from gfstool import __version__
from gfstool.cli.main import app

runner = CliRunner()
FAN_STRING = "(0, 0, 55, 65) (55, 65, 75) (65, 75, 100, 100) | (0, 0, 0.25) (0, 0.25, 1) (0.25, 1, 1) [0, 1, 2]"


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_version():
    r = run("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"gfstool {__version__}"


def test_python_dash_m_entry_point():
    p = subprocess.run([sys.executable, "-m", "gfstool", "--version"], capture_output=True, text=True)
    assert p.returncode == 0 and __version__ in p.stdout


def test_validate_ok(repo):
    r = run("validate", repo / "specs/cart_fis.yaml")
    assert r.exit_code == 0
    assert "2 input(s) (x2, v2)" in r.stdout and "9 rule(s)" in r.stdout


def test_eval_point_csv_and_json(repo):
    r = run("eval", repo / "specs/fan.yaml", 60)
    assert r.exit_code == 0
    header, row = r.stdout.strip().splitlines()
    assert header == "temperature,speed"
    assert float(row.split(",")[1]) == pytest.approx(0.41218813905930, abs=1e-12)
    r = run("eval", repo / "specs/cart_fis.yaml", 0, 0, "--json")
    doc = json.loads(r.stdout)
    assert doc["rows"][0]["F"] == pytest.approx(1.0, abs=1e-12) and doc["no_rule_fired"] == 0


def test_eval_and_explain_take_negative_values_and_name_a_mistyped_option(repo):
    fis = repo / "examples/dc_motor.yaml"
    r = run("eval", fis, 0.3, -0.2, "--json")   # no "--" needed before a negative number
    assert r.exit_code == 0, r.output
    before = run("eval", "--json", fis, "--", 0.3, -0.2)   # the form that was needed before
    assert before.exit_code == 0 and json.loads(r.stdout) == json.loads(before.stdout)
    assert run("explain", fis, -0.3, -0.2).exit_code == 0
    for command in ("eval", "explain"):
        r = run(command, fis, 0.3, -0.2, "--jsn")
        assert r.exit_code == 2 and "Traceback" not in r.output
        assert "no such option: --jsn (did you mean '--json'?)" in r.output


def test_eval_csv_file_with_and_without_header(repo, tmp_path):
    pts = tmp_path / "p.csv"
    pts.write_text("x2,v2\n0,0\n100,0\n")
    r = run("eval", repo / "specs/cart_fis.yaml", "--csv", pts)
    assert r.exit_code == 0
    lines = r.stdout.strip().splitlines()
    assert lines[0] == "x2,v2,F" and len(lines) == 3
    assert float(lines[2].split(",")[2]) == pytest.approx(0.0, abs=1e-12)
    pts.write_text("0,0\n50,1\n")
    assert run("eval", repo / "specs/cart_fis.yaml", "--csv", pts).stdout.count("\n") == 3


def test_eval_thesis_string_file(tmp_path):
    f = tmp_path / "fan.fis"
    f.write_text(FAN_STRING + "\n")
    r = run("eval", f, 70)
    assert r.exit_code == 0 and r.stdout.splitlines()[0] == "in1,out1"


@pytest.mark.parametrize("args, message", [
    (["eval", "{fan}", "1", "2"], "expected 1 input value(s) (temperature), got 2"),
    (["eval", "{fan}", "warm"], "input values must be numbers"),
    (["eval", "{fan}", "nan"], "finite"),
    (["eval", "nothere.fis", "1"], "nothere.fis: no such file"),
    (["eval", "{bad_csv}", "--csv", "{bad_csv}"], None),
    (["validate", "{broken_yaml}"], "broken.yaml:4: YAML syntax error"),
    (["validate", "{bad_term}"], "bad.yaml:10: fis.inputs[0].terms[1].params: tri points must be sorted"),
    (["validate", "{unknown_key}"], "unknown.yaml:5: fis.colour: unknown key 'colour'"),
    (["export", "{fan}", "--format", "nosuch"], "nosuch"),
    (["eval", "{matlab}", "1"], None),
])
def test_bad_input_is_one_clear_line(repo, tmp_path, args, message):
    fan = repo / "specs/fan.yaml"
    (tmp_path / "broken.yaml").write_text("fis:\n  name: x\n  inputs: [\n")
    text = fan.read_text().replace("{name: Warm, tri: [55, 65, 75]}", "{name: Warm, tri: [65, 55, 75]}")
    (tmp_path / "bad.yaml").write_text(text)
    (tmp_path / "unknown.yaml").write_text(fan.read_text().replace("  name: fan\n", "  name: fan\n  colour: red\n"))
    (tmp_path / "m.fis").write_text("[System]\nName='x'\n")
    (tmp_path / "bad.csv").write_text("1,2\n")
    paths = {"fan": fan, "broken_yaml": tmp_path / "broken.yaml", "bad_term": tmp_path / "bad.yaml",
             "unknown_key": tmp_path / "unknown.yaml", "matlab": tmp_path / "m.fis", "bad_csv": tmp_path / "bad.csv"}
    args = [a.format(**paths) for a in args]
    r = run(*args)
    assert r.exit_code != 0
    assert r.output.startswith("error: ")
    assert "Traceback" not in r.output
    if message:
        assert message in r.output


def test_debug_shows_the_traceback(repo):
    r = run("--debug", "eval", repo / "specs/fan.yaml", "1", "2")
    assert r.exit_code != 0 and "Traceback" in r.output


def test_export_thesis_to_file_is_atomic_and_reloadable(repo, tmp_path):
    out = tmp_path / "cart.fis"
    r = run("export", repo / "specs/cart_fis.yaml", "--format", "thesis", "-o", out)
    assert r.exit_code == 0
    text = out.read_text()
    assert text.startswith("# gfstool-fis: 1") and text.rstrip().endswith("[2, 2, 2, 2, 1, 0, 2, 1, 0]")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    r1 = run("eval", out, 99.95, 0.1)
    r2 = run("eval", repo / "specs/cart_fis.yaml", 99.95, 0.1)
    assert r1.stdout == r2.stdout
    assert run("export", repo / "specs/fan.yaml", "--bare").stdout.strip() == FAN_STRING


def test_show_prints_the_rule_grid_in_labels(repo):
    r = runner.invoke(app, ["show", str(repo / "specs/cart_fis.yaml")], env={"COLUMNS": "200"})
    assert r.exit_code == 0
    row = next(line for line in r.stdout.splitlines() if "Close " in line and "Negative" in line and "Zero" in line)
    assert row.index("Positive") < row.index("Zero") < row.index("Negative")


def test_schema_is_json_schema_with_fis_fields():
    r = run("schema", "--model", "fis")
    doc = json.loads(r.stdout)
    assert "inputs" in doc["properties"] and "and" in doc["properties"]
    r = run("schema")
    assert json.loads(r.stdout)["title"] == "gfstool spec"


# ---------------------------------------------------------------------------------- help and registration
@pytest.mark.parametrize("command", [[], ["tune"], ["simulate"], ["eval"], ["export"], ["import"], ["plot"],
                                     ["validate"], ["show"], ["schema"], ["explain"], ["check"], ["report"]])
def test_help_shows_clean_metavars(command):
    r = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    for bad in ("<bool>", "<int>", "<str>", "<float>", "<list", "{"):
        assert bad not in r.output, (bad, r.output)


def _first_paragraph(command) -> str:
    import inspect

    return " ".join(inspect.cleandoc(command.callback.__doc__ or "").split("\n\n")[0].split())


def test_every_command_is_listed_and_its_help_reflows():
    """Each command's first paragraph reads as one line in a wide ``gfstool --help`` and in its own ``--help``
    (typer's rich command list kept the docstring's source line breaks: ``check``, ``report``), and wraps
    at the terminal's width in a narrow one (no line of the list is cut short)."""
    import typer

    group = typer.main.get_command(app)
    wide = runner.invoke(app, ["--help"], env={"COLUMNS": "250"}).output
    assert set(group.commands) >= {"validate", "eval", "show", "export", "import", "schema", "tune", "simulate",
                                   "plot", "explain", "check", "report"}
    for name, command in group.commands.items():
        first = _first_paragraph(command)
        assert first and f"│ {name:<8}  {first}" in wide, (name, first)
        own = runner.invoke(app, [name, "--help"], env={"COLUMNS": "250"}).output
        assert first in " ".join(line.strip() for line in own.splitlines()), name
    narrow = runner.invoke(app, ["--help"], env={"COLUMNS": "80"}).output
    rows = [ln for ln in narrow.splitlines() if ln.startswith("│ ") and "Commands" not in ln]
    for line, nxt in zip(rows, rows[1:]):
        if nxt.startswith("│" + " " * 11) and nxt.strip("│ "):  # a continued help text
            text = line.rstrip("│ ")
            assert len(text) > 80 - 2 - len(nxt.strip("│ ").split()[0]) - 2, (line, nxt)


def test_every_command_has_a_readme_row(repo):
    """The README's command table names every registered command (``gfstool import`` was missing, issue 16),
    and docs/formats.md shows ``import``."""
    import typer

    readme = (repo / "README.md").read_text()
    for name in typer.main.get_command(app).commands:
        assert f"| `gfstool {name}" in readme, name
    assert "gfstool import " in (repo / "docs" / "formats.md").read_text()


def test_help_usage_and_option_metavars():
    r = runner.invoke(app, ["eval", "--help"], env={"COLUMNS": "200"})
    assert "eval [OPTIONS] FIS [VALUES...]" in r.output
    r = runner.invoke(app, ["tune", "--help"], env={"COLUMNS": "200"})
    row = {line.split()[1]: line for line in r.output.splitlines() if line.startswith("│ --")}
    assert row["--seed"].split()[2] == "N" and row["--set"].split()[2] == "PATH=VALUE"
    assert row["--force"].split()[2] == "Overwrite"  # a flag has no metavar


def test_debug_after_the_subcommand_shows_the_traceback(repo):
    r = run("eval", repo / "specs/fan.yaml", "1", "2", "--debug")
    assert r.exit_code != 0 and "Traceback" in r.output
    r = run("eval", repo / "specs/fan.yaml", "1", "2")
    assert r.exit_code != 0 and "Traceback" not in r.output


def test_export_format_errors_list_every_format(repo):
    r = run("export", repo / "specs/fan.yaml", "--format", "thesys")
    assert r.exit_code == 2
    assert r.output.startswith("error: --format 'thesys': unknown format (did you mean 'thesis'?); formats: thesis, matlab")
    from gfstool import formats
    from gfstool.cli.export_cmd import EXPORT_FORMATS

    assert EXPORT_FORMATS == ("thesis", *(f for f in formats.FORMATS if f != "thesis"))


def test_commands_are_registered_statically():
    """A command module that fails to import stops the CLI with its real error (it used to vanish as
    'No such command')."""
    code = ("import sys; sys.modules['gfstool.cli.tune_cmd'] = None; import gfstool.cli.main")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode != 0 and "gfstool.cli.tune_cmd" in p.stderr
    from gfstool.cli import main

    names = {m.__name__.rsplit(".", 1)[1] for m in main.COMMANDS}
    assert {"tune_cmd", "simulate_cmd", "plot_cmd", "import_cmd"} <= names


@pytest.mark.parametrize("args, message", [
    (["simulate", "specs/f4.yaml", "--controller", "rootlocus"],
     "error: unknown controller 'rootlocus' (did you mean 'root_locus'?); known: root_locus, pid_bossert"),
    (["import", "specs/fan.yaml", "--format", "matlb"], "error: --format 'matlb': unknown format (did you mean 'matlab'?)"),
    # a suffix for a format name (MATLAB users write .fis files): the format that writes it
    (["export", "specs/fan.yaml", "--format", "fis"],
     "error: --format 'fis': unknown format (did you mean 'matlab', the .fis format?)"),
    (["import", "specs/fan.yaml", "--format", ".xml"],
     "error: --format '.xml': unknown format (did you mean 'fml', the .xml format?)"),
    (["validate", "{bad_case}"], "case: unknown case 'kart' (did you mean 'cart'?)"),
])
def test_enum_like_options_suggest_the_closest_name(repo, tmp_path, args, message):
    bad = tmp_path / "bad_case.yaml"
    bad.write_text((repo / "specs/cart.yaml").read_text().replace("case: cart", "case: kart"))
    r = run(*[str(repo / a) if a.startswith("specs/") else a.format(bad_case=bad) for a in args])
    assert r.exit_code == 2 and r.output.startswith("error: ") and message in r.output, r.output


@pytest.mark.parametrize("args, words", [
    (["simulate", "specs/cart.yaml", "--jsn"], "No such option: --jsn (Possible options: --fis, --json, --set)"),
    (["simulat", "specs/cart.yaml"], "No such command 'simulat'. Did you mean 'simulate'?"),
    (["tune", "specs/cart.yaml", "--generations", "x"], "Invalid value for '--generations'"),
    (["eval"], "Missing argument 'FIS'"),
])
def test_usage_errors_are_one_error_line_with_exit_2(repo, args, words):
    """click's usage errors (typer draws them in a box after a usage block) come out as every other error: one
    `error:` line naming the command, the closest name where there is one, exit code 2."""
    p = subprocess.run([sys.executable, "-m", "gfstool", *args], capture_output=True, text=True, cwd=repo)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], p.stderr
    assert "--help'" in lines[0]


@pytest.mark.parametrize("command", ["simulate", "tune"])
def test_a_fis_file_given_as_an_experiment_says_so(repo, command):
    """A FIS-only YAML (what `gfstool import` writes) given to simulate or tune: one line saying it is a FIS
    file and which commands take it (it said "case: unknown case 'fis'" at a line without case:)."""
    r = run(command, str(repo / "specs/cart_fis.yaml"))
    assert r.exit_code == 2, r.output
    assert r.output.startswith(f"error: {repo / 'specs/cart_fis.yaml'}:1: a FIS file, not an experiment"), r.output
    assert "gfstool eval, show, explain or check" in r.output and "unknown case" not in r.output


def test_reader_warnings_are_one_line_each(tmp_path):
    """A reader's FormatWarning in any command is one `warning:` line (not Python's two-line form showing the
    gfstool source line that raised it); --debug keeps Python's form."""
    fll = tmp_path / "locked.fll"
    fll.write_text("Engine: locked\nInputVariable: a\n  range: 0 1\n  term: L Triangle 0 0.5 1\n"
                   "OutputVariable: y\n  range: 0 1\n  lock-previous: true\n  defuzzifier: Centroid 101\n"
                   "  aggregation: Maximum\n  term: T Triangle 0 0.5 1\n"
                   "RuleBlock: r\n  conjunction: Minimum\n  implication: Minimum\n  activation: General\n"
                   "  rule: if a is L then y is T\n")
    p = subprocess.run([sys.executable, "-m", "gfstool", "export", str(fll), "--format", "fll"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stderr.splitlines() == [f"warning: {fll}:7: lock-previous: true is not supported: where no rule fires, "
                                     "the output takes its default, not its previous value"], p.stderr
    d = subprocess.run([sys.executable, "-m", "gfstool", "--debug", "export", str(fll), "--format", "fll"],
                       capture_output=True, text=True)
    assert "FormatWarning" in d.stderr
