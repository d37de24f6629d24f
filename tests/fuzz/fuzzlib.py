"""The fuzzing harness shared by ``tests/fuzz/`` (CI budget) and ``scripts/fuzz_campaign.py`` (long campaign).

Readers under test (``READERS``): MATLAB ``.fis``, FLL, FCL, FML, JSON, the thesis notation, YAML specs (the
``gfstool validate`` path: every section of an experiment, or a FIS) and CSV point files (``gfstool eval
--csv``). Each takes a file on disk, as the CLI does, so that decoding and format detection are fuzzed too.

The oracle (``run_case``) says what one input did:

* ``ok``: it loaded into a valid spec; a FIS is then compiled and evaluated at its range corners and centre
  (and written to the spec YAML ``gfstool import`` writes, which must read back to the same FIS);
* ``error``: a ``GfsError`` whose every line names the place (``file:line: ...`` or ``file: field ...``);
* ``bug``: anything else: another exception (a traceback in the CLI), an error line without a place, more
  than ``TIME_LIMIT`` seconds (SIGALRM), or a MemoryError under the address-space cap of ``memory_cap``.

Inputs come from hypothesis strategies: ``mutated`` (byte-level mutations of the seed files: tests/corpus,
specs, examples, the Debian fuzzylite examples when installed) and ``structured`` (random valid FIS specs
exported to the format, random YAML trees, random CSV rows), each then optionally mutated.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import random
import re
import resource
import signal
import tempfile
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from hypothesis import strategies as st

from gfstool.errors import GfsError
from gfstool.spec.fis import FisSpec

REPO = Path(__file__).resolve().parents[2]
TIME_LIMIT = 5.0  # seconds per case (CPU is shared; a parse takes milliseconds)
MEMORY_EXTRA = 1 << 30  # address space a case may add to the process (bytes)

# ----------------------------------------------------------------------------------------------- readers


def _read_fis(fmt: str) -> Callable[[Path], Any]:
    def read(path: Path) -> Any:
        from gfstool import formats
        from gfstool.formats import notation
        from gfstool.files import read_text

        text = read_text(path)
        if fmt == "thesis":
            return notation.from_string(text, str(path))
        return formats.import_text(text, fmt, str(path))

    return read


def _read_detected(path: Path) -> Any:
    """``gfstool eval/import/show`` on a FIS file: detection by suffix and content, then the reader."""
    from gfstool.io import load_fis

    return load_fis(path).spec


def _read_yaml_spec(path: Path) -> Any:
    """``gfstool validate SPEC.yaml``: every section of an experiment (``case:``) or a FIS."""
    from gfstool.experiment import load_any

    obj = load_any(str(path))
    return getattr(obj, "spec", obj) if not hasattr(obj, "load_case") else obj


CSV_FIS = REPO / "specs" / "cart_fis.yaml"  # two inputs (x2, v2)


def _read_csv(path: Path) -> Any:
    """``gfstool eval FIS --csv POINTS``: the points of a CSV file, evaluated by a two-input FIS."""
    from gfstool.cli.eval_cmd import read_points
    from gfstool.fis import compile_fis, evaluate_with_info

    spec = _csv_fis()
    x, _ = read_points(str(path), len(spec.inputs), [v.name for v in spec.inputs],
                       [v.label or v.name for v in spec.inputs])
    y, _ = evaluate_with_info(compile_fis(spec), None, x)
    if x.shape[0] and not np.all(np.isfinite(y)):
        raise AssertionError(f"eval gave non-finite outputs for finite inputs {x[~np.isfinite(y).all(-1)][:3]}")
    return x


_CSV_SPEC: list[Any] = []


def _csv_fis():
    if not _CSV_SPEC:
        from gfstool.io import load_fis

        _CSV_SPEC.append(load_fis(CSV_FIS).spec)
    return _CSV_SPEC[0]


@dataclass(frozen=True)
class Reader:
    name: str
    read: Callable[[Path], Any]
    suffix: str
    seed_globs: tuple[str, ...]
    is_fis: bool = True


READERS: dict[str, Reader] = {r.name: r for r in (
    Reader("matlab", _read_fis("matlab"), ".fis", ("tests/corpus/*.fis", "@fuzzylite/*.fis")),
    Reader("fll", _read_fis("fll"), ".fll", ("tests/corpus/*.fll", "@fuzzylite/*.fll")),
    Reader("fcl", _read_fis("fcl"), ".fcl", ("tests/corpus/*.fcl", "@fuzzylite/*.fcl")),
    Reader("fml", _read_fis("fml"), ".fml", ("tests/corpus/*.fml", "@fuzzylite/*.fml")),
    Reader("json", _read_fis("json"), ".json", ("tests/corpus/*.json",)),
    Reader("thesis", _read_fis("thesis"), ".fis", ("@thesis",)),
    Reader("detect", _read_detected, ".fis", ("tests/corpus/*.f*", "tests/corpus/*.json", "@thesis")),
    Reader("yaml", _read_yaml_spec, ".yaml", ("specs/*.yaml", "examples/*.yaml"), is_fis=False),
    Reader("csv", _read_csv, ".csv", ("@csv", "@fuzzylite/*.fld"), is_fis=False),
)}

FUZZYLITE_EXAMPLES = "/usr/share/doc/fuzzylite/examples"


def _fuzzylite_files(ext: str) -> list[Path]:
    """Files of the Debian ``fuzzylite`` package's examples with suffix ``ext`` (none when not installed)."""
    roots = [Path(p) for p in (FUZZYLITE_EXAMPLES, "/usr/share/fuzzylite/examples") if Path(p).is_dir()]
    out: list[Path] = []
    for root in roots:
        out += sorted(root.rglob(f"*{ext}"))
    return out


