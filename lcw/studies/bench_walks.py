"""Timed walks (``scripts/bench.py``): the realtime factor and decision times of an RHC walk, the decision
time of a controller against the paper's RHC's in the same process, the HZD on its compiled and SciPy paths,
the same walk on lcw and on MuJoCo with the cost of a bare MuJoCo step, and the gait family built cold and
cached.

The realtime factor is simulated time over wall time. The RHC walks start on their orbit with the torso off
by a small offset, so that the decisions have work to do. Wall times are measurements, never checked; compare
ratios measured side by side in one run.
"""

from __future__ import annotations

import dataclasses
import time
import timeit

import numpy as np

from lcw.analysis.section import from_section
from lcw.controllers import ControllerSpec, controller
from lcw.errors import ControllerError
from lcw.model.walker import Walker
from lcw.rhc import RHCController
from lcw.sim import SimulationOptions, SimulationResult, simulate
from lcw.walks import WalkOptions, run_walk


def capture_decisions(ctrl: RHCController) -> list[tuple]:
    """Record the problem and the start P of every decision of the RHC ``ctrl`` (its ``on_decision`` hook)."""
    captured: list[tuple] = []
    ctrl.on_decision.append(lambda problem, P0: captured.append((problem, np.array(P0, dtype=float))))
    return captured


def rhc_walk(
    walker: Walker, spec: ControllerSpec, steps: int, offset: float, rate: float
) -> tuple[dict, SimulationResult, RHCController, list]:
    """An N-step walk of the RHC ``spec`` from its orbit with the torso off by (offset rad, rate rad/s):
    (its numbers, the simulation result, the controller, the captured decisions). Its numbers: status, steps,
    simulated and wall time (s), realtime factor, decisions, decisions per simulated second, the median,
    95th percentile and largest decision time (s) and the decisions' share of the wall time."""
    ctrl = spec.build(walker)
    if not isinstance(ctrl, RHCController):
        raise ControllerError(f"the timed walk times an RHC's decisions; {spec.name} is not an RHC")
    captured = capture_decisions(ctrl)
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    t0 = time.perf_counter()
    res = simulate(walker, ctrl, q, dq, steps)
    wall = time.perf_counter() - t0
    dec = np.array([d.wall_time for d in ctrl.decisions])
    return (
        {
            "status": res.status,
            "steps": len(res.steps),
            "simulated_s": res.duration,
            "wall_s": wall,
            "realtime_factor": res.duration / wall,
            "decisions": int(dec.size),
            "decisions_per_simulated_second": dec.size / res.duration,
            "decision_time_median_s": float(np.median(dec)),
            "decision_time_p95_s": float(np.percentile(dec, 95)),
            "decision_time_max_s": float(dec.max()),
            "decision_wall_fraction": float(dec.sum() / wall),
        },
        res,
        ctrl,
        captured,
    )


def decision_ratio(
    walker: Walker, spec: ControllerSpec, rounds: int, steps: int, offset: float, rate: float
) -> dict:
    """The median decision time of ``spec`` over that of the paper's RHC (``rhc``) on the same walk, the two
    walks alternating for ``rounds`` rounds so that both see the same load: each round's medians
    (``median_s``, ``paper_median_s``), the median of the rounds' ratios (``ratio``) and the paper's walks."""
    paper = controller("rhc", walker)
    mine, theirs, walks = [], [], []
    for _ in range(rounds):
        mine.append(rhc_walk(walker, spec, steps, offset, rate)[0]["decision_time_median_s"])
        walks.append(rhc_walk(walker, paper, steps, offset, rate)[0])
        theirs.append(walks[-1]["decision_time_median_s"])
    return {
        "median_s": mine,
        "paper_median_s": theirs,
        "ratio": float(np.median(np.array(mine) / np.array(theirs))),
        "paper_walks": walks,
    }


def hzd_walk(walker: Walker, spec: ControllerSpec, steps: int, integrator: str = "auto") -> dict:
    """An N-step HZD walk from the orbit guess; ``integrator`` "auto" takes the compiled path
    (:class:`lcw.baselines.hzd.HZDLaw`), "scipy" the SciPy path. A 1-step walk first loads the Numba cache."""
    q, dq = from_section(spec.z_guess)
    opts = SimulationOptions(integrator=integrator)
    simulate(walker, spec.build(walker), q, dq, 1, opts)
    t0 = time.perf_counter()
    res = simulate(walker, spec.build(walker), q, dq, steps, opts)
    wall = time.perf_counter() - t0
    return {
        "status": res.status,
        "steps": len(res.steps),
        "simulated_s": res.duration,
        "wall_s": wall,
        "realtime_factor": res.duration / wall,
        "integrator": integrator,
        "compiled_segments": res.stats["compiled_segments"],
        "scipy_segments": res.stats["scipy_segments"],
    }


