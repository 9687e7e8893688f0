"""The sweep benchmark (``scripts/bench.py --sweeps``, on all cores): a 20-case basin sweep
(:mod:`lcw.sweeps.campaign`) in this process, on 2 local worker processes (:mod:`lcw.sweeps.local`), and on
a Dask LocalCluster of 1 and of 2 worker processes, each started cold (the workers import lcw and build their
walker and controller) and again warm; and a whole sweep command (:func:`command_timings`: start-up, imports
and the compiled kernels' loading count) on 2 local workers against 1.

It gives the speed-up of 2 workers over 1, the overhead of Dask over the in-process loop, the workers' time
outside the cases (scheduling, transfers, idle: 1 - the cases' summed wall times / (workers x the sweep's wall
time)), the cost of a case with and without the per-process cache, and the whole command's speed-up.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from lcw.studies.machine import git_revision, machine_info

if TYPE_CHECKING:
    from lcw.controllers import ControllerRef


def _same_rows(a: dict, b: dict) -> bool:
    """Equal but for the wall time (NaN equal to NaN)."""
    return json.dumps({k: v for k, v in a.items() if k != "wall_time_s"}, sort_keys=True) == json.dumps(
        {k: v for k, v in b.items() if k != "wall_time_s"}, sort_keys=True
    )


def _busy(rows: list, seconds: float, workers: int) -> float:
    """The fraction of the workers' time spent inside the cases (the rest: scheduling, transfers, idle)."""
    return sum(r["wall_time_s"] for r in rows) / (workers * seconds)


def sweep_timings(ref: ControllerRef, steps: int, repeat: int, say: Callable[[str], None] = print) -> dict:
    """The sweep benchmark (module doc) of the controller ``ref`` (:class:`lcw.controllers.ControllerRef`),
    ``steps`` steps per case, the fastest of ``repeat`` warm sweeps; ``say`` reports each stage as it ends."""
    import logging

    from distributed import LocalCluster

    from lcw.controllers import clear_caches, shared_walker
    from lcw.studies.grids import basin_cases
    from lcw.sweeps.campaign import Sweep, SweepOptions, chunk_size
    from lcw.walks import walk_orbit

    machine = machine_info()
    say(
        f"machine: {machine['cpu']}, {machine['logical_cpus']} logical CPUs, affinity {machine['affinity']}; "
        f"lcw {git_revision()}; load average {os.getloadavg()[0]:.2f} (other jobs on the cores slow the "
        "workers down)"
    )
    load = [os.getloadavg()[0]]
    t0 = time.perf_counter()
    spec = ref.warm()
    setup = time.perf_counter() - t0
    centre = walk_orbit(spec, shared_walker()).z
    cases = basin_cases(ref, centre, np.linspace(-0.005, 0.005, 5), np.linspace(-0.03, 0.03, 4), steps)
    report: dict = {
        "machine": machine,
        "revision": git_revision(),
        "controller": spec.name,
        "cases": len(cases),
        "steps_per_case": steps,
        "setup_in_process_s": setup,
    }

    def timed(options: SweepOptions, times: int = 1) -> tuple[float, list]:
        """The fastest of ``times`` new sweeps of the cases, each timed from connecting to its last row."""
        best, rows = math.inf, []
        for _ in range(times):
            t = time.perf_counter()
            with Sweep(options) as sweep:
                got = sweep.run(cases)
            if time.perf_counter() - t < best:
                best, rows = time.perf_counter() - t, got
        return best, rows

    quiet = SweepOptions(progress=False)
    t_local, rows_local = timed(quiet, repeat)
    report["in_process_busy"] = _busy(rows_local, t_local, 1)
    say(
        f"in this process: {t_local:.2f} s for {len(cases)} cases ({t_local / len(cases):.3f} s per case; "
        f"setup before {setup:.2f} s); {100 * report['in_process_busy']:.1f} % of it inside the cases"
    )
    few = cases[:3]  # a case's cost with and without the per-process cache (walker, controller, kernels)
    t = time.perf_counter()
    for c in few:
        clear_caches()
        Sweep(quiet).run([c])
    t_cold_case = (time.perf_counter() - t) / len(few)
    t = time.perf_counter()
    for c in few:
        Sweep(quiet).run([c])
    t_warm_case = (time.perf_counter() - t) / len(few)
    say(
        f"one case: {t_cold_case:.3f} s building the walker and the controller first, {t_warm_case:.3f} s "
        f"from the per-process cache ({t_cold_case / t_warm_case:.1f}x)"
    )
    report.update(
        {"in_process_s": t_local, "case_without_cache_s": t_cold_case, "case_with_cache_s": t_warm_case}
    )
    t_cold, _ = timed(SweepOptions(workers=2, progress=False))
    t_warm, rows_warm = timed(SweepOptions(workers=2, progress=False), repeat)
    report["local_2_workers"] = {
        "cold_s": t_cold,
        "warm_s": t_warm,
        "rows_as_in_process": all(_same_rows(a, b) for a, b in zip(rows_local, rows_warm, strict=True)),
        "busy": _busy(rows_warm, t_warm, 2),
    }
    local = report["local_2_workers"]
    say(
        f"2 local workers (forked from this process, with its imports and caches): a first sweep "
        f"{t_cold:.2f} s, again {t_warm:.2f} s ({100 * local['busy']:.1f} % of the workers' time inside the "
        f"cases); rows as in this process: {local['rows_as_in_process']}"
    )
    runs = {}
    for n in (1, 2):
        t = time.perf_counter()
        with LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster:
            t_start = time.perf_counter() - t
            on_cluster = SweepOptions(scheduler=cluster.scheduler_address, progress=False)
            t_cold, _ = timed(on_cluster)
            t_warm, rows_warm = timed(on_cluster, repeat)
        same = all(_same_rows(a, b) for a, b in zip(rows_local, rows_warm, strict=True))
        runs[n] = {
            "cluster_start_s": t_start,
            "cold_s": t_cold,
            "warm_s": t_warm,
            "rows_as_in_process": same,
            "cases_per_task": chunk_size(len(cases), n),
            "busy": _busy(rows_warm, t_warm, n),
            "case_time_mean_s": sum(r["wall_time_s"] for r in rows_warm) / len(cases),
        }
        say(
            f"{n} Dask worker{'s' * (n > 1)}: cluster start {t_start:.2f} s, first sweep {t_cold:.2f} s "
            f"(workers import lcw and build their caches), again {t_warm:.2f} s "
            f"({runs[n]['case_time_mean_s']:.3f} s per case; {100 * runs[n]['busy']:.1f} % of the workers' "
            f"time inside the cases); {chunk_size(len(cases), n)} case(s) per task; rows as in this process: "
            f"{same}"
        )
    report["dask"] = runs
    load.append(os.getloadavg()[0])
    report["load_average_1min"] = load
    report["speedup_local_2_workers_over_in_process"] = t_local / report["local_2_workers"]["warm_s"]
    report["speedup_2_over_1_workers"] = runs[1]["warm_s"] / runs[2]["warm_s"]
    report["speedup_2_workers_over_in_process"] = t_local / runs[2]["warm_s"]
    report["dask_overhead_1_worker"] = runs[1]["warm_s"] / t_local - 1.0
    return report


