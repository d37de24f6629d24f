"""Kill-and-fault campaign for run directories (issue 15 item 4): SIGKILL `gfstool tune` at random moments and
resume every run to the identical best.fis and history.

Each trial starts a fresh tune and kills it once: either from outside at a random moment (a random generation,
then a random fraction of a generation's time, so kills land in evaluation and in every file write alike), or
from inside at an exact place of a random checkpoint write (``tests/runproc.py`` FAULTS: the temp file torn,
the temp file whole before any rename, checkpoint.json already renamed to checkpoint.prev.json but the new one not
yet in its place). Some trials also kill the
first resume, and some damage checkpoint.json on disk before resuming (truncated at a random byte, or one random
byte changed), which the checksum must catch, the run resuming from checkpoint.prev.json. A resume starts right
after the kill, while orphaned workers of the killed tune may still run: the lock must already be free.

    python scripts/kill_campaign.py                                  # 20 trials, local executor, the toy case
    python scripts/kill_campaign.py --executor process --workers 2
    python scripts/kill_campaign.py --executor dask-local --workers 2
    python scripts/kill_campaign.py --spec examples/dc_motor.yaml --generations 8 --kills 6

Prints one line per trial and a summary (``--markdown`` for docs/reliability.md); exit code 1 if any
trial lost anything (a result differing from the uninterrupted run, a resume that failed, a temp file left).
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests"), str(REPO)]

import runproc  # noqa: E402

TOY = "case: toy\nname: toy\nsleep: {sleep}\nga:\n  seed: {seed}\n  termination: {{generations: {gens}}}\n"


LINGERED = [0]  # runs whose output pipes stayed open after the process ended (orphaned workers)


def _run(args: list, timeout: float = 300.0, **kw) -> tuple[int, str, str]:
    p = runproc.cli(*args, **kw)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        if p.poll() is None:
            raise
        LINGERED[0] += 1  # the tune died but processes of its session still hold its pipes
        runproc.reap(p)
        out, err = p.communicate()
    finally:
        runproc.reap(p)
    return p.returncode, out, err


def _kill_at_random(args: list, out: Path, rng: random.Random, gens: int, t_gen: float, procs: list) -> str | None:
    """Start ``args``, SIGKILL it after a random generation plus a random fraction of a generation's time; what
    was done, or None when the process had ended first. Its session is reaped later (``procs``): the resume
    starts while orphaned workers may still run."""
    p = runproc.cli(*args)
    procs.append(p)
    g = rng.randint(max(1, runproc.generation(out) + 1), gens - 1)
    runproc.wait_for_generation(out, g, p, timeout=600)
    dt = rng.uniform(0.0, t_gen)
    time.sleep(dt)
    p.send_signal(signal.SIGKILL)
    return f"after gen {g} + {1e3 * dt:.0f} ms" if p.wait(30) == -signal.SIGKILL else None


def _damage(ckpt: Path, rng: random.Random) -> str:
    data = bytearray(ckpt.read_bytes())
    if rng.random() < 0.5:
        cut = rng.randrange(0, len(data))
        ckpt.write_bytes(bytes(data[:cut]))
        return f"truncated at byte {cut}/{len(data)}"
    i = rng.randrange(0, len(data))
    data[i] = (data[i] + rng.randrange(1, 256)) % 256
    ckpt.write_bytes(bytes(data))
    return f"byte {i}/{len(data)} changed"


def trial(k: int, spec: Path, ref: Path, work: Path, extra: list, rng: random.Random, gens: int, t_gen: float,
          counts: Counter, p_resume_kill: float = 0.3, p_damage: float = 0.25) -> bool:
    out = work / f"t{k:02d}"
    tune = ["tune", spec, "--out", out, *extra]
    what: list[str] = []
    procs: list = []
    try:
        return _trial(k, out, tune, ref, rng, gens, t_gen, counts, what, procs, p_resume_kill, p_damage)
    finally:
        for p in procs:
            runproc.reap(p)


def _trial(k, out, tune, ref, rng, gens, t_gen, counts, what, procs, p_resume_kill, p_damage) -> bool:
    mode = rng.choice(["outside", "outside", "outside"] + sorted(runproc.FAULTS))
    if mode == "outside":
        when = _kill_at_random(tune, out, rng, gens, t_gen, procs)
        if when is None:
            print(f"trial {k}: the tune ended before its kill")
            return False
        what.append(f"SIGKILL {when}")
    else:
        n = rng.randint(1, gens - 1)
        code, _, err = _run(tune, fault=mode, kill_at=n)
        if code != -signal.SIGKILL:
            print(f"trial {k}: the {mode} fault did not fire (exit {code}): {err.strip()[-300:]}")
            return False
        what.append(f"SIGKILL inside checkpoint write {n} ({mode})")
    counts["kills"] += 1
    counts[f"kill: {mode}"] += 1
    if rng.random() < p_resume_kill and runproc.generation(out) < gens - 1:  # kill the resume as well
        when = _kill_at_random(["tune", "--resume", out], out, rng, gens, t_gen, procs)
        if when is not None:
            what.append(f"resume SIGKILLed {when}")
            counts["kills"] += 1
            counts["kill: outside (a resume)"] += 1
    if rng.random() < p_damage and (out / "checkpoint.prev.json").exists() and (out / "checkpoint.json").exists():
        what.append(f"checkpoint.json {_damage(out / 'checkpoint.json', rng)}")
        counts["damaged checkpoints"] += 1
    started = (out / "checkpoint.json").exists() or (out / "checkpoint.prev.json").exists()
    gap = (out / "checkpoint.prev.json").exists() and not (out / "checkpoint.json").exists()  # between renames
    code, _, err = _run(["tune", "--resume", out])
    notes = [line for line in err.splitlines() if line.startswith("note:")]
    ok = code == 0
    ok = ok and (out / "best.fis").read_text() == (ref / "best.fis").read_text()
    ok = ok and runproc.history_rows(out) == runproc.history_rows(ref)
    ok = ok and json.loads((out / "run.json").read_text())["status"] == "finished"
    ok = ok and not list(out.glob(".*.tmp"))
    if any("checkpoint.json" in w for w in what):
        ok = ok and len(notes) == 1 and "resuming from the previous good checkpoint" in notes[0]
        counts["damage detected"] += int(len(notes) == 1)
    elif gap:
        ok = ok and len(notes) == 1 and "resuming from the previous good checkpoint" in notes[0]
    elif not started:  # killed before its first whole generation: the resume starts over
        ok = ok and len(notes) == 1 and "starting it over" in notes[0]
        counts["restarted from generation 0"] += 1
    elif notes:
        ok = False  # a fallback nobody asked for
    counts["identical" if ok else "LOST"] += 1
    print(f"trial {k:2d}: {'identical' if ok else 'DIFFERENT/FAILED'}: {'; '.join(what)}"
          + (f" -> {notes[0][6:120]}..." if notes else "") + ("" if ok else f"\n{err.strip()[-600:]}"), flush=True)
    if ok:
        shutil.rmtree(out, ignore_errors=True)
    return ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=20, help="trials (each kills the tune at least once)")
    ap.add_argument("--executor", default="local", choices=["local", "process", "dask-local"])
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--spec", default=None, help="a spec to tune (default: the toy case of tests/toycase.py)")
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--seed", type=int, default=3, help="the GA's seed")
    ap.add_argument("--rng", type=int, default=2026, help="the campaign's own seed (kill moments, faults)")
    ap.add_argument("--resume-kill", type=float, default=0.3, help="probability of killing the first resume too")
    ap.add_argument("--damage", type=float, default=0.25, help="probability of damaging checkpoint.json on disk")
    ap.add_argument("--work", default=None, help="directory for the runs (default: a temporary one)")
    ap.add_argument("--markdown", action="store_true", help="print the summary as a markdown table row")
    a = ap.parse_args(argv)
    rng = random.Random(a.rng)
    work = Path(a.work or tempfile.mkdtemp(prefix="kill-campaign-"))
    work.mkdir(parents=True, exist_ok=True)
    if a.spec is None:
        spec = work / "toy.yaml"
        spec.write_text(TOY.format(sleep=0.03, seed=a.seed, gens=a.generations))
        label = f"toy case, {a.generations} generations"
    else:
        spec = Path(a.spec).resolve()
        label = f"{Path(a.spec).name}, {a.generations} generations"
    extra = ["--generations", a.generations, "--seed", a.seed] if a.spec else []
    extra += ["--executor", a.executor] + (["--workers", a.workers] if a.workers else [])
    ref = work / "reference"
    t0 = time.time()
    code, _, err = _run(["tune", spec, "--out", ref, *extra])
    if code != 0:
        print(f"the reference run failed: {err.strip()[-600:]}")
        return 1
    elapsed = [float(line.split(",")[6]) for line in (ref / "history.csv").read_text().splitlines()[1:]]
    t_gen = statistics.median(b - a for a, b in zip(elapsed, elapsed[1:]))
    print(f"reference: {label}, executor {a.executor} x {a.workers or 1}, {time.time() - t0:.1f} s, "
          f"{1e3 * t_gen:.0f} ms per generation", flush=True)
    counts: Counter = Counter()
    for k in range(a.kills):
        trial(k, spec, ref, work, extra, rng, a.generations, t_gen, counts, a.resume_kill, a.damage)
    wall = time.time() - t0
    kinds = ", ".join(f"{n} {k[6:]}" for k, n in sorted(counts.items()) if k.startswith("kill: "))
    print(f"\n{label}, {a.executor} x {a.workers or 1}: {a.kills} trials, {counts['kills']} SIGKILLs ({kinds}), "
          f"{counts['damaged checkpoints']} damaged checkpoints ({counts['damage detected']} detected), "
          f"{counts['restarted from generation 0']} killed before a first checkpoint (started over), "
          f"{counts['identical']} identical, {counts['LOST']} lost, {LINGERED[0]} runs whose orphans outlived "
          f"them by {300} s, {wall:.0f} s")
    if a.markdown:
        print(f"| {label} | {a.executor} x {a.workers or 1} | {a.kills} | {counts['kills']} ({kinds}) | "
              f"{counts['damaged checkpoints']} / {counts['damage detected']} | {counts['identical']} | "
              f"{counts['LOST']} | {wall:.0f} s |")
    if not a.work and not counts["LOST"]:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if counts["LOST"] else 0


if __name__ == "__main__":
    sys.exit(main())