def _thesis_seeds() -> list[bytes]:
    from gfstool.formats import notation
    from gfstool.io import load_fis

    out = []
    for name in ("fan.yaml", "cart_fis.yaml"):
        spec = load_fis(REPO / "specs" / name).spec
        out.append(notation.to_string(spec).encode())
        out.append(notation.to_file_text(spec).encode())
    return out


def _csv_seeds() -> list[bytes]:
    rows = ["x2,v2", "0,0", "50.5,-1.25", "101,6", "1e-3,  2", "99.9,0.2792"]
    return ["\n".join(rows).encode() + b"\n", "\n".join(rows[1:]).encode(), b"x2,v2\n-10,-10\n200,20\n"]


def seeds(reader: Reader, limit_bytes: int = 200_000) -> list[bytes]:
    """The seed files of a reader (bytes), deterministic order; the fuzzylite examples only when installed."""
    out: list[bytes] = []
    for pattern in reader.seed_globs:
        if pattern == "@thesis":
            out += _thesis_seeds()
        elif pattern == "@csv":
            out += _csv_seeds()
        elif pattern.startswith("@fuzzylite/"):
            out += [p.read_bytes() for p in _fuzzylite_files(pattern.split("*", 1)[1])]
        else:
            out += [Path(p).read_bytes() for p in sorted(glob.glob(str(REPO / pattern)))]
    return [b for b in out if len(b) <= limit_bytes]


# ------------------------------------------------------------------------------------------------ oracle
class CaseTimeout(BaseException):
    """A case ran past TIME_LIMIT (BaseException: a reader's ``except Exception`` must not swallow it)."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise CaseTimeout after ``seconds`` of CPU time (ITIMER_PROF: a busy shared machine that deschedules
    the process does not count). Code in C sees the signal when it returns; the campaign's watchdog ends a
    worker that never returns."""
    def on_alarm(signum, frame):  # noqa: ARG001
        raise CaseTimeout(f"over {seconds} s of CPU time")

    old = signal.signal(signal.SIGPROF, on_alarm)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old)


