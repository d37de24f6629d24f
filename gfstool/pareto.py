"""Pareto fronts: non-domination, the pick of one member (knee or weights), and the run directory's front files.

All objectives are minimized. ``a`` dominates ``b`` when ``a <= b`` in every objective and ``a < b`` in one;
equal vectors do not dominate each other (both stay on the front).

Normalisation (for both picks): each objective is mapped to [0, 1] by the front's own minimum and maximum
(an objective with zero range maps to 0).

Knee: normalisation puts the front's ideal point at 0 and its nadir at 1, so the extremes of the normalised
front are the unit corners e_1 .. e_k (for two objectives exactly the front's two end members, (0, 1) and
(1, 0)). Through them goes the hyperplane ``sum_j f_j = 1`` (k = 2 a line, k = 3 a plane); the knee is the member
of largest signed distance ``(1 - sum_j f_j) / sqrt(k)`` from it, positive on the side of the ideal point: the
member that bulges most towards the ideal (for k objectives the same member as ``weights=1,...,1``). Ties: the
lowest index. (The plane through the k extreme *members* themselves is ill-conditioned on real fronts where two
extremes nearly coincide; on the F-4 front it picked the member of the front's largest overshoot, docs/f4.md.)

Weights ``w`` (k,): the member of least ``sum_j w_j f_norm_j``; ties: the lowest index.

Run directory: ``pareto.csv`` (one row per front member: ``member``, the objectives, ``violation``, then the
genes, floats in ``repr``), ``pareto/member-NN.fis`` (the member's FIS); run.json records the pick.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from gfstool.errors import RunDirError
from gfstool.spec.objectives import Pick

PARETO_CSV = "pareto.csv"
PARETO_DIR = "pareto"


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    """True when objective vector ``a`` (k,) dominates ``b`` (k,)."""
    return bool(np.all(a <= b) and np.any(a < b))


def nondominated(F: np.ndarray) -> np.ndarray:
    """Indices (ascending) of the rows of ``F`` (n, k) no other row dominates; rows with a non-finite objective
    are never on the front."""
    F = np.asarray(F, dtype=float)
    ok = np.isfinite(F).all(axis=1)
    idx = np.flatnonzero(ok)
    G = F[idx]
    # dom[i, j]: row j dominates row i
    le = (G[None, :, :] <= G[:, None, :]).all(axis=2)
    lt = (G[None, :, :] < G[:, None, :]).any(axis=2)
    dom = le & lt
    return idx[~dom.any(axis=1)]


def front_order(F: np.ndarray) -> np.ndarray:
    """Order (n,) of front members: by the first objective, then the second, ... (stable)."""
    F = np.asarray(F, dtype=float)
    return np.lexsort(F.T[::-1]) if F.size else np.arange(F.shape[0])


def normalise(F: np.ndarray) -> np.ndarray:
    """(m, k) objectives mapped to [0, 1] per column by the column's min and max (zero range -> 0)."""
    F = np.asarray(F, dtype=float)
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.where(hi > lo, (F - lo) / span, 0.0)


def knee_distances(F: np.ndarray) -> np.ndarray:
    """(m,) signed distances ``(1 - sum_j f_norm_j) / sqrt(k)`` of the normalised members from the hyperplane
    through the normalised extremes e_1 .. e_k (module doc); positive towards the ideal point."""
    N = normalise(F)
    return (1.0 - N.sum(axis=1)) / math.sqrt(N.shape[1])


def pick(F: np.ndarray, rule: Pick) -> int:
    """Index (into the rows of ``F`` (m, k), a front) of the member ``rule`` chooses."""
    F = np.asarray(F, dtype=float)
    if F.shape[0] == 0:
        raise ValueError("an empty front has no member to pick")
    if F.shape[0] == 1:
        return 0
    if rule.weights is not None:
        w = np.asarray(rule.weights, dtype=float)
        if w.size != F.shape[1]:
            raise ValueError(f"{w.size} weights for {F.shape[1]} objectives")
        score = normalise(F) @ w
        return int(np.flatnonzero(score == score.min())[0])
    d = knee_distances(F)
    return int(np.flatnonzero(d == d.max())[0])


@dataclass(frozen=True)
class Front:
    """A Pareto front: genes X (m, G), objectives F (m, k), total violation V (m,), ``picked`` index; members in
    ``front_order``."""

    X: np.ndarray
    F: np.ndarray
    V: np.ndarray
    objectives: tuple[str, ...]
    genes: tuple[str, ...]
    picked: int
    pick: str

    @property
    def size(self) -> int:
        return int(self.F.shape[0])


def member_name(i: int, m: int) -> str:
    """``member-03``: zero-padded to the width of the largest index (at least 2 digits)."""
    return f"member-{i:0{max(2, len(str(max(m - 1, 0))))}d}"


def _r(v: float) -> str:
    v = float(v)
    return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))


