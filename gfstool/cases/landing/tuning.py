"""GA tuning of the landing FLC: a reduced genome over ``gfstool.genome`` templates, decoded to theta (P, 192).

The genome is a set of *groups*; each group is a ``gfstool.genome`` template on the one-axis FIS
(``controllers.axis_fis_spec``: inputs ``error``, ``rate``, output ``u``, normalised to [-1, 1]) plus the
scaling factors ``k_e``, ``k_de``, ``k_u``, and the axes (x, y, z, yaw) that share it. Axes in no group keep
the spec's hand-tuned values. Gene names are ``<group>.<gene>``. E.g. (specs/landing.yaml) x and y share one
template of symmetric triangles: per variable an SN/SP peak ``p``, a Z half-width ``z`` and the N/P inner
foot ``f``, so ``N = (-1, -1, -f)``, ``SN = (-1, -p, 0)``, ``Z = (-z, 0, z)``, ``SP = (0, p, 1)``,
``P = (f, 1, 1)``.

Cost of one individual over the training scenarios (kind-major (kind, seed) list):
``mean_runs(run_cost) + tail_weight * mean_kinds(quantile_q(miss) / radius)``, where ``run_cost`` is
``sim.run_cost`` (offset/radius on the pad, else ``fail``; plus time and effort terms) and ``miss`` is the
touchdown offset, or ``fail * radius`` for a run that did not land on the pad: the tail term pushes the
95th-percentile offset down, not only the mean.

Several objectives (``objectives: [offset_p95, time_to_land, effort]``, NSGA-II): each is a Monte Carlo statistic
of ``montecarlo.kind_stats`` (the numbers ``gfstool simulate`` and the held-out report print, same definitions)
over each training kind's runs, then the mean over the training kinds; ``evaluate`` returns them as
``objective.<name>`` (P,). A statistic that is undefined (no run of a kind touched down: offsets and time to land
have no value) makes the individual a failed evaluation (+inf). The single cost is unchanged by them.

Constraint ``off_pad`` (``tuning.constraints: [off_pad]``): ``violation.off_pad`` (P,), the mean over the
training runs of the distance beyond the pad's edge at touchdown, ``max(miss - radius, 0)`` m, with the cost's
miss (a run that never touched down counts ``fail * radius``, so ``(fail - 1) * radius``); 0 when every training
run landed on the pad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from gfstool.cases.base import Problem, with_failures, with_violations
from gfstool.errors import SpecError
from gfstool.ga.space import GeneSpace
from gfstool.genome import build_genome
from gfstool.metrics.objectives import with_objectives
from gfstool.cases.landing.controllers import AXES, N_AXIS, N_THETA, axis_fis_spec, theta_header, theta_to_fis
from gfstool.cases.landing.montecarlo import by_kind
from gfstool.cases.landing.sim import LandingConfig, draw_scenarios, run_cost, simulate
from gfstool.spec.genome import GenomeSpec

SCALE_NAMES = ("k_e", "k_de", "k_u")


@dataclass
class _Group:
    name: str
    axes: tuple[int, ...]
    genome: object  # gfstool.genome.Genome
    cols: slice


class LandingGenome:
    """Groups of (axes, genome template) -> GeneSpace and ``decode(X (P, G)) -> theta (P, N_THETA)``."""

    def __init__(self, groups: dict[str, tuple[Sequence[str], GenomeSpec]], base_theta: np.ndarray):
        self.base = np.asarray(base_theta, dtype=float).copy()
        self.groups: list[_Group] = []
        seen: dict[str, str] = {}
        spaces, start = [], 0
        fis = axis_fis_spec()
        for name, (axes, gspec) in groups.items():
            idx = []
            for a in axes:
                if a not in AXES:
                    raise SpecError(f"tuning.groups.{name}.axes: unknown axis {a!r}; axes are {', '.join(AXES)}")
                if a in seen:
                    raise SpecError(f"tuning.groups.{name}.axes: axis {a!r} is already tuned by group {seen[a]!r}")
                seen[a] = name
                idx.append(AXES.index(a))
            bad = [s for s in gspec.scales if s not in SCALE_NAMES]
            if bad:
                raise SpecError(f"tuning.groups.{name}.genome.scales: {bad[0]!r} is not a scaling factor; "
                                f"use {', '.join(SCALE_NAMES)}")
            g = build_genome(gspec, fis)
            sp = g.space
            spaces.append(GeneSpace(sp.lower, sp.upper, sp.integer, tuple(f"{name}.{n}" for n in sp.names)))
            self.groups.append(_Group(name, tuple(idx), g, slice(start, start + sp.size)))
            start += sp.size
        if not self.groups:
            raise SpecError("tuning.groups: no group to tune")
        self.space = GeneSpace(np.concatenate([sp.lower for sp in spaces]), np.concatenate([sp.upper for sp in spaces]),
                               np.concatenate([sp.integer for sp in spaces]),
                               tuple(n for sp in spaces for n in sp.names))

    @property
    def size(self) -> int:
        return self.space.size

    def repair(self, X: np.ndarray) -> np.ndarray:
        X = np.array(X, dtype=float, copy=True)
        for g in self.groups:
            X[:, g.cols] = g.genome.repair(X[:, g.cols])
        return X

    def decode(self, X: np.ndarray) -> np.ndarray:
        """Genes (P, G) -> FLC theta (P, N_THETA) (groups' axes replaced, the others from the base)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        P = X.shape[0]
        th = np.tile(self.base, (P, 1)).reshape(P, 4, N_AXIS)
        for g in self.groups:
            Xg = X[:, g.cols]
            prm = g.genome.decode(Xg)
            sc = g.genome.scales(Xg)
            block = np.concatenate([prm.in_params[:, 0:5, :3].reshape(P, 15), prm.in_params[:, 5:10, :3].reshape(P, 15),
                                    prm.out_params[:, 0:5, :3].reshape(P, 15)], axis=1)
            for a in g.axes:
                th[:, a, 3:] = block
                for j, s in enumerate(SCALE_NAMES):
                    if s in sc:
                        th[:, a, j] = sc[s]
        return th.reshape(P, N_THETA)

    def initial(self) -> np.ndarray:
        """(1, G): the hand-tuned FLC as genes (MF genes fitted by the template, scales = mean over the axes)."""
        parts = []
        base = self.base.reshape(4, N_AXIS)
        for g in self.groups:
            x0 = g.genome.initial_genes()
            if x0 is None:
                sp = g.genome.space
                x0 = (0.5 * (sp.lower + sp.upper))[None]
            x0 = x0.copy()
            for s, col in g.genome.scale_cols.items():
                j = SCALE_NAMES.index(s)
                x0[0, col] = np.mean([base[a, j] for a in g.axes])
            parts.append(x0)
        x = np.round(np.concatenate(parts, axis=1), 12)  # the template's least-squares fit leaves ~1e-37 residue
        return np.clip(x, self.space.lower, self.space.upper)


def tuning_cost(cfg: LandingConfig, metrics: dict, kinds_idx: list[np.ndarray], tail_weight: float,
                tail_q: float) -> np.ndarray:
    """(P,) cost from (P, S) metrics, see the module docstring."""
    base = run_cost(cfg, metrics).mean(1)
    if tail_weight <= 0:
        return base
    r = cfg.pad.radius
    miss = np.where(metrics["success"], metrics["offset"], cfg.cost.fail * r) / r
    tail = np.mean([np.quantile(miss[:, c], tail_q, axis=1) for c in kinds_idx], axis=0)
    return base + tail_weight * tail


def miss_distance(cfg: LandingConfig, metrics: dict) -> np.ndarray:
    """(P, S) touchdown offset (m) from (P, S) metrics, ``fail * radius`` for a run that never touched down."""
    return np.where(metrics["landed"], metrics["offset"], cfg.cost.fail * cfg.pad.radius)


def off_pad_violation(cfg: LandingConfig, metrics: dict) -> np.ndarray:
    """(P,) constraint ``off_pad`` from (P, S) metrics: mean over runs of ``max(miss - radius, 0)`` (m), see the
    module docstring."""
    return np.maximum(miss_distance(cfg, metrics) - cfg.pad.radius, 0.0).mean(1)


def objective_values(names: Sequence[str], metrics: dict, scenarios: Sequence[tuple[str, int]]) -> np.ndarray:
    """(P, k) objectives from (P, S) metrics over ``scenarios``: each ``kind_stats`` statistic averaged over the
    kinds; +inf where a kind's statistic is undefined (module docstring)."""
    per_kind = by_kind(metrics, scenarios)
    cols = [np.mean([np.asarray(st[n], dtype=float) for st in per_kind.values()], axis=0) for n in names]
    F = np.stack(cols, axis=1) if cols else np.empty((next(iter(metrics.values())).shape[0], 0))
    return np.where(np.isfinite(F), F, np.inf)


class LandingProblem(Problem):
    """The GA problem: genes -> theta -> seeded FLC landings on fixed training scenarios -> cost (P,).

    The training scenarios are fixed for the whole run (every individual, every generation), so elites'
    carried costs stay exact; the fused kernel is batch-independent, so a genome's cost does not depend on the
    population it is evaluated with."""

    def __init__(self, cfg: LandingConfig, genome: LandingGenome, scenarios: list[tuple[str, int]],
                 tail_weight: float = 0.5, tail_q: float = 0.95, objectives: Sequence[str] = (),
                 constraints: Sequence[str] = (), pick: str | None = None):
        self.cfg = cfg
        self.genome = genome
        self.space = genome.space
        self.scenarios = list(scenarios)
        kinds = np.array([k for k, _ in self.scenarios])
        self.kinds_idx = [np.nonzero(kinds == k)[0] for k in dict.fromkeys(kinds.tolist())]
        self.tail_weight, self.tail_q = tail_weight, tail_q
        self.objectives, self.constraints, self.pick = tuple(objectives), tuple(constraints), pick
        self._draws = None

    @property
    def objective_names(self) -> tuple[str, ...]:
        return self.objectives

    @property
    def violation_names(self) -> tuple[str, ...]:
        return self.constraints

    @property
    def objectives_pick(self) -> str | None:
        return self.pick

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_draws"] = None  # redrawn (identically) where the problem is evaluated
        return state

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        theta = self.genome.decode(X)
        if self._draws is None:
            self._draws = draw_scenarios(self.cfg, self.scenarios)
        m = simulate(self.cfg, "fuzzy", self.scenarios, theta=theta, draws=self._draws).metrics
        landed = m["landed"]
        with np.errstate(invalid="ignore"):
            off = np.where(landed, m["offset"], np.nan)
            n_l = landed.sum(1)
            off_mean = np.where(n_l > 0, np.nansum(np.nan_to_num(off), 1) / np.maximum(n_l, 1), np.nan)
        out = {"cost": tuning_cost(self.cfg, m, self.kinds_idx, self.tail_weight, self.tail_q),
               "success_rate": m["success"].mean(1), "offset_mean": off_mean,
               "effort": m["effort"].mean(1), "track_losses": m["track_losses"].mean(1)}
        if self.objectives:
            F = objective_values(self.objectives, m, self.scenarios)
            with_objectives(out, self.objectives, F)
            with_failures(out, undefined_objective=~np.isfinite(F).all(axis=1))
        if "off_pad" in self.constraints:
            with_violations(out, off_pad=off_pad_violation(self.cfg, m))
        return out

    def repair(self, X: np.ndarray) -> np.ndarray:
        return self.genome.repair(X)

    def initial(self) -> np.ndarray:
        return self.genome.initial()

    def theta(self, x: np.ndarray) -> np.ndarray:
        return self.genome.decode(np.asarray(x, dtype=float)[None])[0]

    def to_fis_spec(self, x):
        return theta_to_fis(self.theta(x))

    def fis_header(self, x) -> dict:
        return theta_header(self.theta(x))
