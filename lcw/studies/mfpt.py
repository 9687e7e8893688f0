"""The metastability of a controller under a stochastic disturbance, on the sweeps (:mod:`lcw.sweeps`): its
mean first passage time (MFPT, steps to a fall, :mod:`lcw.analysis.metastability`) two ways.

A :class:`Scenario` is a controller (by :class:`lcw.controllers.ControllerRef`), its orbit's post-impact
section state z* and step duration, and a stochastic disturbance: a
:class:`lcw.analysis.disturbances.Disturbances` whose draws come from its seed (sensor noise, random pushes,
or any disturbance added there that draws from the seed). Every run of it gets its own seed: that is the
random draw given to the step map, and nothing here knows which disturbance it is.

- **Monte Carlo** (:func:`passages`): walks from z* of up to ``steps`` steps, one case per seed
  (:class:`PassageWalk`, one row: the seed, the steps walked, the status), reduced to the MFPT with its
  interval (:func:`lcw.analysis.metastability.first_passage`).
- **The step-to-step chain** (:func:`step_chains`, Saglam & Byl 2013): the state is the post-impact section
  state z (:mod:`lcw.analysis.section`), meshed around z* (:class:`lcw.analysis.mesh.Mesh`) along the
  directions in which the disturbance spreads it: a pilot of one-step draws from z* gives the spread of the
  post-impact state, each section coordinate scaled by its root-mean-square deviation from z*, and the
  mesh spans the leading principal directions of that spread (``MeshSettings.directions``) over
  ``+-width`` times their root-mean-square, with z* at its centre. These are the dimensions that matter:
  those the disturbance moves the walker along (the others stay near the orbit, and the section's
  coordinates move together, so a mesh of a few section coordinates alone would put most of its points
  where the walker never is). From every mesh point, ``draws`` one-step cases (:class:`ChainStep`, each
  with its own seed, a fresh controller); each outcome is snapped to its cell or is a fall (any step that is
  not physical), and the counts make the chain, its lambda_2 and the expected steps from z*
  (:func:`lcw.analysis.mesh.chain_from_outcomes`). The pilot's draws are the centre's.

The chain is that of the walker and a controller that starts afresh on each step; a controller that
remembers across steps (the RHC's estimators, its learned bias) is Markov only together with its memory,
which the Monte Carlo walks keep and the chain does not.

On rough ground (:class:`lcw.analysis.rough.RoughGround`) the chain's state is z and the last step's height
change h (:data:`lcw.analysis.rough.ROUGH_SECTION_NAMES`; h = 0 at z*), meshed the same way, and every step
drawn walks its own ground from the stance foot on (:meth:`lcw.analysis.rough.RoughGround.step_ground`). The
walks' MFPT on rough ground counts the steps on it: their first steps, on the flat ground before it starts
(:meth:`lcw.analysis.rough.RoughGround.start`), are not at risk and left out of the steps started.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from lcw.analysis.disturbances import Disturbances, Push
from lcw.analysis.mesh import OUTSIDE, Mesh, MeshChain, chain_from_outcomes
from lcw.analysis.metastability import PassageEstimate
from lcw.analysis.rough import ROUGH_SECTION_NAMES, from_rough_section
from lcw.analysis.section import SECTION_NAMES, from_section, post_impact
from lcw.controllers import ControllerRef, shared_walker
from lcw.errors import DisturbanceError, SweepError
from lcw.sim import SimulationOptions, SimulationResult, simulate
from lcw.sweeps import FAULTS, CaseFields, Sweep, flat
from lcw.walks import walk_orbit


def disturbance_columns(disturbances: Disturbances) -> dict:
    """The fields of ``disturbances`` as flat table columns, ``disturbances.FIELD`` (a nested one's fields
    as ``disturbances.FIELD.NAME``, None when unset; pushes as their descriptions)."""
    out: dict = {}

    def put(name: str, value: object) -> None:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            for f in dataclasses.fields(value):
                put(f"{name}.{f.name}", getattr(value, f.name))
        elif isinstance(value, tuple) and all(isinstance(p, Push) for p in value):
            out[name] = [p.describe() for p in value]
        else:
            out[name] = value

    for f in dataclasses.fields(disturbances):
        put(f"disturbances.{f.name}", getattr(disturbances, f.name))
    return out


@dataclass(frozen=True)
class Scenario:
    """A controller under a stochastic disturbance (module doc).

    Attributes:
        controller: the controller, by name.
        centre: z*, its orbit's post-impact section state (rad, rad/s; 5 numbers).
        step_time: its orbit's step duration (s), the phase of random pushes is a fraction of it.
        disturbances: the disturbance (its seed is replaced by each run's).
        label: how tables and figures name it.
    """

    controller: ControllerRef
    centre: tuple[float, ...]
    step_time: float
    disturbances: Disturbances
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", tuple(float(v) for v in self.centre))
        if len(self.centre) != len(SECTION_NAMES) or not all(math.isfinite(v) for v in self.centre):
            raise SweepError(f"a scenario's centre must be 5 finite numbers (rad, rad/s), got {self.centre}")
        if not (math.isfinite(self.step_time) and self.step_time > 0.0):
            raise SweepError(f"a scenario's step time must be > 0 s, got {self.step_time}")

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the chain's state: the section's, and h on rough ground (module doc)."""
        return SECTION_NAMES if self.disturbances.rough is None else ROUGH_SECTION_NAMES

    @property
    def chain_centre(self) -> tuple[float, ...]:
        """The chain's state of z* (h = 0 on rough ground)."""
        return self.centre + (0.0,) * (len(self.names) - len(self.centre))

    @classmethod
    def of(cls, controller: ControllerRef, disturbances: Disturbances, label: str = "") -> Scenario:
        """The scenario of ``controller`` on its orbit (:func:`lcw.walks.walk_orbit` on the shared walker)."""
        orbit = walk_orbit(controller.spec(), shared_walker())
        return cls(controller, tuple(orbit.z), orbit.period, disturbances, label or controller.name)


@dataclass(frozen=True)
class _Run(CaseFields):
    """A run of a scenario from ``start`` with ``disturbances`` (its seed the run's)."""

    controller: ControllerRef
    start: tuple[float, ...]
    step_time: float
    disturbances: Disturbances

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", tuple(float(v) for v in self.start))

    def parameters(self) -> dict:
        out = {**self.controller.columns(), "start": list(self.start), "step_time": self.step_time}
        out.update(disturbance_columns(self.disturbances))
        for f in dataclasses.fields(self):
            if f.name not in ("controller", "start", "step_time", "disturbances"):
                out[f.name] = getattr(self, f.name)
        return flat(out)

    def prepare(self) -> None:
        self.controller.warm()

    def initial(self, r: float) -> tuple[np.ndarray, np.ndarray, Disturbances]:
        """(q, dq) of ``start`` and the run's disturbances (``r``: the leg length, m)."""
        q, dq = from_section(self.start)
        return q, dq, self.disturbances

    def walk(self, steps: int) -> SimulationResult:
        """``steps`` steps from ``start`` under the disturbances, a fresh controller on the shared walker."""
        model, spec = shared_walker(), self.controller.spec()
        q, dq, d = self.initial(model.params.r)
        plant = d.plant(model)
        options = d.simulation(plant, SimulationOptions(mu=spec.limits.mu), steps, self.step_time)
        return simulate(plant, d.measured(spec.build(model)), q, dq, steps, options)


def _peak(result: SimulationResult) -> float:
    u = result.trajectory.u
    return float(np.abs(u).max()) if u.size else math.nan


@dataclass(frozen=True)
class ChainStep(_Run):
    """One step drawn from mesh point ``point`` (-1: the pilot at the centre), draw ``draw``; its row: the
    status ("walking": the step was physical; "unreachable": a state on rough ground whose height change no
    leg angles give, counted as a fall), the state it ended in (``next_state``), its duration and peak
    torque."""

    kind: ClassVar[str] = "chain_step"
    point: int = -1
    draw: int = 0

    def initial(self, r: float) -> tuple[np.ndarray, np.ndarray, Disturbances]:
        """On rough ground: ``start`` is (z, h), and the step walks its own ground (module doc)."""
        d = self.disturbances
        if d.rough is None:
            return super().initial(r)
        q, dq = from_rough_section(self.start, r)
        return q, dq, replace(d, ground=d.rough.step_ground(d.seed, self.start[5]), rough=None)

    def run(self) -> dict:
        try:
            res = self.walk(1)
        except DisturbanceError:  # a mesh point no leg angles reach (rough ground): a fall
            nan = math.nan
            return {"status": "unreachable", "next_state": None, "duration_s": nan, "peak_torque_Nm": nan}
        done = res.ok and len(res.steps) == 1
        rough = () if self.disturbances.rough is None or not done else (res.steps[0].step_height,)
        return {
            "status": res.status,
            "next_state": [*post_impact(res.steps[0]).tolist(), *rough] if done else None,
            "duration_s": res.steps[0].duration if done else math.nan,
            "peak_torque_Nm": _peak(res),
        }


@dataclass(frozen=True)
class PassageWalk(_Run):
    """A walk of up to ``steps`` steps; its row: the status, the steps walked and whether it fell."""

    kind: ClassVar[str] = "passage_walk"
    steps: int = 100

    def run(self) -> dict:
        res = self.walk(self.steps)
        d = self.disturbances
        start = -math.inf if d.rough is None else d.rough.start(d.seed)  # where the rough ground starts
        return {
            "status": res.status,
            "steps_walked": len(res.steps),
            "flat_steps": sum(s.landing_foot[0] < start for s in res.steps),
            "fell": not res.ok,
            "message": res.message,
            "peak_torque_Nm": _peak(res),
        }


def _cost(rows: Sequence[dict]) -> float:
    """The summed wall time of the rows' cases (s), i.e. their cost on one core."""
    return float(sum(r["wall_time_s"] for r in rows if r.get("wall_time_s") is not None))


def _faults(rows: Sequence[dict]) -> int:
    return sum(1 for r in rows if r["status"] in FAULTS)


# ---------------------------------------------------------------------------------------- Monte Carlo
@dataclass(frozen=True)
class PassageResult:
    """The Monte Carlo MFPT of a scenario (:func:`passages`).

    Attributes:
        scenario: the scenario; estimate: the MFPT with its interval (None if every walk faulted).
        faults: walks without a result (error, timeout, lost), left out; cost_s: their cases' summed
            wall time (s); rows: the walks' rows.
    """

    scenario: Scenario
    estimate: PassageEstimate | None
    faults: int
    cost_s: float
    rows: list[dict] = field(repr=False)

    def as_dict(self) -> dict:
        """JSON-ready, with the walks (seed, steps walked, status)."""
        return {
            "estimate": None if self.estimate is None else self.estimate.as_dict(),
            "faults": self.faults,
            "cost_s": self.cost_s,
            "walks": [
                {"seed": r["disturbances.seed"], "steps_walked": r.get("steps_walked"), "status": r["status"]}
                for r in self.rows
            ],
        }


def passage_cases(scenario: Scenario, seeds: Sequence[int], steps: int) -> list[PassageWalk]:
    """One walk of up to ``steps`` steps from z* per seed."""
    if not (isinstance(steps, int) and steps >= 1):
        raise SweepError(f"walks need an integer number of steps >= 1, got {steps!r}")
    if not seeds:
        raise SweepError("the Monte Carlo walks need at least one seed")
    return [
        PassageWalk(
            scenario.controller,
            scenario.centre,
            scenario.step_time,
            replace(scenario.disturbances, seed=int(s)),
            steps,
        )
        for s in seeds
    ]


def passage_of(scenario: Scenario, rows: Sequence[dict], confidence: float = 0.95) -> PassageResult:
    """The rows of :func:`passage_cases` reduced to the MFPT (fault rows left out)."""
    good = [r for r in rows if r["status"] not in FAULTS]
    estimate = None
    if good:
        falls = sum(1 for r in good if r["fell"])
        started = sum(int(r["steps_walked"]) - int(r.get("flat_steps", 0)) for r in good) + falls
        estimate = PassageEstimate.of(falls, started, len(good), confidence)
    return PassageResult(scenario, estimate, len(rows) - len(good), _cost(rows), list(rows))


def passages(
    sweep: Sweep, scenarios: Sequence[Scenario], seeds: Sequence[int], steps: int, confidence: float = 0.95
) -> list[PassageResult]:
    """The Monte Carlo MFPT of each scenario, all walks on ``sweep`` at once."""
    cases = [passage_cases(s, seeds, steps) for s in scenarios]
    rows = sweep.run([c for group in cases for c in group], unit="walk")
    out, i = [], 0
    for s, group in zip(scenarios, cases, strict=True):
        out.append(passage_of(s, rows[i : i + len(group)], confidence))
        i += len(group)
    return out


# ---------------------------------------------------------------------------------------- the chain
@dataclass(frozen=True)
class MeshSettings:
    """How the step-to-step chain is meshed and sampled (module doc).

    Attributes:
        directions: principal directions of the spread meshed, >= 1 (fewer if the pilot has fewer).
        points: mesh points per direction, odd (z* is the centre), >= 1.
        width: the mesh's half width along each direction, in root-mean-squares of the spread along it, > 0.
        draws: steps drawn from every mesh point, >= 1.
        pilot: steps drawn from z* for the spread (they are also the centre's draws), >= 2.
        outside: what an outcome outside the mesh becomes (:data:`lcw.analysis.mesh.OUTSIDE`).
        seed: the seeds of the draws derive from it (an integer >= 0).
    """

    directions: int = 2
    points: int = 5
    width: float = 2.0
    draws: int = 8
    pilot: int = 16
    outside: str = "nearest"
    seed: int = 0

    def __post_init__(self) -> None:
        checks = {
            "directions": isinstance(self.directions, int) and self.directions >= 1,
            "points": isinstance(self.points, int) and self.points >= 1 and self.points % 2 == 1,
            "width": math.isfinite(self.width) and self.width > 0.0,
            "draws": isinstance(self.draws, int) and self.draws >= 1,
            "pilot": isinstance(self.pilot, int) and self.pilot >= 2,
            "outside": self.outside in OUTSIDE,
            "seed": isinstance(self.seed, int) and self.seed >= 0,
        }
        for name, ok in checks.items():
            if not ok:
                raise SweepError(
                    f"mesh setting {name} out of range: {getattr(self, name)!r} (see MeshSettings)"
                )

    def draw_seed(self, point: int, draw: int) -> int:
        """The seed of draw ``draw`` from mesh point ``point`` (-1: the pilot), independent of the mesh's
        size."""
        return int(np.random.SeedSequence([self.seed, point + 1, draw]).generate_state(1)[0])


@dataclass(frozen=True)
class ChainResult:
    """The step-to-step chain of a scenario (:func:`step_chains`).

    Attributes:
        scenario: the scenario; mesh_chain: the mesh, its chain and its counts
            (:class:`lcw.analysis.mesh.MeshChain`); centre: z*'s mesh point.
        directions: each meshed direction's root-mean-square (in the scaled section coordinates) and its
            components on the section coordinates; explained: the fraction of the pilot's scaled spread
            they hold; scale: the section coordinates' root-mean-square deviations in the pilot (rad, rad/s).
        faults: draws without a result, left out; cost_s: the cases' summed wall time (s); rows: the rows.
    """

    scenario: Scenario
    mesh_chain: MeshChain
    centre: int
    directions: list[dict]
    explained: float
    scale: list[float]
    faults: int
    cost_s: float
    rows: list[dict] = field(repr=False)

    @property
    def lambda2(self) -> float:
        """The chain's lambda_2."""
        return self.mesh_chain.chain.lambda2

    @property
    def mfpt(self) -> float:
        """1 / (1 - lambda_2) (steps)."""
        return self.mesh_chain.chain.mfpt

    @property
    def expected_steps(self) -> float:
        """The chain's expected steps to the fall from z* (steps)."""
        return self.mesh_chain.chain.expected_steps(self.centre)

    def as_dict(self) -> dict:
        """JSON-ready (the transition matrix is left out)."""
        return {
            **self.mesh_chain.as_dict(),
            "expected_steps_from_orbit": self.expected_steps,
            "directions": self.directions,
            "explained": self.explained,
            "scale": self.scale,
            "faults": self.faults,
            "cost_s": self.cost_s,
        }


def _step_case(scenario: Scenario, state: Sequence[float], point: int, draw: int, seed: int) -> ChainStep:
    d = replace(scenario.disturbances, seed=seed)
    return ChainStep(scenario.controller, tuple(state), scenario.step_time, d, point, draw)


def _outcome(row: dict) -> np.ndarray | None:
    return None if row["status"] != "walking" else np.asarray(row["next_state"], dtype=float)


def principal_mesh(
    centre: Sequence[float],
    outcomes: Sequence[np.ndarray],
    settings: MeshSettings,
    names: Sequence[str] = SECTION_NAMES,
) -> tuple[Mesh, list[dict], float, np.ndarray]:
    """The mesh around ``centre`` along the principal directions of the outcomes' spread (module doc):
    (mesh, the directions, the fraction of the spread they hold, the coordinates' scales); ``names``: the
    state's coordinates."""
    z0 = np.asarray(centre, dtype=float)
    if len(outcomes) < 2:  # (almost) every pilot step fell: one cell, the centre
        return Mesh([[0.0]], z0, np.eye(z0.size)[:, :1]), [], 0.0, np.ones(z0.size)
    dev = np.asarray(outcomes, dtype=float) - z0
    rms = np.sqrt(np.mean(dev**2, axis=0))
    if not rms.max() > 0.0:
        raise SweepError("the disturbance does not move the post-impact state: there is nothing to mesh")
    scale = np.maximum(rms, 1e-9 * rms.max())  # a coordinate the disturbance does not move stays finite
    u = dev / scale
    moments, vectors = np.linalg.eigh(u.T @ u / u.shape[0])
    order = np.argsort(moments)[::-1]
    moments, vectors = np.clip(moments[order], 0.0, None), vectors[:, order]
    keep = max(1, min(settings.directions, int(np.sum(moments > 1e-12 * moments[0])), len(outcomes) - 1))
    sizes = np.sqrt(moments[:keep])
    basis = scale[:, None] * vectors[:, :keep]
    mesh = Mesh.regular(list(settings.width * sizes), [settings.points] * keep, z0, basis, scale)
    directions = [
        {"rms": float(sizes[j]), "components": dict(zip(names, vectors[:, j].tolist(), strict=True))}
        for j in range(keep)
    ]
    return mesh, directions, float(moments[:keep].sum() / moments.sum()), scale


def step_chains(sweep: Sweep, scenarios: Sequence[Scenario], settings: MeshSettings) -> list[ChainResult]:
    """The step-to-step chain of each scenario (module doc): the pilots of all of them on ``sweep`` at
    once, then the draws from all their mesh points."""
    s = settings
    pilots = [
        [_step_case(sc, sc.chain_centre, -1, k, s.draw_seed(-1, k)) for k in range(s.pilot)]
        for sc in scenarios
    ]
    pilot_rows = sweep.run([c for group in pilots for c in group], unit="step")
    meshes, cases, i = [], [], 0
    for sc, group in zip(scenarios, pilots, strict=True):
        rows = pilot_rows[i : i + len(group)]
        i += len(group)
        good = [r for r in rows if r["status"] not in FAULTS]
        if not good:
            raise SweepError(f"{sc.label}: every pilot step failed to run (see the table's faults)")
        outcomes = [o for o in map(_outcome, good) if o is not None]
        mesh, directions, explained, scale = principal_mesh(sc.chain_centre, outcomes, s, sc.names)
        centre = int(mesh.snap(sc.chain_centre)[0][0])
        todo = [
            _step_case(sc, x, p, k, s.draw_seed(p, k))
            for p, x in enumerate(mesh.points())
            if p != centre
            for k in range(s.draws)
        ]
        meshes.append((mesh, directions, explained, scale, centre, rows))
        cases.append(todo)
    step_rows = sweep.run([c for group in cases for c in group], unit="step")
    out, i = [], 0
    for sc, (mesh, directions, explained, scale, centre, rows), group in zip(
        scenarios, meshes, cases, strict=True
    ):
        mine = step_rows[i : i + len(group)]
        i += len(group)
        by_point: list[list[np.ndarray | None]] = [[] for _ in range(mesh.size)]
        for r in [*rows, *mine]:
            if r["status"] not in FAULTS:
                by_point[centre if r["point"] == -1 else r["point"]].append(_outcome(r))
        empty = [p for p, o in enumerate(by_point) if not o]
        if empty:
            raise SweepError(
                f"{sc.label}: every draw from mesh point {empty[0]} failed to run (see the faults)"
            )
        chain = chain_from_outcomes(mesh, by_point, s.outside)
        every = [*rows, *mine]
        out.append(
            ChainResult(
                sc, chain, centre, directions, explained, scale.tolist(), _faults(every), _cost(every), every
            )
        )
    return out


__all__ = [
    "ChainResult",
    "ChainStep",
    "MeshSettings",
    "PassageResult",
    "PassageWalk",
    "Scenario",
    "disturbance_columns",
    "passage_cases",
    "passage_of",
    "passages",
    "principal_mesh",
    "step_chains",
]
