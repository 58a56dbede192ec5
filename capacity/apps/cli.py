"""``capacity`` command line: run, validate, results (capacity studies), import-osm, sbd, ptc, etcs.

``capacity run [STUDY] [--out DIR] [--jobs N | --dask ADDRESS] [--force]`` runs a study
(capacity.apps.study_run), resuming from the runs a previous invocation finished;
``capacity validate STUDY`` checks it without running; ``capacity results OUT`` prints a
finished study's summary again; ``capacity import-osm FILE --out FOLDER [--line NAME]`` turns
an OSM file into a user-network folder (networks.osm_import);
``capacity sbd CONFIG.toml [--json] [--plot FILE.png]`` computes the statistical safe braking
distance of Thurston ch. 5-7 (``capacity.study.sbd_config``);
``capacity ptc CASE.toml [--json] [--plot FILE.png]`` predicts a freight train's PTC penalty and
emergency braking and the enforcement decisions, TTCI PBEA v3.3 (``capacity.apps.ptc_case``);
``capacity etcs CASE.toml [--json] [--curve] [--plot FILE.png]`` computes the ETCS permitted
speeds EBI, SBI, W and P by Friman's merged-table algorithm (``capacity.apps.etcs_case``).

Exit codes: 0 done; 1 a run failed (the others finish and are reported), SUMO could not run, or an
OS fault (a full or read-only disk: one line);
2 bad input (one line naming the file and the field, nothing written), or the output folder is
in use by another ``capacity run`` (capacity.run.folder_lock); 130 interrupted (SIGINT), 143
terminated (SIGTERM): the workers stopped, finished runs kept (capacity.apps.signals).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from capacity.apps import study_run
from capacity.apps.etcs_case import load_etcs_case
from capacity.apps.etcs_report import etcs_json, etcs_text
from capacity.apps.etcs_report import evaluate_case as evaluate_etcs_case
from capacity.apps.etcs_report import write_plot as write_etcs_plot
from capacity.apps.ptc_case import load_ptc_case
from capacity.apps.ptc_report import evaluate_case, ptc_json, ptc_text
from capacity.apps.ptc_report import write_plot as write_ptc_plot
from capacity.apps.sbd_report import evaluate_sbd, sbd_json, sbd_text, write_plot
from capacity.apps.signals import EXIT_SIGINT, EXIT_SIGTERM, Terminated, stop_on_signals
from capacity.apps.study_run import check_networks, executor_for
from capacity.core.errors import SafetyViolation, StudyError
from capacity.output.figures import check_chart_path
from capacity.output.sbd_parameters import sbd_parameters_frame, sbd_parameters_text
from capacity.run.executors import Simulate
from capacity.run.folder_lock import FolderBusy, locked_folder
from capacity.run.plans import line_notes, sbd_warnings
from capacity.run.results import TableError, load_table
from capacity.run.statistical_plans import statistical_sbds
from capacity.run.tables import console_table
from capacity.study.axes import describe_study, sweep_points
from capacity.study.load import QUICKSTART, load_study
from capacity.study.sbd_config import load_sbd_study
from capacity.study.schema import Study
from capacity.study.stock import traction_warning
from networks.osm_import import import_osm


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="capacity", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a capacity study (the quickstart by default)")
    run.add_argument("study", nargs="?", type=Path, default=QUICKSTART)
    run.add_argument("--out", type=Path, default=None, help="output folder")
    run.add_argument("--jobs", type=int, default=None, help="local worker processes")
    run.add_argument("--dask", default=None, metavar="SCHEDULER_ADDRESS",
                     help="run on a Dask distributed cluster instead")
    run.add_argument("--force", action="store_true", help="redo runs that already finished")
    validate = sub.add_parser("validate", help="check a study file without running it")
    validate.add_argument("study", type=Path)
    osm = sub.add_parser("import-osm", help="an OSM file to a user-network folder: the net, "
                         "its stops and a line.toml and a study per line it finds")
    osm.add_argument("osm", type=Path, help="the OSM file (.osm, .osm.xml, .osm.gz)")
    osm.add_argument("--out", type=Path, required=True, help="the folder to write")
    osm.add_argument("--line", action="append", default=[], metavar="NAME",
                     help="import only this line (its ref, e.g. S42, or name); repeatable")
    results = sub.add_parser("results", help="print a finished study's summary again")
    results.add_argument("out", type=Path, help="the study's output folder")
    sbd = sub.add_parser("sbd", help="statistical safe braking distance (Thurston ch. 5-7)")
    sbd.add_argument("config", type=Path, help="CONFIG.toml (docs/reference/sbd-config.md)")
    sbd.add_argument("--json", action="store_true", help="print one JSON object")
    sbd.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                     help="write the probability-of-overrun chart (Figure 27)")
    ptc = sub.add_parser("ptc", help="PTC braking enforcement prediction (TTCI PBEA v3.3)")
    ptc.add_argument("case", type=Path, help="CASE.toml (docs/reference/ptc-case.md)")
    ptc.add_argument("--json", action="store_true", help="print one JSON object")
    ptc.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                     help="write the speed-distance chart of the predicted profiles")
    etcs = sub.add_parser("etcs", help="ETCS braking curves EBI, SBI, W, P (Friman)")
    etcs.add_argument("case", type=Path, help="CASE.toml (docs/reference/etcs-case.md)")
    etcs.add_argument("--json", action="store_true", help="print one JSON object")
    etcs.add_argument("--curve", action="store_true",
                      help="add the EBI/SBI/W/P curves from the train to the last target")
    etcs.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                      help="write the speed-distance chart of the curves")
    return parser


def main(simulate: Simulate, argv: list[str] | None = None) -> int:
    """The command line; ``simulate`` runs one simulation (``capacity_cli`` passes SUMO's)."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            with stop_on_signals():
                return _run(args, simulate)
        return _COMMANDS[args.command](args)
    except StudyError as exc:
        print(f"capacity: error: {exc}", file=sys.stderr)
        return 2
    except SafetyViolation as exc:
        print(f"capacity: safety violation: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:  # netconvert failed or a worker process died
        print(f"capacity: error: {exc}", file=sys.stderr)
        return 1
    except Terminated:
        print("capacity: terminated; finished runs are kept, run again to resume",
              file=sys.stderr)
        return EXIT_SIGTERM
    except KeyboardInterrupt:
        print("capacity: interrupted; finished runs are kept, run again to resume",
              file=sys.stderr)
        return EXIT_SIGINT
    except BrokenPipeError:  # stdout closed early (``| head``): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a full or read-only disk, a folder it may not write
        print(f"capacity: error: {_os_error(exc)}", file=sys.stderr)
        return 1


def _os_error(exc: OSError) -> str:
    """``<file>: <reason>`` of an OS fault, as one line."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename else reason


def _run(args: argparse.Namespace, simulate: Simulate) -> int:
    """``capacity run``: check the study, its networks and output folder, then run it."""
    path: Path = args.study
    study = load_study(path)
    if args.jobs is not None and args.jobs < 1:
        raise StudyError(str(path), "--jobs", "must be >= 1")
    out_dir = _out_dir(path, study, args.out)
    n_networks, warnings = check_networks(path, study)
    _warn(path, study, warnings)
    n_points = len(sweep_points(study))
    print(f"{study.name}: {len(study.schemes)} scheme(s) x {n_points} sweep point(s) "
          f"on {n_networks} network(s)")
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        with locked_folder(out_dir):
            executor = executor_for(study, args.jobs, args.dask, simulate)
            outcome = study_run.run(path, study, out_dir, executor, args.force)
    except FolderBusy as exc:
        raise StudyError(str(path), "--out" if args.out else "outputs.dir", str(exc)) from None
    print(console_table(outcome.summary))
    print(sbd_parameters_text(sbd_parameters_frame(study.train_sbds(), statistical_sbds(study))))
    if outcome.failed_runs:
        print(f"{outcome.failed_runs} run(s) failed: see runs.csv and runs/*.failed/error.log",
              file=sys.stderr)
    print(f"results in {out_dir}/ ({outcome.wall_s:.1f} s)")
    return 1 if outcome.failed_runs else 0


def _validate(args: argparse.Namespace) -> int:
    """``capacity validate``: every check ``run`` makes before it simulates anything."""
    study = load_study(args.study)
    _, warnings = check_networks(args.study, study)
    print(describe_study(args.study, study))
    _warn(args.study, study, warnings)
    return 0


def _warn(path: Path, study: Study, network_warnings: Sequence[str]) -> None:
    """The study's warnings (capacity.run.plans.sbd_warnings, then its networks', then a train
    without traction data: capacity.study.stock.traction_warning) and its user line's notes
    (capacity.run.plans.line_notes), one line each on stderr."""
    traction = {s.name: traction_warning(s.name, s) for s in study.train_types()}
    for warning in (*sbd_warnings(study), *network_warnings, *filter(None, traction.values())):
        print(f"warning: {path}: {warning}", file=sys.stderr)
    for note in line_notes(study):
        print(f"note: {path}: network.folder: {note}", file=sys.stderr)


def _import_osm(args: argparse.Namespace) -> int:
    """``capacity import-osm``: netconvert the OSM file, then a line.toml and a study per
    line of its ptLines (networks.osm_import); the lines it wrote, one paragraph each."""
    path: Path = args.osm
    if not path.is_file():
        raise StudyError(str(path), "", "no such file")
    try:
        lines = import_osm(path, args.out, tuple(args.line))
    except ValueError as exc:
        raise StudyError(str(path), "", str(exc)) from None
    for line in lines:
        print(line.summary())
        print(f"    study: {args.out / (line.slug + '.study.toml')}")
    return 0


def _results(args: argparse.Namespace) -> int:
    """``capacity results OUT``: the summary of a finished study, from its tables."""
    try:
        summary = load_table(args.out, "summary")
        text = console_table(summary)
    except FileNotFoundError:
        raise StudyError(str(args.out), "", "no summary.parquet: not a finished study output"
                         ) from None
    except TableError as exc:
        raise StudyError(str(args.out), "", str(exc)) from None
    except (KeyError, AttributeError, TypeError, ValueError) as exc:  # another table's columns
        raise StudyError(str(args.out), "", f"summary.parquet is not a study summary "
                         f"({type(exc).__name__}: {exc})") from None
    print(text)
    try:
        print(sbd_parameters_text(load_table(args.out, "sbd_parameters")))
    except FileNotFoundError:  # a study output from before the table
        pass
    except (TableError, KeyError, AttributeError, TypeError, ValueError) as exc:
        print(f"capacity: warning: {args.out}: sbd_parameters.parquet not shown ({exc})",
              file=sys.stderr)
    return 0


def _out_dir(path: Path, study: Study, out: Path | None) -> Path:
    folder = out or Path(study.outputs.dir or Path("out") / study.name)
    field = "--out" if out is not None else "outputs.dir"
    for existing in (folder, *folder.parents):
        if existing.exists():
            if not existing.is_dir():
                raise StudyError(str(path), field, f"{existing} exists and is not a folder")
            break
    return folder


def _sbd(config: Path, as_json: bool, plot: Path | None) -> int:
    """``capacity sbd``: check CONFIG and --plot first, then evaluate and report."""
    study = load_sbd_study(config)
    _check_plot(config, plot)
    result = evaluate_sbd(study)
    if plot is not None:
        write_plot(config, plot, study, result)
    if as_json:
        print(json.dumps(sbd_json(config, study, result), indent=2))
    else:
        print(sbd_text(config, study, result))
    return 0


def _sbd_command(args: argparse.Namespace) -> int:
    return _sbd(args.config, args.json, args.plot)


def _check_plot(path: Path, plot: Path | None) -> None:
    """A --plot path must be writable in a known format before any work (else exit 2)."""
    if plot is not None:
        try:
            check_chart_path(plot)
        except ValueError as exc:
            raise StudyError(str(path), "--plot", str(exc)) from None


def _ptc(args: argparse.Namespace) -> int:
    """``capacity ptc``: check CASE and --plot first, then predict and report."""
    path: Path = args.case
    case = load_ptc_case(path)
    _check_plot(path, args.plot)
    try:
        prediction = evaluate_case(case)
    except ValueError as exc:  # the physics refused an input the CASE checks let through
        raise StudyError(str(path), "", str(exc)) from None
    if args.plot is not None:
        write_ptc_plot(path, args.plot, case, prediction)
    if args.json:
        print(json.dumps(ptc_json(path, case, prediction), indent=2))
    else:
        print(ptc_text(path, case, prediction))
    return 0


def _etcs(args: argparse.Namespace) -> int:
    """``capacity etcs``: check CASE and --plot first, then supervise and report."""
    path: Path = args.case
    case = load_etcs_case(path)
    _check_plot(path, args.plot)
    try:
        evaluation = evaluate_etcs_case(case, with_curves=args.curve or args.plot is not None)
    except ValueError as exc:  # the algorithm refused an input the CASE checks let through
        raise StudyError(str(path), "", str(exc)) from None
    if args.plot is not None:
        write_etcs_plot(path, args.plot, case, evaluation)
    if args.json:
        print(json.dumps(etcs_json(path, case, evaluation, curves=args.curve), indent=2))
    else:
        print(etcs_text(path, case, evaluation, curves=args.curve))
    return 0


_COMMANDS = {"validate": _validate, "import-osm": _import_osm, "results": _results,
             "sbd": _sbd_command, "ptc": _ptc, "etcs": _etcs}

