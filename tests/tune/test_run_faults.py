"""Kills and file-system faults (real processes on the toy case): a tune SIGKILLed anywhere, inside a checkpoint
write included, resumes to the identical best.fis and history; a checkpoint truncated or altered on disk is
detected by its checksum and the previous good generation is resumed instead; a full disk and a read-only run
directory give one line and leave every file already written intact. The long campaign is
scripts/kill_campaign.py (figures in docs/reliability.md)."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

import runproc
from gfstool.ga.checkpoint import load_checkpoint
from gfstool.io import load_fis

SPEC = "case: toy\nname: toy\nsleep: 0.02\nga:\n  seed: 3\n  termination: {generations: 25}\n"


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "toy.yaml"
    p.write_text(SPEC)
    return p


@pytest.fixture(scope="module")
def reference(spec):
    ref = spec.parent / "ref"
    p = runproc.cli("tune", spec, "--out", ref)
    assert p.wait(120) == 0, p.communicate()
    return ref


def _same_as(out: Path, ref: Path) -> None:
    assert (out / "best.fis").read_text() == (ref / "best.fis").read_text()
    assert runproc.history_rows(out) == runproc.history_rows(ref)
    assert json.loads((out / "run.json").read_text())["status"] == "finished"
    assert not [p.name for p in out.glob(".*.tmp")], "a resume leaves no temporary file behind"


def _resume(out: Path, timeout: float = 200.0) -> tuple[int, str, str]:
    p = runproc.cli("tune", "--resume", out)
    stdout, stderr = p.communicate(timeout=timeout)
    return p.returncode, stdout, stderr


def _snapshot(d: Path) -> dict[str, bytes]:
    """Every file's bytes (but the lock file's, which records whoever last took the lock)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file() and p.name != ".lock"}


def _error_lines(stderr: str) -> list[str]:
    """What stderr says besides the per-generation progress lines."""
    return [line for line in stderr.strip().splitlines() if not line.startswith(("gen ", "polish "))]


def _killed_run(spec: Path, out: Path, gen: int = 4) -> None:
    """A tune SIGKILLed (from outside) once run.json records generation ``gen``."""
    p = runproc.cli("tune", spec, "--out", out)
    runproc.wait_for_generation(out, gen, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)


# ------------------------------------------------------------------------------------------ kills

@pytest.mark.parametrize("fault", sorted(runproc.FAULTS))
def test_kill_inside_a_checkpoint_write_resumes_identically(spec, reference, tmp_path, fault):
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out, fault=fault, kill_at=5)
    p.communicate(timeout=120)
    assert p.returncode == -signal.SIGKILL
    assert [q.name for q in out.glob(".checkpoint.json.*.tmp")], "the kill left the checkpoint's temp file"
    gap = fault == "between-renames"  # checkpoint.json renamed to checkpoint.prev.json, the new one not in place
    assert (out / "checkpoint.json").exists() != gap
    assert load_checkpoint(out / ("checkpoint.prev.json" if gap else "checkpoint.json"))["generation"] == 4
    code, _, stderr = _resume(out)
    assert code == 0, stderr
    notes = [line for line in stderr.splitlines() if line.startswith("note:")]
    if gap:
        assert len(notes) == 1 and "checkpoint not found" in notes[0] and "generation 4)" in notes[0], stderr
    else:
        assert notes == []  # nothing was damaged: no fallback needed
    _same_as(out, reference)


def test_kill_before_the_first_checkpoint_starts_over(spec, reference, tmp_path):
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out, fault="before-renames", kill_at=1)
    p.communicate(timeout=120)
    assert p.returncode == -signal.SIGKILL and not (out / "checkpoint.json").exists()
    code, _, stderr = _resume(out)
    assert code == 0, stderr
    assert "starting it over from generation 0" in stderr
    _same_as(out, reference)