def front_csv(front: Front) -> str:
    """pareto.csv: member, the objectives, violation, picked (1 or 0), the genes."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["member", *front.objectives, "violation", "picked", *front.genes])
    for i in range(front.size):
        w.writerow([member_name(i, front.size), *(_r(v) for v in front.F[i]), _r(front.V[i]),
                    int(i == front.picked), *(_r(v) for v in front.X[i])])
    return buf.getvalue()


def read_front(path: str | Path) -> dict[str, Any]:
    """pareto.csv -> {"members": [...], "objectives": names, "F": (m, k), "V": (m,), "picked": i, "genes":
    names, "X": (m, G)}."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read the Pareto front: {exc.strerror or exc}") from None
    if not rows or "violation" not in rows[0] or rows[0][0] != "member":
        raise RunDirError(f"{path}: not a pareto.csv (expected a header member, objectives..., violation, ...)")
    head = rows[0]
    iv = head.index("violation")
    try:
        body = [[float(v) for v in r[1:]] for r in rows[1:]]
    except ValueError as exc:
        raise RunDirError(f"{path}: bad number in the Pareto front: {exc}") from None
    A = np.array(body, dtype=float).reshape(len(body), len(head) - 1)
    k = iv - 1
    picked = np.flatnonzero(A[:, iv] == 1) if A.size else np.array([], int)
    return {"members": [r[0] for r in rows[1:]], "objectives": tuple(head[1:iv]), "F": A[:, :k],
            "V": A[:, k], "picked": int(picked[0]) if picked.size else None, "genes": tuple(head[iv + 2:]),
            "X": A[:, k + 2:]}


def write_front(run_dir: str | Path, front: Front, fis_text: Sequence[str]) -> list[Path]:
    """Write pareto.csv and pareto/member-NN.fis (``fis_text[i]`` for member i), each atomically; member files
    of an earlier, larger front are removed. Returns the paths written."""
    from gfstool.files import atomic_write_text

    run_dir = Path(run_dir)
    sub = run_dir / PARETO_DIR
    sub.mkdir(exist_ok=True)
    names = {member_name(i, front.size) + ".fis" for i in range(front.size)}
    for old in sub.glob("member-*.fis"):
        if old.name not in names:
            old.unlink()
    paths = []
    for i, text in enumerate(fis_text):
        p = sub / f"{member_name(i, front.size)}.fis"
        atomic_write_text(p, text, make_parents=False)
        paths.append(p)
    p = run_dir / PARETO_CSV
    atomic_write_text(p, front_csv(front), make_parents=False)
    return [p, *paths]


# ------------------------------------------------------------------------------------------ tune glue

def objective_names(problem: Any) -> tuple[str, ...]:
    """The Problem's objectives (``objective_names``; none for a single-cost Problem)."""
    return tuple(problem.objective_names)


def uses_nsga2(problem: Any, ga_spec: Any, pick_text: str | None = None) -> bool:
    """True when the tune runs NSGA-II: the Problem has several objectives and ``ga.optimizer`` is nsga2 or not
    given. SpecError for a contradiction (nsga2 without objectives, objectives with a single-cost optimizer,
    ``--pick`` without objectives)."""
    from gfstool.errors import SpecError

    names = objective_names(problem)
    chosen = getattr(ga_spec, "optimizer", "ga")
    explicit = "optimizer" in getattr(ga_spec, "model_fields_set", ())
    if len(names) < 2:
        if chosen == "nsga2":
            raise SpecError("ga.optimizer: nsga2 needs several objectives: add objectives: [a, b, ...] to the spec")
        if pick_text is not None:
            raise SpecError("--pick chooses a member of a Pareto front: the spec needs objectives: [a, b, ...]")
        return False
    if explicit and chosen != "nsga2":
        raise SpecError(f"objectives: several objectives run NSGA-II, but ga.optimizer is {chosen!r}: set "
                        "ga.optimizer: nsga2 or leave it out (or remove objectives: for a single cost)")
    return True


def optimizer(problem: Any, ga_spec: Any, state: dict[str, Any] | None, pick_text: str | None):
    """The NSGA-II of a tune: restored from ``state`` (a checkpoint) when given, else new; ``pick_text``
    (``--pick``) or the spec's ``objectives.pick``."""
    from gfstool.ga.nsga2 import Nsga2
    from gfstool.spec.objectives import parse_pick

    names = objective_names(problem)
    if pick_text is None:
        pick_text = problem.objectives_pick or "knee"
    rule = parse_pick(pick_text, len(names))
    if state is not None:
        return Nsga2.from_state_dict(state, repair=problem.repair, pick=rule)
    return Nsga2(problem.space, ga_spec, objectives=names, constraints=tuple(problem.violation_names),
                 repair=problem.repair, initial=problem.initial(), pick=rule)


