"""Parallel efficiency of the study runner: an 8-case study on 1 worker vs 2 workers.

    efficiency = T1 / (2 · T2)      (goal ≥ 0.9 on 2 free cores)

T1, T2 are the wall-clock times of ``run_study`` (planning, case processes, bookkeeping and tables
included) with ``jobs = 1`` and ``jobs = 2``. By default the cases use a CPU-bound fake solver defined
here (a busy loop of fixed work — ``forcing_steps × 20 000`` integer additions — not a sleep), so the
number measures the runner's overhead and the machine's ability to run two processes at once.
``--real`` uses the registered core solver (``mics_core.cases.incipient_motion.run``) on a short
version of the paper's case instead.

    python benchmarks/study_parallel.py                 # fake solver, ~2 s of work per case
    python benchmarks/study_parallel.py --work-steps 50 # lighter
    python benchmarks/study_parallel.py --real --forcing-steps 200
    python benchmarks/study_parallel.py --isolation inline   # cases in the (warm) worker processes

The machine's load average is printed with the result: on a shared machine other processes take
cores away and the efficiency drops for reasons that have nothing to do with the runner.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

LOOP_PER_STEP = 20_000


@dataclass
class BusyResult:
    time_series: dict
    events: dict
    statistics: dict
    output_path: Path | None


def busy_run(case, output_path=None, progress=None):
    """Fake solver: fixed CPU work proportional to ``case.forcing_steps``; NaN events."""
    total = 0
    for step in range(case.forcing_steps):
        for index in range(LOOP_PER_STEP):
            total += index ^ step
        if progress is not None and step % 10 == 0:
            progress(step, case.forcing_steps)
    steps = np.arange(1, case.forcing_steps + 1, dtype=float)
    dt = case.time_step or 2.0e-4
    series = {"step": steps, "time": steps * dt, "drag": np.full_like(steps, float(total % 7))}
    events = {"t_D": math.nan, "t_D_star": math.nan, "t_C1": math.nan, "t_C2": math.nan}
    return BusyResult(series, events, {}, None)


def make_study(name: str, cases: int, forcing_steps: int, directory: Path, real: bool, isolation: str = "subprocess"):
    from mics_study.spec import StudySpec

    ratios = [round(0.6 + 0.1 * index, 3) for index in range(cases)]
    case = {"forcing_steps": forcing_steps}
    if real:
        case["settling"] = {"max_time": 0.3}
    return StudySpec.model_validate({
        "name": name, "case": case,
        "sweep": {"axes": [{"path": "pressure_drop_ratio", "values": ratios}]},
        "execution": {"timeout": 3600, "isolation": isolation},
        "output": {"directory": str(directory), "time_series": False},
    })


def solver_seconds(directory: Path) -> float:
    """Σ of the solver wall-clock times recorded in the cases' result.json [s]."""
    import json

    return sum(json.loads(path.read_text())["elapsed_seconds"] for path in directory.glob("cases/*/result.json"))


def timed_run(jobs: int, arguments, root: Path) -> tuple[float, float]:
    from mics_study.runner import run_study

    directory = root / f"jobs{jobs}"
    study = make_study(f"bench{jobs}", arguments.cases, arguments.forcing_steps if arguments.real else arguments.work_steps, directory, arguments.real,
                       arguments.isolation)
    solvers = None if arguments.real else {"incipient_motion": f"{Path(__file__).resolve()}:busy_run"}
    clock = time.perf_counter()
    report = run_study(study, directory=directory, jobs=jobs, solvers=solvers)
    elapsed = time.perf_counter() - clock
    if report.failures:
        for failure in report.failures:
            print(f"  failed {failure.case_id}: {failure.message}", file=sys.stderr)
        raise SystemExit(1)
    return elapsed, solver_seconds(directory)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=8)
    parser.add_argument("--work-steps", type=int, default=1500, help="fake solver: work per case in units of 20 000 loop iterations")
    parser.add_argument("--real", action="store_true", help="use the core solver instead of the fake")
    parser.add_argument("--forcing-steps", type=int, default=200, help="--real: forcing steps per case")
    parser.add_argument("--repeat", type=int, default=1, help="repeat and keep the fastest of each")
    parser.add_argument("--isolation", choices=["subprocess", "inline"], default="subprocess",
                        help="case isolation (execution.isolation): a fresh process per case, or in the worker")
    arguments = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="mics-bench-") as temporary:
        root = Path(temporary)
        t1, solver1 = min(timed_run(1, arguments, root / f"r{i}") for i in range(arguments.repeat))
        t2, solver2 = min(timed_run(2, arguments, root / f"s{i}") for i in range(arguments.repeat))
    efficiency = t1 / (2.0 * t2)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    solver = "core solver" if arguments.real else f"fake busy loop ({arguments.work_steps} × {LOOP_PER_STEP} iterations per case)"
    print(f"study_parallel: {arguments.cases} cases, {solver}, isolation {arguments.isolation}, {os.cpu_count()} CPUs")
    print(f"  T1 (1 worker)  = {t1:7.2f} s   ({t1 / arguments.cases:.2f} s per case)")
    print(f"  T2 (2 workers) = {t2:7.2f} s")
    print(f"  solver time summed over cases: {solver1:.2f} s (1 worker), {solver2:.2f} s (2 workers; > the 1-worker sum when"
          f" the two workers do not each get a free core)")
    print(f"  runner overhead with 1 worker (T1 - solver time) = {t1 - solver1:.2f} s = {(t1 - solver1) / arguments.cases:.2f} s per case")
    print(f"  parallel efficiency T1/(2 T2) = {efficiency:.3f}   (goal >= 0.9)")
    print(f"  load average after the run: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