def test_two_kills_at_moments_then_resume(spec, reference, tmp_path):
    out = tmp_path / "run"
    _killed_run(spec, out, 3)
    p = runproc.cli("tune", "--resume", out)
    runproc.wait_for_generation(out, 9, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    code, _, stderr = _resume(out)
    assert code == 0, stderr
    _same_as(out, reference)


CONSTRAINED = ("case: toy\nname: toy\nsleep: 0.02\nlimit: 69\nga:\n  seed: 3\n  termination: {generations: 12}\n"
               "  constraints: feasibility\n  polish: {fraction: 0.3}\n")


def test_constrained_polished_run_killed_in_both_phases_resumes_identically(tmp_path):
    """Feasibility rules and the polish keep resume bit-identical: one kill in the GA phase, one inside the
    pattern search (8 GA generations, then polish iterations from generation 9)."""
    spec = tmp_path / "toy.yaml"
    spec.write_text(CONSTRAINED)
    ref = tmp_path / "ref"
    p = runproc.cli("tune", spec, "--out", ref)
    assert p.wait(120) == 0, p.communicate()
    info = json.loads((ref / "run.json").read_text())
    assert info["polish_start"] == 9 and info["generation"] >= 11 and info["best_violation"] == 0.0
    assert info["evaluations"] <= 20 + 12 * 17 and info["best_genes"][0] <= 69.0
    out = tmp_path / "run"
    _killed_run(spec, out, 3)
    p = runproc.cli("tune", "--resume", out)
    runproc.wait_for_generation(out, 10, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    code, _, stderr = _resume(out)
    assert code == 0, stderr
    _same_as(out, ref)
    assert runproc.history_rows(out)[0][-3:] == ["feasible", "min_violation", "best_violation"]


def _session_alive(pid: int) -> bool:
    try:
        os.killpg(pid, 0)
        return True
    except ProcessLookupError:
        return False


def test_workers_of_a_sigkilled_tune_exit_and_the_resume_matches(spec, reference, tmp_path):
    """A SIGKILLed tune cannot close its process pool: its workers (and the forkserver) leave by themselves."""
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out, "--workers", 2)
    runproc.wait_for_generation(out, 3, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    code, _, stderr = _resume(out)  # at once, while the orphans may still run: the lock is free
    assert code == 0, stderr
    t0 = time.time()
    while _session_alive(p.pid) and time.time() - t0 < 20:
        time.sleep(0.1)
    alive = _session_alive(p.pid)
    runproc.reap(p)
    assert not alive, "orphaned worker processes of the killed tune are still running after 20 s"
    _same_as(out, reference)


# ------------------------------------------------------------------------------------------ damaged checkpoints

def _truncate(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[:len(data) // 2])


def _flip_a_digit(p: Path) -> None:
    text = p.read_text()
    i = text.index('"population"')
    j = next(k for k in range(i, len(text)) if text[k] in "123456789")
    p.write_text(text[:j] + str(int(text[j]) % 9 + 1) + text[j + 1:])  # still valid JSON: only the checksum knows


@pytest.mark.parametrize("damage, what", [(_truncate, "truncated"), (_flip_a_digit, "checksum mismatch")])
def test_damaged_checkpoint_resumes_from_the_previous_good_one(spec, reference, tmp_path, damage, what):
    out = tmp_path / "run"
    _killed_run(spec, out, 5)
    gen = load_checkpoint(out / "checkpoint.json")["generation"]
    prev = load_checkpoint(out / "checkpoint.prev.json")["generation"]
    assert prev == gen - 1
    damage(out / "checkpoint.json")
    code, _, stderr = _resume(out)
    assert code == 0, stderr
    note = [line for line in stderr.splitlines() if line.startswith("note:")]
    assert len(note) == 1 and what in note[0] and f"generation {prev})" in note[0], stderr
    assert "kept as checkpoint.bad.json" in note[0] and (out / "checkpoint.bad.json").exists()
    _same_as(out, reference)


def test_both_checkpoints_damaged_is_one_line_and_nothing_is_touched(spec, tmp_path):
    out = tmp_path / "run"
    _killed_run(spec, out, 5)
    _truncate(out / "checkpoint.json")
    _flip_a_digit(out / "checkpoint.prev.json")
    before = _snapshot(out)
    code, _, stderr = _resume(out)
    assert code == 1 and len(_error_lines(stderr)) == 1 and "Traceback" not in stderr
    assert "corrupt checkpoint" in stderr and "start again with --force" in stderr
    assert _snapshot(out) == before


# ------------------------------------------------------------------------------------------ file-system faults

@contextlib.contextmanager
def _tmpfs(where: Path, size: str):
    """A size-limited tmpfs mounted at ``where`` (root only); skips the test with the reason otherwise."""
    if os.geteuid() != 0:
        pytest.skip("mounting a size-limited tmpfs needs root (and a loop device too): not root here")
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _fill(disk: Path) -> Path:
    """Write a file until the file system is full (ENOSPC)."""
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as fh:
        for chunk in (1 << 16, 1 << 12, 1):
            try:
                while True:
                    fh.write(b"\0" * chunk)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
    return filler


def _all_files_whole(out: Path) -> None:
    """Every file of the run directory is a complete version (whatever generation it is of)."""
    state = load_checkpoint(out / "checkpoint.json")  # checksum checked
    info = json.loads((out / "run.json").read_text())
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].startswith("generation,") and all(len(r.split(",")) == 8 for r in rows)
    assert load_fis(str(out / "best.fis")).spec.inputs
    assert info["generation"] >= state["generation"] - 1 >= 0


def test_full_disk_is_one_line_and_leaves_the_files_whole(tmp_path):
    spec = tmp_path / "slow.yaml"  # slow enough to fill the disk in the middle of the run
    spec.write_text(SPEC.replace("sleep: 0.02", "sleep: 0.1"))
    ref = tmp_path / "ref"
    assert runproc.cli("tune", spec, "--out", ref).wait(120) == 0
    with _tmpfs(tmp_path / "disk", "2m") as disk:
        out = disk / "run"
        p = runproc.cli("tune", spec, "--out", out)
        runproc.wait_for_generation(out, 3, p)
        filler = _fill(disk)
        stdout, stderr = p.communicate(timeout=60)
        assert p.returncode == 1, stderr
        assert len(_error_lines(stderr)) == 1 and "Traceback" not in stderr
        assert "No space left on device" in stderr and "every file already written is intact" in stderr
        assert f"continue with gfstool tune --resume {out}" in stderr
        _all_files_whole(out)
        filler.unlink()
        code, _, stderr = _resume(out)
        assert code == 0, stderr
        _same_as(out, ref)


@contextlib.contextmanager
def _read_only(tmp_path: Path):
    """(a directory to run in, a function making it read-only and one making it writable again): a tmpfs
    remounted read-only as root (root writes through file modes), the file modes otherwise."""
    if os.geteuid() != 0:
        d = tmp_path / "disk"
        d.mkdir()

        def ro():
            for p in [*d.rglob("*"), d]:
                p.chmod(p.stat().st_mode & ~0o222)

        def rw():
            for p in [d, *d.rglob("*")]:
                p.chmod(p.stat().st_mode | 0o200)

        try:
            yield d, ro, rw
        finally:
            rw()
        return
    with _tmpfs(tmp_path / "disk", "4m") as disk:
        yield (disk, lambda: subprocess.run(["mount", "-o", "remount,ro", str(disk)], check=True),
               lambda: subprocess.run(["mount", "-o", "remount,rw", str(disk)], check=True))


def test_read_only_run_directory_is_one_line_and_nothing_changes(spec, reference, tmp_path):
    with _read_only(tmp_path) as (disk, ro, rw):
        out = disk / "run"
        _killed_run(spec, out, 4)
        before = _snapshot(out)
        ro()
        try:
            code, _, stderr = _resume(out)
            assert code == 1 and len(_error_lines(stderr)) == 1 and "Traceback" not in stderr
            assert "Read-only file system" in stderr or "Permission denied" in stderr, stderr
            assert _snapshot(out) == before
        finally:
            rw()
        code, _, stderr = _resume(out)
        assert code == 0, stderr
        _same_as(out, reference)