def engine_walks(walker: Walker, spec: ControllerSpec, steps: int, offset: float, rate: float) -> dict | None:
    """The same walk (controller, start, steps) on lcw's rigid simulator and on MuJoCo (:mod:`lcw.engines`,
    1 ms steps, the controller at 1 kHz), with each engine's realtime factor (simulated time up to the run's
    end over wall time; the MuJoCo walk may end early, docs/howto/mujoco.md) and the same with the
    decisions' wall time (their records' ``wall_time``) taken out (``loop_realtime_factor``: the engine's
    own speed), and bare
    ``mujoco.mj_step`` calls at the same time step: their cost (``mj_step_us``) and realtime factor
    (``bare_realtime_factor``). Each engine first walks one step untimed, so that the timed walk measures its
    loop, not its start-up (the MuJoCo model built from the URDF, the compiled ticks loaded). None without the
    mujoco package."""
    try:
        import mujoco

        from lcw.engines import MujocoEngine, MujocoSettings, MujocoWalker
    except ImportError:
        return None
    settings = MujocoSettings(timestep=1e-3, control_rate=1000.0)
    options = WalkOptions(steps=steps, torso_offset=offset, torso_rate=rate)
    out: dict = {"timestep_s": settings.timestep, "control_rate_hz": settings.control_rate}
    for name, engine in (("lcw", None), ("mujoco", MujocoEngine(settings))):
        run_walk(spec, walker, dataclasses.replace(options, steps=1), engine=engine)  # start-up, untimed
        rep = run_walk(spec, walker, options, engine=engine)
        simulated = float(rep.result.trajectory.t[-1]) if len(rep.result.trajectory.t) else 0.0
        log = getattr(rep.controller, "log", None)
        deciding = sum(d.wall_time for d in log.decisions) if log is not None else 0.0
        out[name] = {
            "status": rep.result.status,
            "steps": len(rep.rows),
            "simulated_s": simulated,
            "wall_s": rep.wall_time,
            "realtime_factor": simulated / rep.wall_time,
            "decisions_wall_s": deciding,
            "loop_realtime_factor": simulated / (rep.wall_time - deciding),
            "compiled_ticks": rep.result.stats.get("compiled_ticks", 0),
            "control_ticks": rep.result.stats.get("control_ticks", 0),
        }
    mw = MujocoWalker(walker, settings)
    data = mw.new_data()
    q, dq = from_section(spec.z_guess)
    mw.set_state(data, q, dq)
    n = 2000
    t_step = min(timeit.repeat(lambda: mujoco.mj_step(mw.model, data), repeat=3, number=n)) / n
    out["mj_step_us"] = 1e6 * t_step
    out["bare_realtime_factor"] = settings.timestep / t_step
    out["mujoco_version"] = mujoco.__version__
    return out


def family_timings(walker: Walker) -> dict:
    """Wall time (and the process's CPU time) of the gait family built cold (an empty cache directory), and
    the wall time of loading it from the cache; whether the loaded family equals the built one."""
    import tempfile

    from lcw.gait import gait_family

    with tempfile.TemporaryDirectory() as cache:
        t0, c0 = time.perf_counter(), time.process_time()
        built = gait_family(walker, cache_dir=cache)
        t1, c1 = time.perf_counter(), time.process_time()
        loaded = gait_family(walker, cache_dir=cache)
        t2 = time.perf_counter()
    same = [m.gait.torso_post.tolist() for m in built.members] == [
        m.gait.torso_post.tolist() for m in loaded.members
    ]
    return {
        "members": len(built.members),
        "speed_range": list(built.speed_range),
        "cold_s": t1 - t0,
        "cold_cpu_s": c1 - c0,
        "cached_s": t2 - t1,
        "cold_over_cached": (t1 - t0) / (t2 - t1),
        "loaded_equals_built": same,
    }


def family_line(fam: dict, cpu: str) -> str:
    """The family's timings, as printed."""
    return (
        f"  {fam['members']} orbits, {fam['speed_range'][0]:.2f}-{fam['speed_range'][1]:.2f} m/s: cold "
        f"{fam['cold_s']:.1f} s ({fam['cold_cpu_s']:.1f} s of CPU), cached {1e3 * fam['cached_s']:.0f} ms "
        f"({fam['cold_over_cached']:.0f}x); loaded = built: {fam['loaded_equals_built']} (CPU: {cpu})"
    )


def engine_lines(engines: dict) -> list[str]:
    """The engines' walks and the bare step, as printed."""
    lines = []
    for name in ("lcw", "mujoco"):
        e = engines[name]
        lines.append(
            f"  {name}: {e['steps']} steps ({e['status']}), {e['simulated_s']:.2f} s simulated in "
            f"{e['wall_s']:.2f} s, realtime factor {e['realtime_factor']:.2f} "
            f"({e['loop_realtime_factor']:.1f} with the {e['decisions_wall_s']:.2f} s of decisions taken out)"
        )
    m = engines["mujoco"]
    lines.append(f"  MuJoCo: {m['compiled_ticks']} of {m['control_ticks']} control ticks compiled")
    lines.append(
        f"  one bare mj_step: {engines['mj_step_us']:.1f} us, "
        f"realtime factor {engines['bare_realtime_factor']:.0f} at {1e3 * engines['timestep_s']:g} ms steps "
        f"(MuJoCo {engines['mujoco_version']})"
    )
    return lines
