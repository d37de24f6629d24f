"""Long fuzzing campaign over every reader gfstool has (see tests/fuzz/fuzzlib.py for readers and oracle).

    nice -n 19 python scripts/fuzz_campaign.py --cases 12500 --out /tmp/fuzz-campaign   # 10^5 cases in all

Each reader runs in worker subprocesses (one at a time) with the address space capped (RLIMIT_AS: the size
after warm-up + ``--memory-mb``), a CPU-time limit per case (``--case-seconds``, SIGPROF) and a watchdog in this parent
that kills a worker showing no progress for ``--stall-seconds`` (a hang in C code that SIGALRM cannot
interrupt) and records the input it was on. Inputs come from hypothesis (``fuzzlib.inputs``: mutated seed
files and structured inputs), each followed by ``--extra`` cheap random mutants of it, in batches of
``--batch`` cases, each batch with its own hypothesis seed. The
import-YAML round trip (pure-Python YAML, most of a case's time) is checked on every fifth case.

Readers can run side by side in separate invocations (``--readers a,b --out D1`` ...), then
``--merge D1 D2 ... --out D`` combines their summaries.

Writes ``OUT/summary.json`` (per reader: cases, ok, errors, bugs by signature, seconds) and ``OUT/bugs/``
(one file per distinct bug signature: the first input that showed it, plus ``.txt`` with the outcome).
Exit status 1 when any bug was found.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "fuzz")]


def worker(reader_name: str, cases: int, seed: int, out: Path, case_seconds: float, memory_mb: int,
           extra: int = 4) -> None:
    """Run ``cases`` cases for one reader: each hypothesis example is one input plus ``extra`` byte-level
    mutants of it (``fuzzlib.mutate_with`` driven by a ``random.Random`` seeded by the example: the same
    mutators, without hypothesis's per-draw cost, which was ~3/4 of a case). Appends one JSON line per bug
    and a final count line to ``out``; each input goes to ``out.current`` first (reported on a stall)."""
    import resource

    import random

    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hseed
    from hypothesis import strategies as st

    import fuzzlib

    reader = fuzzlib.READERS[reader_name]
    fuzzlib.warm_up()
    with open(out, "a") as log:  # the watchdog counts stalls from here (warm-up can take minutes on a busy host)
        log.write(json.dumps({"warm": True}) + "\n")
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (fuzzlib._vm_size() + memory_mb * 2**20, hard))
    counts = {"ok": 0, "error": 0, "bug": 0}
    current = out.with_suffix(".current")
    with fuzzlib.workdir() as wd, open(out, "a") as log:

        @hseed(seed)
        @settings(max_examples=-(-cases // (1 + extra)), deadline=None, database=None, phases=[Phase.generate],
                  suppress_health_check=list(HealthCheck))
        @given(base=fuzzlib.inputs(reader), mseed=st.integers(0, 2**32 - 1))
        def run(base: bytes, mseed: int) -> None:
            rng = random.Random(mseed)
            for k in range(1 + extra):
                if sum(counts.values()) >= cases:
                    return
                data = base if k == 0 else fuzzlib.mutate_with(rng, base, 3)
                current.write_bytes(data)
                o = fuzzlib.run_case(reader, data, wd, case_seconds, round_trip=sum(counts.values()) % 5 == 0)
                counts[o.kind] += 1
                if o.kind == "bug":
                    log.write(json.dumps({"bug": o.detail, "sig": o.signature(),
                                          "input": base64.b64encode(data).decode()}) + "\n")
                    log.flush()
                if sum(counts.values()) % 50 == 0:
                    log.write(json.dumps({"progress": dict(counts)}) + "\n")
                    log.flush()

        run()
        log.write(json.dumps({"done": counts}) + "\n")


def _read_log(path: Path) -> tuple[dict, list[dict], bool]:
    counts, bugs, done = {"ok": 0, "error": 0, "bug": 0}, [], False
    if not path.exists():
        return counts, bugs, done
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if "bug" in rec:
            bugs.append(rec)
        elif "progress" in rec:
            counts = rec["progress"]
        elif "done" in rec:
            counts, done = rec["done"], True
    return counts, bugs, done


def run_batch(name: str, batch_no: int, n: int, args, outdir: Path) -> tuple[dict, list[dict], int]:
    """One batch of ``n`` cases of one reader in a fresh worker under the watchdog: (counts, bugs, stalls)."""
    log = outdir / "logs" / f"{name}-{batch_no}.jsonl"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.unlink(missing_ok=True)
    seed = int(hashlib.sha256(f"{args.seed}:{name}:{batch_no}".encode()).hexdigest()[:8], 16)
    cmd = [sys.executable, __file__, "--worker", name, "--cases", str(n), "--seed", str(seed),
           "--log", str(log), "--case-seconds", str(args.case_seconds), "--memory-mb", str(args.memory_mb),
           "--extra", str(args.extra)]
    cur = log.with_suffix(".current")
    with open(log.with_suffix(".stderr"), "w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        last, last_change, stalled = None, time.time(), False
        while proc.poll() is None:
            time.sleep(1.0)
            state = (log.stat().st_size if log.exists() else 0, cur.stat().st_mtime if cur.exists() else 0)
            limit = args.stall_seconds if state[0] else max(args.stall_seconds, 1800.0)  # warm-up: 30 min
            if state != last:
                last, last_change = state, time.time()
            elif time.time() - last_change > limit:
                proc.kill()
                proc.wait()
                stalled = True
    counts, bugs, done = _read_log(log)
    data = base64.b64encode(cur.read_bytes() if cur.exists() else b"").decode()
    if stalled:
        bugs.append({"bug": f"stall: no progress for {args.stall_seconds} s (killed)", "sig": "stall", "input": data})
    elif not done:
        tail = log.with_suffix(".stderr").read_text()[-2000:].strip().splitlines()[-1:]
        bugs.append({"bug": f"worker died (exit {proc.returncode}): {tail}", "sig": f"worker exit {proc.returncode}",
                     "input": data})
    if not done:  # count the case the worker died on, so that the campaign always advances
        counts["bug"] = counts.get("bug", 0) + 1
    return counts, bugs, int(stalled)


def _save_bugs(name: str, bugs: list[dict], outdir: Path) -> dict[str, int]:
    by_sig: dict[str, int] = {}
    for b in bugs:
        by_sig[b["sig"]] = by_sig.get(b["sig"], 0) + 1
        path = outdir / "bugs" / f"{name}-{hashlib.sha256(b['sig'].encode()).hexdigest()[:10]}"
        if not path.with_suffix(".txt").exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            path.with_suffix(".bin").write_bytes(base64.b64decode(b["input"]))
            path.with_suffix(".txt").write_text(b["bug"] + "\n")
    return by_sig


def merge(dirs: list[str], out: Path) -> int:
    """One summary from several campaign directories (readers run side by side); seconds are the longest."""
    merged: dict = {"readers": {}, "parts": dirs}
    for d in dirs:
        part = json.loads((Path(d) / "summary.json").read_text())
        merged.update({k: v for k, v in part.items() if k not in ("readers", "seconds")})
        merged["readers"].update(part["readers"])
        merged["seconds"] = max(merged.get("seconds", 0), part.get("seconds", 0))
    merged["cases"] = sum(r["cases"] for r in merged["readers"].values())
    merged["bugs"] = sum(r["bug"] for r in merged["readers"].values())
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(merged, indent=2) + "\n")
    print(f"{merged['cases']} cases, {merged['bugs']} bug(s); see {out / 'summary.json'}")
    return 1 if merged["bugs"] else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=12500, help="cases per reader (default 12500: 10^5 in all)")
    ap.add_argument("--readers", default="", help="comma-separated subset of the readers (default: all)")
    ap.add_argument("--out", default="fuzz-campaign", help="output directory")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch", type=int, default=2500, help="cases per worker process")
    ap.add_argument("--case-seconds", type=float, default=10.0)
    ap.add_argument("--stall-seconds", type=float, default=120.0)
    ap.add_argument("--memory-mb", type=int, default=1024)
    ap.add_argument("--extra", type=int, default=4, help="random mutants run after each hypothesis input")
    ap.add_argument("--merge", nargs="+", metavar="DIR", help="merge the summaries of campaigns run side by side "
                    "(e.g. one per reader subset) into OUT/summary.json and exit")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--log", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker, args.cases, args.seed, Path(args.log), args.case_seconds, args.memory_mb, args.extra)
        return 0
    if args.merge:
        return merge(args.merge, Path(args.out))
    import fuzzlib

    names = [n for n in args.readers.split(",") if n] or list(fuzzlib.READERS)
    unknown = set(names) - set(fuzzlib.READERS)
    if unknown:
        ap.error(f"unknown reader(s) {sorted(unknown)}; known: {', '.join(fuzzlib.READERS)}")
    outdir = Path(args.out)
    outdir.mkdir(parents=True, exist_ok=True)
    summary = {"seed": args.seed, "cases_per_reader": args.cases, "case_seconds": args.case_seconds, "extra": args.extra,
               "memory_mb": args.memory_mb, "fuzzylite_examples": len(fuzzlib._fuzzylite_files(".fll")),
               "readers": {}}
    t0 = time.time()
    state = {n: {"cases": 0, "ok": 0, "error": 0, "bug": 0, "stalls": 0, "seconds": 0.0, "bugs": []} for n in names}
    batch_no = 0
    while any(st["cases"] < args.cases for st in state.values()):  # round-robin: partial runs cover every reader
        for name in names:
            st = state[name]
            n = min(args.batch, args.cases - st["cases"])
            if n <= 0:
                continue
            tb = time.time()
            counts, bugs, stalls = run_batch(name, batch_no, n, args, outdir)
            for k in ("ok", "error", "bug"):
                st[k] += counts.get(k, 0)
            st["cases"] = st["ok"] + st["error"] + st["bug"]
            st["stalls"] += stalls
            st["seconds"] = round(st["seconds"] + time.time() - tb, 1)
            st["bugs"] += bugs
            print(f"{name}: batch {batch_no}: {st['cases']}/{args.cases} cases, {st['bug']} bug(s), "
                  f"{st['seconds']:.0f} s", flush=True)
            summary["readers"][name] = {**{k: v for k, v in st.items() if k != "bugs"},
                                        "bug_signatures": _save_bugs(name, st["bugs"], outdir)}
            summary["seconds"] = round(time.time() - t0, 1)
            (outdir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        batch_no += 1
    total = sum(r["cases"] for r in summary["readers"].values())
    bugs = sum(r["bug"] for r in summary["readers"].values())
    print(f"{total} cases, {bugs} bug(s), {summary['seconds']} s; see {outdir / 'summary.json'}")
    return 1 if bugs else 0


if __name__ == "__main__":
    sys.exit(main())