def _vm_size() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


@contextlib.contextmanager
def memory_cap(extra: int = MEMORY_EXTRA) -> Iterator[None]:
    """Cap the address space at its current size + ``extra`` (RLIMIT_AS), so that an allocation beyond it
    raises MemoryError instead of swapping the machine; the previous limit is restored afterwards."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _vm_size() + extra
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@dataclass
class Outcome:
    kind: str  # ok | error | bug
    detail: str = ""

    def signature(self) -> str:
        """What identifies a bug across inputs: its class and the first line, numbers and quotes blanked."""
        first = self.detail.splitlines()[0] if self.detail else ""
        return re.sub(r"'[^']*'|\"[^\"]*\"|\d+(\.\d+)?", "#", first)[:200]


def _bug(exc: BaseException) -> Outcome:
    tb = traceback.extract_tb(exc.__traceback__)
    where = next((f"{Path(f.filename).name}:{f.lineno} in {f.name}" for f in reversed(tb)
                  if "gfstool" in f.filename), tb[-1].name if tb else "?")
    return Outcome("bug", f"{type(exc).__name__} at {where}: {str(exc)[:300]}")


_PLACE = r"(:\d+)?: \S"
_FIELD = re.compile(r"^[A-Za-z_][\w\-]*(\[\d+\]|\.[\w\-]+)*(: | \()")


def check_message(msg: str, source: str, fields: bool = False) -> str | None:
    """None when ``msg`` names the place, else why not: its first line starts ``source:line: `` or
    ``source: `` (or, with ``fields``, a field path such as ``pid.static: ``); every further line does the
    same or is indented (an excerpt with a caret, under the line it explains)."""
    lines = msg.splitlines()
    if not lines or not msg.strip():
        return "empty error message"
    for k, line in enumerate(lines):
        if k and line[:1] in (" ", "\t"):
            continue
        if line.startswith(source) and re.match(_PLACE, line[len(source):]):
            continue
        if fields and _FIELD.match(line):
            continue
        return f"error line without a place: {line[:200]!r}"
    return None


def _check_fis(spec: Any, round_trip: bool = True) -> None:
    """A loaded FIS compiles, evaluates to finite outputs at its range corners and centre (unless a number
    in it is so large that the output may overflow, |v| > 1e100), and (``round_trip``) the spec YAML
    ``gfstool import`` writes for it reads back to the same FIS."""
    from gfstool.errors import ExportError
    from gfstool.fis import compile_fis, evaluate
    from gfstool.formats import normalize
    from gfstool.formats._common import flat_rules
    from gfstool.io import fis_from_yaml, fis_to_yaml

    c = compile_fis(spec)
    lo = np.array([v.range[0] for v in spec.inputs])
    hi = np.array([v.range[1] for v in spec.inputs])
    x = np.stack([lo, hi, 0.5 * (lo + hi)])
    y = evaluate(c, None, x)
    # a function term's formula may be undefined at a corner (fuzzylite's approximation: sin(x)/x at x = 0): NaN
    if not np.all(np.isfinite(y)) and _largest(spec) <= 1e100 and not (c.in_funcs or c.out_funcs):
        raise AssertionError(f"non-finite output {y.tolist()} at {x.tolist()}")
    if not round_trip:
        return
    back = fis_from_yaml(fis_to_yaml(spec), "<import>")
    try:
        flat = flat_rules(spec)
    except ExportError:  # chained outputs (a rule reads an output) have no flat interchange form
        flat = None
    if not flat:  # a grid of only 'none' cells (valid: always the defaults) is written as it is
        if back != spec:
            raise AssertionError("the imported spec YAML does not read back to the same FIS")
    elif _rule_set(normalize(back)) != _rule_set(normalize(spec)):  # the YAML may write the rules as a grid
        raise AssertionError("the imported spec YAML does not read back to the same FIS")


def _largest(spec: Any) -> float:
    """The largest magnitude among the spec's ranges, parameters and defaults."""
    vals = [abs(x) for v in spec.inputs + spec.outputs for x in (*v.range, *(p for t in v.terms for p in t.params),
                                                                 v.default or 0.0)]
    return max(vals, default=0.0)


