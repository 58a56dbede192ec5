"""Benchmark: the F2 validation harness over the four shipped train types, and µs per predict.

    python tests/benchmarks/bench_ptc_validation.py [--trials 200] [--seed 2024]

``capacity.ptc.validation.run_trials`` on ``studies/ptc/{unit,unit_aluminum_coal,manifest,
intermodal}.toml`` (their consists; uniform grades U(-1, 1) %, speeds U(20, 60) mph, default
spreads), then the per-type summary.  "µs/predict" times ``enforcement.predict`` (penalty and
emergency profile plus decision) for each case at its own speed on a level track, best of 3.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from machine import machine

from capacity.ptc.case import PtcCase, load_ptc_case
from capacity.ptc.enforcement import Target, predict
from capacity.ptc.validation import DEFAULT_SPREADS, run_trials, summary, uniform_grade_track

STUDIES = Path(__file__).resolve().parents[2] / "studies" / "ptc"
TYPES = ("unit", "unit_aluminum_coal", "manifest", "intermodal")


def us_per_predict(case: PtcCase, calls: int = 50, repeat: int = 3) -> float:
    """Best-of-``repeat`` mean time of one predict call, µs."""
    track, target = uniform_grade_track(0.0), (Target(1.0e6),)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(calls):
            predict(case.consist, track, 0.0, case.v_mph, case.brake, case.air, target,
                    loaded=case.loaded, power=case.power)
        best = min(best, (time.perf_counter() - t0) / calls)
    return 1e6 * best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="trials per train type")
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args(argv)
    cases = [load_ptc_case(STUDIES / f"{name}.toml") for name in TYPES]
    t0 = time.perf_counter()
    frame = run_trials(cases, args.trials, np.random.default_rng(args.seed))
    wall_s = time.perf_counter() - t0
    table = summary(frame)
    table["us_per_predict"] = [us_per_predict(c) for c in cases]
    print(f"machine : {machine(f'numpy {np.__version__}, pandas {pd.__version__}')}")
    print(f"workload: {args.trials} trials per type, seed {args.seed}, spreads {DEFAULT_SPREADS}")
    print(f"run_trials wall {wall_s:.1f} s ({1e3 * wall_s / len(frame):.1f} ms per trial)")
    with pd.option_context("display.width", 200, "display.max_columns", 20,
                           "display.float_format", "{:.1f}".format):
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
