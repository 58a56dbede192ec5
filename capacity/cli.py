"""``capacity`` command line: ``capacity run`` (capacity study) and ``capacity sbd`` (SBD).

``capacity run [STUDY] [--out DIR] [--jobs N]`` runs a capacity study;
``capacity sbd CONFIG.toml [--json] [--plot FILE.png]`` computes the statistical safe braking
distance of Thurston ch. 5-7 (CONFIG: ``capacity.sbd_config``; chart: ``capacity.sbd_chart``).

Exit codes: 0 done; 1 a safety invariant failed or SUMO could not run; 2 bad input (one
line naming the file and the field, nothing written).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from capacity.charts import headway_chart
from capacity.errors import SafetyViolation, StudyError
from capacity.ieee1698 import sbd_breakdown
from capacity.report import console_table, write_tables
from capacity.runspec import corridor_for, corridor_of, sbd_of
from capacity.sbd_chart import check_chart_path
from capacity.sbd_config import load_sbd_study
from capacity.sbd_report import evaluate_sbd, sbd_json, sbd_text, write_plot
from capacity.study import QUICKSTART, Study, load_study
from capacity.sweep import plans_of, run_study
from networks.build import build_network
from networks.lrt import CorridorSpec


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="capacity", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a capacity study (the quickstart by default)")
    run.add_argument("study", nargs="?", type=Path, default=QUICKSTART)
    run.add_argument("--out", type=Path, default=None, help="output folder")
    run.add_argument("--jobs", type=int, default=None, help="worker processes")
    sbd = sub.add_parser("sbd", help="statistical safe braking distance (Thurston ch. 5-7)")
    sbd.add_argument("config", type=Path, help="CONFIG.toml (see README)")
    sbd.add_argument("--json", action="store_true", help="print one JSON object")
    sbd.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                     help="write the probability-of-overrun chart (Figure 27)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "sbd":
            return _sbd(args.config, args.json, args.plot)
        return _study(args.study, args.jobs, args.out)
    except StudyError as exc:
        print(f"capacity: error: {exc}", file=sys.stderr)
        return 2
    except SafetyViolation as exc:
        print(f"capacity: safety violation: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:  # netconvert failed or a worker process died
        print(f"capacity: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # stdout closed early (``| head``): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def _study(path: Path, jobs: int | None, out: Path | None) -> int:
    """``capacity run``: check the study, its corridors and output folder, then run it."""
    study = _with_jobs(path, load_study(path), jobs)
    corridors = _corridors(path, study)
    return _run(path, study, corridors, _out_dir(path, study, out))


def _with_jobs(path: Path, study: Study, jobs: int | None) -> Study:
    if jobs is None:
        return study
    if jobs < 1:
        raise StudyError(str(path), "--jobs", "must be >= 1")
    simulation = study.simulation.model_copy(update={"jobs": jobs})
    return study.model_copy(update={"simulation": simulation})


def _corridors(path: Path, study: Study) -> list[CorridorSpec]:
    """The line without signals, then the line each scheme runs on (fixed block: signals)."""
    try:
        corridors = [corridor_of(study)]
    except ValueError as exc:
        raise StudyError(str(path), "network", str(exc)) from None
    for i, plan in enumerate(plans_of(study)):
        try:
            corridors.append(corridor_for(study, plan))
        except ValueError as exc:
            key = "block_length_m" if plan.signal_positions_m is None else "signal_positions_m"
            raise StudyError(str(path), f"schemes[{i}].{key}", str(exc)) from None
    return corridors


def _out_dir(path: Path, study: Study, out: Path | None) -> Path:
    folder = out or Path(study.outputs.dir or Path("out") / study.name)
    field = "--out" if out is not None else "outputs.dir"
    for existing in (folder, *folder.parents):
        if existing.exists():
            if not existing.is_dir():
                raise StudyError(str(path), field, f"{existing} exists and is not a folder")
            break
    return folder


def _run(path: Path, study: Study, corridors: list[CorridorSpec], out_dir: Path) -> int:
    started = time.perf_counter()
    networks = {build_network(c).net_file for c in corridors}
    print(f"{study.name}: {len(study.schemes)} scheme(s) on {len(networks)} network(s)")
    corridor = corridors[0]
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        results = run_study(study, partial / "runs")
        sbd = sbd_breakdown(study.network.mas_mps, sbd_of(study))
        summary = write_tables(partial, results, sbd, _metadata(path, study, corridor))
        headway_chart(results, study.sweep.tolerance, partial / study.outputs.chart,
                      f"{study.name}: minimum headway per signalling scheme")
        if out_dir.exists():
            shutil.rmtree(out_dir)
        partial.rename(out_dir)
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    print(console_table(summary))
    print(f"results in {out_dir}/ ({time.perf_counter() - started:.1f} s)")
    return 0


def _metadata(path: Path, study: Study, corridor: CorridorSpec) -> dict[str, object]:
    return {
        "study_file": str(path),
        "study": study.model_dump(mode="json"),
        "corridor": dataclasses.asdict(corridor),
        "seed": study.simulation.seed,
        "sumo_version": importlib.metadata.version("eclipse-sumo"),
        "randomness": "none: trains and SUMO are deterministic (sigma=0, speedDev=0); "
                      "the seed is passed to SUMO as --seed",
    }


def _sbd(config: Path, as_json: bool, plot: Path | None) -> int:
    """``capacity sbd``: check CONFIG and --plot first, then evaluate and report."""
    study = load_sbd_study(config)
    if plot is not None:
        try:
            check_chart_path(plot)
        except ValueError as exc:
            raise StudyError(str(config), "--plot", str(exc)) from None
    result = evaluate_sbd(study)
    if plot is not None:
        write_plot(config, plot, study, result)
    if as_json:
        print(json.dumps(sbd_json(config, study, result), indent=2))
    else:
        print(sbd_text(config, study, result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
