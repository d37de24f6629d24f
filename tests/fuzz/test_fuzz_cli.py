"""The readers through the CLI (``gfstool import``, ``validate``, ``eval --csv``) as a user meets them: exit 0,
or a non-zero exit with ``error: <place>: ...`` on stderr, lines of at most ~1000 characters, no traceback and
no ``internal error``."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import fuzzlib
from gfstool.cli.main import app

CASES_PER_COMMAND = 60
runner = CliRunner()

COMMANDS = {  # command -> (reader whose inputs are fuzzed, argv given the file)
    "import": ("detect", lambda p: ["import", p]),
    "validate": ("yaml", lambda p: ["validate", p]),
    "eval-csv": ("csv", lambda p: ["eval", str(fuzzlib.CSV_FIS), "--csv", p]),
}


@pytest.fixture(scope="module", autouse=True)
def _warm():
    fuzzlib.warm_up()


def check_cli(argv: list[str], path: str) -> None:
    with fuzzlib.time_limit(fuzzlib.TIME_LIMIT), fuzzlib.memory_cap():
        r = runner.invoke(app, argv)
    err = r.stderr
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "Traceback" not in err and "internal error" not in err, err[:2000]
    if r.exit_code == 0:
        return
    lines = err.splitlines()
    assert lines and lines[0].startswith("error: "), err[:2000]
    assert all(len(line) <= 1100 for line in lines), max(map(len, lines))
    first = lines[0][len("error: "):]
    assert fuzzlib.check_message(first, path, fields=argv[0] != "import") is None, first[:500]


@pytest.mark.parametrize("command", list(COMMANDS))
@settings(max_examples=CASES_PER_COMMAND, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_cli_exits_with_one_line_naming_the_place(command, data, tmp_path_factory):
    reader_name, argv = COMMANDS[command]
    reader = fuzzlib.READERS[reader_name]
    blob = data.draw(fuzzlib.inputs(reader), label="input")
    path = tmp_path_factory.mktemp("cli") / f"case{reader.suffix}"
    path.write_bytes(blob)
    check_cli(argv(str(path)), str(path))


def test_long_input_line_is_cut_in_the_error(tmp_path):
    p = tmp_path / "long.fll"
    p.write_text("Engine: x\nInputVariable: " + "a " * 20000 + "\n")
    r = runner.invoke(app, ["import", str(p)])
    assert r.exit_code != 0
    assert r.stderr.startswith(f"error: {p}:2: ") and "more characters)" in r.stderr
    assert len(r.stderr) < 1100