def _rule_set(spec: Any) -> tuple:
    """A normalized spec with its rules as a sorted list (a grid lists them in cell order)."""
    data = spec.model_dump()
    rules = sorted(data.pop("rules"), key=lambda r: json.dumps(r, sort_keys=True))
    return data, rules  # compared with == (so -0.0 == 0)


def run_case(reader: Reader, data: bytes, workdir: str | os.PathLike[str], time_s: float = TIME_LIMIT,
             round_trip: bool = True) -> Outcome:
    """Write ``data`` to a file and read it with ``reader``; classify what happened (see the module doc).
    ``round_trip``: also check the import YAML (pure-Python YAML, most of a case's time)."""
    path = Path(workdir) / f"case{reader.suffix}"
    path.write_bytes(data)
    stage = "read"
    try:
        with time_limit(time_s):
            obj = reader.read(path)
            stage = "check"  # a loaded FIS may still be refused by the evaluator (SpecError naming a field)
            if reader.is_fis:
                _check_fis(obj, round_trip)
            elif reader.name == "yaml":
                fis = obj if isinstance(obj, FisSpec) else obj.fis() if hasattr(obj, "fis") else None
                if fis is not None:
                    _check_fis(fis, round_trip)
    except CaseTimeout as exc:
        return Outcome("bug", f"hang: {exc}")
    except GfsError as exc:
        why = check_message(str(exc), str(path), fields=reader.name == "yaml" or stage == "check")
        return Outcome("bug", f"{type(exc).__name__}: {why}") if why else Outcome("error", str(exc))
    except (Exception, RecursionError, MemoryError) as exc:  # noqa: BLE001 - every other exception is a bug
        return _bug(exc)
    return Outcome("ok")


@contextlib.contextmanager
def workdir() -> Iterator[str]:
    with tempfile.TemporaryDirectory(prefix="gfsfuzz-") as d:
        yield d


def warm_up() -> None:
    """Import and JIT-compile what the readers use, so that no case pays for it inside its time limit."""
    with workdir() as d:
        for r in READERS.values():
            for s in seeds(r)[:1]:
                run_case(r, s, d, time_s=600)


# -------------------------------------------------------------------------------------------- mutations
INTERESTING_NUMBERS = ("0", "-0", "1", "-1", "0.5", "1e308", "1e309", "-1e309", "1e-320", "nan", "NaN", "inf",
                       "-inf", "Infinity", "1000000000", "999999999999999999999999", "2147483648", "-2147483649",
                       "100001", "100002", "10", "11", "1.5", "0x10", "1_0", "+", "-", ".", "1e", "--1", "٣")
