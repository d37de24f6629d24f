"""Regenerate the conformance corpus's Octave goldens and the per-file table in docs/formats.md.

    python tests/corpus/make_conformance.py            # Octave goldens (one octave process) + docs table
    python tests/corpus/make_conformance.py --docs     # the docs table only (no Octave)

Why goldens: Octave's ``evalfis`` runs about 85 evaluations per second (formats-notes), so evaluating every
``.fis`` file of the corpus at its fuzzylite table's 1024 rows would take minutes per test run. The script
evaluates every ``OCTAVE_STRIDE``-th row of the ``.fld`` inputs (every corpus ``.fis`` file Octave reads,
whether or not gfstool reads it yet) in a single Octave process, with ``evalfis(x, fis, 201)`` (201 = the
resolution gfstool gives a ``.fis`` file), and stores ``tests/corpus/octave/<key>.csv`` with the file's
content hash in the first line; the test refuses a golden whose hash does not match the installed file.
A file Octave refuses gets ``<key>.err`` with Octave's message.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1]))

import conformance as C  # noqa: E402

OCTAVE_POINTS = 201

SCRIPT = r"""pkg load fuzzy-logic-toolkit
jobs = strsplit(fileread(getenv('GFS_JOBS')), "\n");
for k = 1:numel(jobs)
  job = strtrim(jobs{k});
  if isempty(job), continue; end
  parts = strsplit(job, "\t");
  try
    fis = readfis(parts{1});
    X = load(parts{2});
    Y = evalfis(X, fis, %d);
    fid = fopen(parts{3}, 'w');
    fprintf(fid, [repmat('%%.17g ', 1, columns(Y)) '\n'], Y');
    fclose(fid);
  catch err
    fid = fopen([parts{3} '.err'], 'w');
    fprintf(fid, '%%s\n', strrep(err.message, "\n", ' '));
    fclose(fid);
  end
end
"""


def octave_inputs(path: Path) -> np.ndarray | None:
    fld = C.fld_of(path)
    if fld is None:
        return None
    head, table = C.read_fld(fld)
    n_in = C.n_inputs_of_fis(path)
    return table[::C.OCTAVE_STRIDE, :n_in]


def make_octave_goldens() -> None:
    C.OCTAVE_GOLDEN.mkdir(exist_ok=True)
    for old in C.OCTAVE_GOLDEN.iterdir():
        old.unlink()
    files = [p for p in C.corpus_files() if p.suffix == ".fis"]
    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for k, path in enumerate(files):
            x = octave_inputs(path)
            if x is None:
                continue
            xin = Path(tmp) / f"x{k}.txt"
            np.savetxt(xin, x, fmt="%.17g")
            jobs.append((path, xin, Path(tmp) / f"y{k}.txt"))
        (Path(tmp) / "jobs.txt").write_text("".join(f"{p}\t{x}\t{y}\n" for p, x, y in jobs))
        script = Path(tmp) / "run.m"
        script.write_text(SCRIPT % OCTAVE_POINTS)
        env = dict(os.environ, GFS_JOBS=str(Path(tmp) / "jobs.txt"))
        subprocess.run(["octave-cli", "-q", "--no-gui", str(script)], env=env, check=True, timeout=3600)
        for path, xin, yout in jobs:
            golden = C.octave_golden(path)
            head = f"# sha256[:16]={C.digest(path)} evalfis(x, fis, {OCTAVE_POINTS}) at every {C.OCTAVE_STRIDE}th .fld row\n"
            err = Path(str(yout) + ".err")
            if err.exists():
                golden.with_suffix(".err").write_text(head + err.read_text())
                continue
            x, y = np.loadtxt(xin, ndmin=2), np.loadtxt(yout, ndmin=2)
            rows = "\n".join(" ".join(repr(float(v)) for v in r) for r in np.hstack([x, y]))
            golden.write_text(head + rows + "\n")
            print(f"{C.key(path)}: {len(x)} rows")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", action="store_true", help="only rewrite the docs table")
    args = ap.parse_args()
    if not args.docs:
        make_octave_goldens()
    C.write_docs_table(HERE.parents[1] / "docs" / "formats.md")


if __name__ == "__main__":
    main()