def tell_args(opt: Any, result: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """(F (n, k), V (n, m) or (n,)) for ``Nsga2.tell`` from a Problem's evaluation dict: the columns
    ``objective.<name>`` and ``violation.<name>`` (the total ``violation`` when the problem names none)."""
    from gfstool.errors import SimulationError
    from gfstool.metrics.objectives import OBJECTIVE_PREFIX

    try:
        F = np.column_stack([np.asarray(result[OBJECTIVE_PREFIX + n], dtype=float) for n in opt.objectives])
    except KeyError as exc:
        raise SimulationError(f"the evaluation returned no objective {exc.args[0]!r}") from None
    if opt.constraint_names == ("violation",):
        return F, result.get("violation")
    return F, np.column_stack([np.asarray(result["violation." + c], dtype=float) for c in opt.constraint_names])


def fis_text(problem: Any, x: np.ndarray, spec_path: str, extra: dict[str, Any]) -> str:
    """The file text of the FIS genome ``x`` encodes: thesis notation, or YAML where that cannot express it."""
    from gfstool.formats import notation as thesis
    from gfstool.errors import ExportError

    fis = problem.to_fis_spec(x)
    extra = {**extra, **(problem.fis_header(x) or {})}
    try:
        return thesis.to_file_text(fis, spec_path, extra)
    except ExportError:
        from gfstool.io import fis_to_yaml

        return fis_to_yaml(fis, f"Pareto-front member of {spec_path}: {extra}")


def write_run_front(run_dir: str | Path, opt: Any, problem: Any, spec_path: str) -> list[Path]:
    """The run directory's pareto.csv and pareto/member-NN.fis for the optimizer's current front."""
    from gfstool.rundir import jsonable

    front = opt.front()
    texts = []
    for i in range(front.size):
        extra = {"pareto_member": member_name(i, front.size),
                 "objectives": {n: jsonable(float(v)) for n, v in zip(front.objectives, front.F[i])},
                 "violation": jsonable(float(front.V[i])), "generation": opt.generation}
        texts.append(fis_text(problem, front.X[i], spec_path, extra))
    return write_front(run_dir, front, texts)


def mark_of(run_dir: str | Path, other: str | Path) -> tuple[str, np.ndarray]:
    """(label, objectives (k,)) of the best genome of the run in ``other`` evaluated with the Problem of the
    NSGA-II run in ``run_dir`` (the same genes: e.g. the single-cost tune of the same spec), to place it on the
    front. RunDirError when the genes differ or ``other`` has no best genome."""
    from gfstool.metrics.objectives import OBJECTIVE_PREFIX
    from gfstool.rundir import RunDir

    rd, od = RunDir(run_dir), RunDir(other)
    info, oinfo = rd.read_info(), od.read_info()
    if oinfo.get("best_genes") is None:
        raise RunDirError(f"{od.path}: the run has no best genome to place on the front")
    if list(oinfo.get("genes") or []) != list(info.get("genes") or []):
        raise RunDirError(f"--mark {od.path}: its genes differ from those of {rd.path}: it cannot be placed on "
                          "this front")
    problem = rd.experiment(info).load_case().problem()
    res = problem.evaluate(np.asarray(oinfo["best_genes"], dtype=float)[None, :])
    F = np.array([float(np.asarray(res[OBJECTIVE_PREFIX + n]).reshape(-1)[0]) for n in objective_names(problem)])
    cost = oinfo.get("best_cost")
    label = f"{od.path.name} (cost {cost:.4g})" if isinstance(cost, (int, float)) else od.path.name
    return label, F


def front_figures(run_dir: str | Path, out_dir: str | Path, marks: Sequence[str] = (),
                  formats: Sequence[str] = ("png", "svg")) -> list[str]:
    """``pareto_front.<fmt>`` of the run in ``run_dir`` (nothing when it has no pareto.csv), with ``marks`` (run
    directories) placed on it."""
    from gfstool.plotting.pareto_plots import front_figure
    from gfstool.plotting.style import save

    path = Path(run_dir) / PARETO_CSV
    if not path.exists():
        if marks:
            raise RunDirError(f"{run_dir}: no {PARETO_CSV} (not an NSGA-II run): --mark places runs on a Pareto front")
        return []
    front = read_front(path)
    placed = dict(mark_of(run_dir, m) for m in marks)
    from gfstool.experiment import case_module
    from gfstool.rundir import RunDir

    # a case whose objectives are not step metrics names their units (e.g. the landing's OBJECTIVE_UNITS)
    units = getattr(case_module(str(RunDir(run_dir).read_info().get("case"))), "OBJECTIVE_UNITS", None)
    fig = front_figure(front, placed, f"Pareto front of {Path(run_dir).name} ({len(front['members'])} members)",
                       units=units)
    return save(fig, out_dir, "pareto_front", tuple(formats))


def clear_front(run_dir: str | Path) -> None:
    """Remove an earlier run's front files (``--force``): pareto.csv, pareto/member-*.fis, their temp files."""
    import contextlib

    run_dir = Path(run_dir)
    sub = run_dir / PARETO_DIR
    for p in [run_dir / PARETO_CSV, *run_dir.glob(f".{PARETO_CSV}.*.tmp"),
              *(sub.glob("member-*.fis") if sub.is_dir() else ()), *(sub.glob(".member-*.tmp") if sub.is_dir() else ())]:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    with contextlib.suppress(OSError):
        sub.rmdir()