TOKENS = ("\n", "\r\n", "\r", "\t", " ", "\x00", "\x0b", "\ufeff", "é", "\u202e", "💥", "'", '"', "(", ")", "[", "]",
          "{", "}", "<", ">", "/", "\\", ":", ";", ",", ".", "..", "=", ":=", "|", "#", "%", "*", "&", "&amp;",
          "<!--", "-->", "(*", "*)", "/*", "*/", "//", "<![CDATA[", "]]>", "<!ENTITY a 'b'>", "&a;", "---", "...",
          "- ", ": ", "? ", "!!python/object:os.system", "!!binary", "&x", "*x", "<<: *x", "~", "null", "true",
          "false", "if", "then", "and", "or", "not", "is", "with", "any", "none", "IF", "THEN", "AND", "OR", "NOT",
          "IS", "WITH", "RULE", "TERM", "END_VAR", "END_FUZZIFY", "END_DEFUZZIFY", "END_RULEBLOCK",
          "END_FUNCTION_BLOCK", "RANGE", "METHOD", "DEFAULT", "NC", "[System]", "[Input1]", "[Output1]", "[Rules]",
          "[Input9]", "NumMFs=", "NumInputs=", "MF1=", "term:", "rule:", "range:", "Engine:", "InputVariable:",
          "OutputVariable:", "RuleBlock:", "gfstool: resolution=100001", "gfstool: ", "shoulders=", "default.",
          "resolution", "exact_centroid", "clip_inputs", "inputs", "outputs", "rules", "grid", "terms", "params",
          "name", "case", "fis", "ga", "plant", "sim", "genome", "tri", "trap", "gauss", "gbell", "sigmoid",
          "constant", "linear", "trimf", "trapmf", "Triangle", "Trapezoid", "Linear", "fuzzyTerm", "fuzzyVariable",
          "__import__", "lambda", "1/0", "x**1e9", "exp(1e4)", "sqrt(-1)", "log(0)", "a" * 300, "(" * 200,
          "[" * 200, "{" * 200) + INTERESTING_NUMBERS

_NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _int(draw, lo: int, hi: int) -> int:
    """An integer in [lo, hi] from a hypothesis ``draw`` or a ``random.Random`` (the campaign's extra mutants)."""
    return draw.randint(lo, hi) if isinstance(draw, random.Random) else draw(st.integers(lo, hi))


def _pick(draw, seq):
    seq = list(seq)
    return draw.choice(seq) if isinstance(draw, random.Random) else draw(st.sampled_from(seq))


def _bytes(draw, lo: int, hi: int) -> bytes:
    if isinstance(draw, random.Random):
        return draw.randbytes(draw.randint(lo, hi))
    return draw(st.binary(min_size=lo, max_size=hi))


def _pos(draw, data: bytearray) -> int:
    return _int(draw, 0, len(data))


def _lines(data: bytearray) -> list[bytes]:
    return bytes(data).split(b"\n")


def _m_flip(draw, data):
    if data:
        i = _int(draw, 0, len(data) - 1)
        data[i] = _int(draw, 0, 255)
    return data


def _m_delete(draw, data):
    i = _pos(draw, data)
    j = min(len(data), i + _int(draw, 1, 64))
    del data[i:j]
    return data


def _m_insert_bytes(draw, data):
    i = _pos(draw, data)
    data[i:i] = _bytes(draw, 1, 16)
    return data


def _m_insert_token(draw, data):
    i = _pos(draw, data)
    data[i:i] = _pick(draw, TOKENS).encode("utf-8", "surrogatepass")
    return data


def _m_number(draw, data):
    nums = list(_NUMBER.finditer(bytes(data)))
    if not nums:
        return _m_insert_token(draw, data)
    m = _pick(draw, nums)
    data[m.start():m.end()] = _pick(draw, INTERESTING_NUMBERS).encode()
    return data


def _m_line(draw, data):
    lines = _lines(data)
    i = _int(draw, 0, len(lines) - 1)
    op = _pick(draw, ("dup", "del", "swap", "repeat"))
    if op == "dup":
        lines.insert(i, lines[i])
    elif op == "del":
        del lines[i]
    elif op == "swap":
        j = _int(draw, 0, len(lines) - 1)
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines[i:i + 1] = [lines[i]] * _int(draw, 2, 2000)
    return bytearray(b"\n".join(lines))


def _m_truncate(draw, data):
    return data[:_pos(draw, data)]


def _m_splice(draw, data):
    """Copy a span of the input elsewhere (structure-preserving: sections, terms, rules get duplicated)."""
    if not data:
        return data
    i = _int(draw, 0, len(data) - 1)
    j = min(len(data), i + _int(draw, 1, 400))
    k = _pos(draw, data)
    data[k:k] = data[i:j]
    return data


