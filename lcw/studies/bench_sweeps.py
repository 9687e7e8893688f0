"""The sweep benchmark (``scripts/bench.py --sweeps``, on all cores): a 20-case basin sweep
(:mod:`lcw.sweeps.campaign`) in this process, and on a Dask LocalCluster of 1 and of 2 worker processes,
each started cold (the workers import lcw and build their walker and controller) and again warm.

It gives the speed-up of 2 workers over 1, the overhead of Dask over the in-process loop, the workers' time
outside the cases (scheduling, transfers, idle: 1 - the cases' summed wall times / (workers x the sweep's wall
time)), and the cost of a case with and without the per-process cache.
"""

from __future__ import annotations

import json
import math
import os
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
    report["speedup_2_over_1_workers"] = runs[1]["warm_s"] / runs[2]["warm_s"]
    report["speedup_2_workers_over_in_process"] = t_local / runs[2]["warm_s"]
    report["dask_overhead_1_worker"] = runs[1]["warm_s"] / t_local - 1.0
    return report


def sweep_lines(report: dict) -> list[str]:
    """The sweep benchmark's table, as printed."""
    runs, load = report["dask"], report["load_average_1min"]
    lines = [
        "| metric | value |",
        "|---|---|",
        f"| speed-up, 2 workers over 1 (warm) | {report['speedup_2_over_1_workers']:.2f} |",
        f"| speed-up, 2 workers over this process | {report['speedup_2_workers_over_in_process']:.2f} |",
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