COMMAND_GOAL = (1.8, 2.0)
"""(goal, aim) of the whole sweep command's speed-up on 2 local workers over 1."""


def command_timings(command: list[str], rounds: int, say: Callable[[str], None] = print) -> dict:
    """The whole sweep command ``command`` (a script and its arguments, without ``--workers`` and
    ``--table``) run by this Python with ``--workers 1`` and ``--workers 2``, in turn for ``rounds`` rounds
    (each into an empty table): every run's wall time from the process's start to its exit (s), their
    medians and the median of the rounds' ratios (``speedup_2_over_1``), with its goal and aim
    (:data:`COMMAND_GOAL`)."""
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as folder:
        for k in range(rounds):
            for workers in (1, 2):
                table = os.path.join(folder, f"r{k}-w{workers}.parquet")
                args = [sys.executable, *command, "--workers", str(workers), "--table", table]
                t = time.perf_counter()
                done = subprocess.run(args, capture_output=True, text=True, check=False)
                walls[workers].append(time.perf_counter() - t)
                if done.returncode not in (0, 1):  # 1: not every case converged, still a sweep
                    raise RuntimeError(f"{' '.join(args)} failed ({done.returncode}): {done.stderr[-500:]}")
            say(
                f"  round {k + 1}: --workers 1 {walls[1][-1]:.1f} s, --workers 2 {walls[2][-1]:.1f} s "
                f"({walls[1][-1] / walls[2][-1]:.2f}x)"
            )
    ratios = [a / b for a, b in zip(walls[1], walls[2], strict=True)]
    goal, aim = COMMAND_GOAL
    speedup = float(np.median(ratios))
    return {
        "command": command,
        "rounds": rounds,
        "wall_s": {str(n): w for n, w in walls.items()},
        "median_s": {str(n): float(np.median(w)) for n, w in walls.items()},
        "speedup_2_over_1": speedup,
        "goal": goal,
        "aim": aim,
        "meets_goal": speedup >= goal,
        "meets_aim": speedup >= aim,
    }


def command_lines(timings: dict) -> list[str]:
    """The whole command's speed-up, as printed (with its goal and aim)."""
    t = timings
    meets = "aim" if t["meets_aim"] else "goal" if t["meets_goal"] else "no"
    return [
        "| ratio | value | goal | aim | meets |",
        "|---|---|---|---|---|",
        f"| whole sweep command, --workers 2 over --workers 1 (median of {t['rounds']} rounds; "
        f"{t['median_s']['1']:.1f} s / {t['median_s']['2']:.1f} s) | {t['speedup_2_over_1']:.3f} "
        f"| >= {t['goal']:g} | >= {t['aim']:g} | {meets} |",
    ]


def sweep_lines(report: dict) -> list[str]:
    """The sweep benchmark's table, as printed."""
    runs, load = report["dask"], report["load_average_1min"]
    lines = [
        "| metric | value |",
        "|---|---|",
        "| speed-up, 2 local workers over this process (warm) "
        f"| {report['speedup_local_2_workers_over_in_process']:.2f} |",
        f"| speed-up, 2 Dask workers over 1 (warm) | {report['speedup_2_over_1_workers']:.2f} |",
        f"| speed-up, 2 Dask workers over this process | {report['speedup_2_workers_over_in_process']:.2f} |",
        "| Dask overhead, 1 worker against this process (warm) "
        f"| {100 * report['dask_overhead_1_worker']:+.1f} % |",
    ]
    for n in (1, 2):
        lines.append(
            f"| workers' time outside the cases, {n} worker{'s' * (n > 1)} | "
            f"{100 * (1 - runs[n]['busy']):.1f} % |"
        )
    lines += [
        f"| this process's time outside the cases | {100 * (1 - report['in_process_busy']):.1f} % |",
        f"| a case without / with the per-process cache | "
        f"{report['case_without_cache_s'] / report['case_with_cache_s']:.1f}x |",
        f"| load average (1 min) at the start, at the end | {load[0]:.2f}, {load[1]:.2f} |",
    ]
    return lines