def _m_flood(draw, data):
    """A token repeated 1000-20000 times (whitespace, openers, separators): finds superlinear parsing."""
    i = _pos(draw, data)
    tok = _pick(draw, ((" ", "\t", "\n", "(*", "/*", "<!--", "(", "[", "{", ",", "1,", "a ", "and ", "- ",
                                "#", "'", "\"", "if ", "then ", "is ", "0 ")))
    data[i:i] = tok.encode() * _int(draw, 1000, 20000)
    return data


MUTATORS = (_m_flood, _m_flip, _m_delete, _m_insert_bytes, _m_insert_token, _m_insert_token, _m_number, _m_number,
            _m_line, _m_truncate, _m_splice)


def mutate_with(draw, data: bytes, max_ops: int = 6) -> bytes:
    """1..max_ops byte-level mutations; ``draw`` is a hypothesis draw or a ``random.Random``."""
    buf = bytearray(data)
    for _ in range(_int(draw, 1, max_ops)):
        buf = _pick(draw, MUTATORS)(draw, buf)
    return bytes(buf)


@st.composite
def mutate(draw, data: bytes, max_ops: int = 6) -> bytes:
    return mutate_with(draw, data, max_ops)


@st.composite
def mutated(draw, reader: Reader) -> bytes:
    """A seed file of ``reader`` with 1-6 byte-level mutations."""
    return draw(mutate(draw(st.sampled_from(seeds(reader)))))


# ------------------------------------------------------------------------------------ structured inputs
_WEIRD_NAMES = ("a", "_", "x" * 200, "é", "in put", "1x", "if", "then", "and", "not", "any", "none", "IS", "'q'",
                "a'b", 'a"b', "a:b", "a,b", "a]b", "a\\b", "a*/b", "a\nb", "", "__class__", "Off", "True", "null")


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    out = [path]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _leaves(v, path + (i,))
    return out


def _get(node: Any, path: tuple) -> Any:
    for p in path:
        node = node[p]
    return node


_VALUES = st.one_of(
    st.sampled_from([None, True, False, 0, -1, 1, 2, 10**9, 10**30, -(10**9), 0.5, 1e308, float("nan"),
                     float("inf"), -float("inf"), "", "x", "nan", "inf", "1e309", "none", "any", [], {}, [0], [1, 2],
                     [[1, 2]], {"a": 1}, 100001, 100002, 11, 10, "sugeno", "mamdani", "ode", "cart", "f4", "zoh",
                     "1/0", "x**1e9", "exp(1e4)", "log(0)", "sqrt(-1)", "__import__('os')", "x.__class__"]),
    st.sampled_from(_WEIRD_NAMES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.text(max_size=12),
)


@st.composite
def tree_mutation(draw, data: Any, max_ops: int = 4) -> Any:
    """A YAML/JSON data tree with 1-4 structural mutations: a value replaced (any type, extreme numbers,
    weird names), a key deleted, a key added, a list element duplicated or deleted."""
    data = json.loads(json.dumps(data, default=str))  # deep copy, plain types
    for _ in range(draw(st.integers(1, max_ops))):
        paths = _leaves(data)
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(("set", "set", "set", "del", "add", "dup")))
        if not path:
            if op == "set":
                data = draw(_VALUES)
            continue
        parent, key = _get(data, path[:-1]), path[-1]
        if op == "set":
            parent[key] = draw(_VALUES)
        elif op == "del":
            del parent[key]
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(_WEIRD_NAMES + ("fis", "rules", "grid", "default", "resolution")))] = draw(_VALUES)
        elif op == "dup" and isinstance(parent, list):
            parent.insert(key, json.loads(json.dumps(parent[key])))
        if not isinstance(data, (dict, list)):
            break
    return data


def _yaml_dump(data: Any) -> bytes:
    import yaml

    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=200).encode()


def _json_dump(data: Any) -> bytes:
    return json.dumps(data, allow_nan=True).encode()


@st.composite
def random_fis_spec(draw):
    """A random valid FisSpec (tests/strategies.py) or one of the bundled examples."""
    from strategies import fis_specs

    return draw(fis_specs())


def _export(spec, fmt: str, draw) -> bytes | None:
    from gfstool import formats
    from gfstool.formats import notation
    from gfstool.errors import ExportError

    try:
        if fmt == "thesis":
            return (notation.to_file_text(spec) if draw(st.booleans()) else notation.to_string(spec)).encode()
        if fmt == "fcl":
            return formats.export(spec, "fcl", dialect=draw(st.sampled_from(("iec", "fuzzylite")))).encode()
        return formats.export(spec, fmt).encode()
    except ExportError:
        return None


@st.composite
def structured(draw, reader: Reader) -> bytes:
    """Structure-aware inputs: a random valid FIS written in the reader's format (or a random YAML / JSON
    tree, or random CSV rows), then possibly mutated at the tree or token level."""
    name = reader.name
    if name == "csv":
        return draw(csv_files())
    if name == "yaml":
        import yaml

        seed = yaml.safe_load(draw(st.sampled_from(seeds(reader))).decode())
        return _yaml_dump(draw(tree_mutation(seed)))
    fmt = draw(st.sampled_from(("matlab", "fll", "fcl", "fml", "json", "thesis"))) if name == "detect" else name
    spec = draw(random_fis_spec())
    if fmt in ("json",) and draw(st.booleans()):
        data = json.loads(json.dumps(spec.model_dump(mode="json", by_alias=True)))
        return _json_dump(draw(tree_mutation(data)))
    text = _export(spec, fmt, draw)
    if text is None:
        text = draw(st.sampled_from(seeds(reader)))
    if draw(st.integers(0, 3)) == 0:
        return text
    return draw(mutate(text, max_ops=3))


_NUM = st.floats(-1e6, 1e6).map(repr) | st.integers(-1000, 1000).map(str)
_CELL = st.one_of(_NUM, _NUM, _NUM, st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(-10**20, 10**20).map(str),
                  st.sampled_from(("", " ", "nan", "inf", "-inf", "1e309", "x2", "v2", "1,5", '"1"', "1;2", "0x1",
                                   " 1 ", "1_000", "\u0663")),
                  st.text(max_size=6))


@st.composite
def csv_files(draw) -> bytes:
    """CSV point files: an optional header (right, wrong, partial), rows of cells (mostly two numbers)."""
    head = draw(st.sampled_from((None, None, "x2,v2", "x2,v2", "v2,x2", "x2", "x2,v2,u", "a,b", " x2 , v2 ",
                                 "\ufeffx2,v2", '"x2","v2"')))
    good = st.lists(_NUM, min_size=2, max_size=2)
    row = good if draw(st.booleans()) else good | st.lists(_CELL, min_size=0, max_size=4)  # half: all rows valid
    rows = draw(st.lists(row, max_size=12))
    sep = draw(st.sampled_from((",", ",", ",", ";", "\t", ", ")))
    lines = ([head] if head else []) + [sep.join(r) for r in rows]
    return ("\n".join(lines) + draw(st.sampled_from(("", "\n", "\r\n", "\n\n")))).encode("utf-8", "surrogatepass")


def inputs(reader: Reader) -> st.SearchStrategy[bytes]:
    """Everything fuzzed for ``reader``: mutated seed files and structured inputs, half and half."""
    return st.one_of(mutated(reader), structured(reader))


def signature_counts(outcomes: list[tuple[str, Outcome]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for _, o in outcomes:
        if o.kind == "bug":
            out[o.signature()] = out.get(o.signature(), 0) + 1
    return out


__all__ = ["READERS", "Reader", "Outcome", "run_case", "inputs", "mutated", "structured", "seeds", "workdir",
           "warm_up", "memory_cap", "time_limit", "check_message", "TIME_LIMIT"]
