"""The ``gslbench`` command line: argument parsing and dispatch to the command modules.

Exit status: 0 success, 2 bad input (one line on stderr, no traceback), 1 anything else.
"""

from __future__ import annotations

import argparse
import os
import sqlite3
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Sequence

from gslbench.datasets.errors import InputError


def _non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def installed_version() -> str:
    """The installed gslbench distribution's version (``"unknown"`` when it is not installed)."""
    try:
        return version("gslbench")
    except PackageNotFoundError:
        return "unknown"


def _compare(args: argparse.Namespace) -> int:
    from gslbench.benchmark.cli.compare_command import compare_command

    return compare_command(args.a, args.b, subset=args.subset)


def _table(args: argparse.Namespace) -> int:
    from gslbench.benchmark.cli.table_command import table_command

    return table_command(args.dirs, by=args.by, fmt=args.format, variants=args.variants, vs=args.vs)


def _leaderboard(args: argparse.Namespace) -> int:
    from gslbench.benchmark.cli.leaderboard_command import leaderboard_command

    return leaderboard_command(args.reports, args.out)


def _rooms(args: argparse.Namespace) -> int:
    from gslbench.benchmark.cli.rooms_command import rooms_command

    return rooms_command(args.sources)


def _segment(args: argparse.Namespace) -> int:
    from gslbench.benchmark.cli.segment_command import segment_command

    return segment_command(args.building, method=args.method, out=args.out, force=args.force, map_name=args.map)


def _segment_score(args: argparse.Namespace) -> int:
    from gslbench.benchmark.report.segmentation import segmentation_study

    return segmentation_study(args.buildings, args.select, args.out)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``gslbench`` subcommand."""
    parser = argparse.ArgumentParser(prog="gslbench", description="Global self-localization benchmark suite")
    parser.add_argument("--version", action="version", version=f"gslbench {installed_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    gen = sub.add_parser("generate", help="generate the data sets of a config's [dataset] table")
    gen.add_argument("config", nargs="?", type=Path, help="benchmark config TOML (default: the paper's protocol)")
    gen.add_argument("--out", type=Path, required=True, help="output .npz file")

    show = sub.add_parser("show", help="draw a room (or a building), its trajectories, mapped points and character")
    show.add_argument("room", help="room name (a built-in one, e.g. office-a, or one of the --rooms folder), "
                                   "or BUILDING[:ROOM]: a building folder (or a folder name in --buildings) and a room number")
    show.add_argument("--buildings", help="folder of building folders (ROS maps) that BUILDING is looked up in")
    show.add_argument("--doors", choices=("closed", "open"), help="buildings: what the sonar sees (default: the config's, else closed)")
    show.add_argument("--furniture", choices=("none", "drawn", "generated"),
                      help="buildings: the test furniture drawn (default: the config's test_furniture, else none)")
    show.add_argument("--graph", action="store_true",
                      help="buildings: also draw the room graph (rooms, doors) on the map, as graph.png beside the figure")
    show.add_argument("--rooms", default="builtin", help='"builtin" or a folder of room files')
    show.add_argument("--config", type=Path, help="take corruption and sonar settings from this config")
    show.add_argument("--seed", type=_non_negative_int, default=0, help="seed of the simulated runs (>= 0)")
    show.add_argument("--out", type=Path, help="output PNG (default: ROOM.png)")

    sub.add_parser("methods", help="list the registered methods, their parameters, defaults and constraints")
    sub.add_parser("sources", help="list the registered data sources, their [dataset] keys and robustness axes")

    check = sub.add_parser("check", help="check a registered method against the Method contract (for plugin authors)")
    check.add_argument("method", help="registered method name (see `gslbench methods`)")

    run = sub.add_parser("run", help="run a benchmark config")
    run.add_argument("config", type=Path)
    run.add_argument("--out", type=Path, required=True, help="output directory (results.sqlite, results.csv, report)")
    run.add_argument("--jobs", type=int, help="parallel local workers (overrides [execution].jobs)")
    run.add_argument("--scheduler", help="tcp://host:port of a Dask scheduler (overrides [execution])")
    run.add_argument("--force", action="store_true", help="accept a changed config in an existing OUT; its old rows are kept beside the new ones")
    run.add_argument("--quiet", action="store_true", help="log lines instead of a progress bar")
    run.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    run.add_argument("--method", metavar="NAME", help="run only the [[method]] entries of this name")
    run.add_argument("--fail-fast", action="store_true",
                     help="stop at the first failed cell and print its full traceback (also in OUT/errors.log)")
    run.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                     help="wait up to SECONDS for another run on the same OUT to finish (default: refuse at once)")

    tune = sub.add_parser("tune", help="tune every method of a tuning config: the same seeded search and trial budget for each")
    tune.add_argument("config", type=Path, help="a tuning config (tuning seeds 90-99 only; one value per parameter)")
    tune.add_argument("--budget", type=int, required=True, metavar="N", help="trials per method (the same for every method)")
    tune.add_argument("--out", type=Path, required=True, help="output directory (results.sqlite, trials.csv, report.md)")
    tune.add_argument("--jobs", type=int, help="parallel local workers for a trial's cells (overrides [execution].jobs)")
    tune.add_argument("--force", action="store_true", help="accept an OUT that holds another config's results; its rows are kept")
    tune.add_argument("--quiet", action="store_true", help="log lines instead of progress bars")
    tune.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                      help="wait up to SECONDS for another run on the same OUT to finish (default: refuse at once)")

    rep = sub.add_parser("report", help="write the markdown report of a results directory")
    rep.add_argument("dir", type=Path)
    rep.add_argument("--out", type=Path, help="report path (default: DIR/report.md)")
    rep.add_argument("--config-dir", type=Path, metavar="FOLDER",
                     help="a committed report (no results.sqlite): the folder its config file was in when it ran; "
                          "the printed config's relative paths are read against it (default: DIR)")

    cmp = sub.add_parser("compare", help="compare the results (predictions, accuracies; not timings) of two OUT folders")
    cmp.add_argument("a", type=Path, help="an OUT folder (or a committed report folder)")
    cmp.add_argument("b", type=Path, help="the reference to compare it with, e.g. reports/paper")
    cmp.add_argument("--subset", action="store_true",
                     help="A is a partial run: exit 0 when every row of A is in B and identical (B's other rows "
                          "are counted, not compared)")
    cmp.set_defaults(handler=_compare)

    table = sub.add_parser("table", help="results as a table: accuracy ± CI, cost, sets, per variant, room or condition")
    table.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="OUT folders or committed report folders")
    table.add_argument("--by", choices=("method", "room", "condition"), default="method", help="rows (default: method)")
    table.add_argument("--format", choices=("md", "csv", "latex"), default="md", help="output format (default: md)")
    table.add_argument("--variants", choices=("best", "all"), default="best",
                       help="--by room|condition: each method's best variant (default) or every variant")
    table.add_argument("--vs", metavar="BEST", default=None,
                       help="add the exact McNemar test of every variant against BEST on the same test sets "
                            "(best, a variant label or a method name; --by method only)")
    table.set_defaults(handler=_table)

    board = sub.add_parser("leaderboard", help="REPORTS/README.md: the best method of every report folder, linked")
    board.add_argument("reports", nargs="?", type=Path, default=Path("reports"), help="folder of report folders (default: reports)")
    board.add_argument("--out", type=Path, help="output markdown (default: REPORTS/README.md)")
    board.set_defaults(handler=_leaderboard)

    rooms = sub.add_parser("rooms", help="list the rooms of a room set: size, obstacles, lookalikes")
    rooms.add_argument("sources", nargs="*", metavar="SOURCE",
                       help='"builtin" (default) or a folder of room files; several mix them as rooms = [...] does')
    rooms.set_defaults(handler=_rooms)

    seg = sub.add_parser("segment", help="an automatic rooms.png for a building folder (room segmentation of its map)")
    seg.add_argument("building", type=Path, help="a building folder: a map yaml (e.g. as map_saver wrote it) and its image")
    seg.add_argument("--method", choices=("morphological", "distance", "voronoi"), default="morphological",
                     help="segmentation method of Bormann et al. 2016 (default: morphological)")
    seg.add_argument("--out", type=Path, help="output PNG (default: BUILDING/rooms.png, which `gslbench run` then uses)")
    seg.add_argument("--force", action="store_true", help="replace a rooms.png that this command did not write (hand-labelled)")
    seg.add_argument("--map", metavar="NAME.yaml", help="the map yaml when the folder holds several")
    seg.set_defaults(handler=_segment)

    score = sub.add_parser("segment-score", help="segmentations scored against hand-labelled rooms.png (recall, precision)")
    score.add_argument("buildings", type=Path, help="folder of building folders with rooms.png (e.g. ../shared/buildings)")
    score.add_argument("--select", nargs="+", required=True, metavar="NAME", help="the buildings to score (explicit)")
    score.add_argument("--out", type=Path, required=True, help="output folder (scores.csv, report.md, figures)")
    score.set_defaults(handler=_segment_score)

    perf = sub.add_parser("perf", help="speed benchmarks, printed as ratios measured side by side")
    perf.add_argument("sections", nargs="*", help="sections to run (default: all)")
    perf.add_argument("--sets", type=int, default=None, help="recall: test sets timed per N (default 60)")
    perf.add_argument("--n", default=None, help="recall: room counts, comma-separated, 'all' for every room (default 10,20,30,100,all)")
    perf.add_argument("--methods", default=None, help="recall: the methods timed, comma-separated (default: every one)")
    perf.add_argument("--repeat", type=int, default=None,
                      help="recall: passes over the test sets per variant, the least time kept (default 1)")
    return parser


def dispatch(args: argparse.Namespace) -> int:
    """Run one parsed subcommand; return its exit status."""
    handler = getattr(args, "handler", None)
    if handler is not None:  # the subcommands that name their handler (set_defaults)
        return handler(args)
    if args.command == "generate":
        from gslbench.benchmark.cli.dataset_commands import generate_command

        return generate_command(args.config, args.out)
    if args.command == "show":
        from gslbench.benchmark.cli.dataset_commands import show_command

        return show_command(args.room, rooms=args.rooms, config=args.config, seed=args.seed, out=args.out,
                            buildings=args.buildings, doors=args.doors, furniture=args.furniture, graph=args.graph)
    if args.command == "methods":
        from gslbench.benchmark.cli.methods_command import methods_command

        return methods_command()
    if args.command == "sources":
        from gslbench.benchmark.cli.sources_command import sources_command

        return sources_command()
    if args.command == "check":
        from gslbench.benchmark.cli.check_command import check_command

        return check_command(args.method)
    if args.command == "run":
        from gslbench.benchmark.cli.run_command import run_command

        return run_command(
            args.config, args.out, jobs=args.jobs, scheduler=args.scheduler,
            force=args.force, quiet=args.quiet, report=not args.no_report, wait=args.wait,
            method=args.method, fail_fast=args.fail_fast,
        )
    if args.command == "tune":
        from gslbench.benchmark.cli.tune_command import tune_command

        return tune_command(args.config, args.out, args.budget, jobs=args.jobs, force=args.force, quiet=args.quiet,
                            wait=args.wait)
    if args.command == "report":
        from gslbench.benchmark.report.writer import write_report

        print(write_report(args.dir, args.out, args.config_dir))
        return 0
    if args.command == "perf":
        from gslbench.benchmark.perf.command import perf_command

        return perf_command(args.sections, sets=args.sets, sizes=args.n, methods=args.methods, repeat=args.repeat)
    raise AssertionError(args.command)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gslbench`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return dispatch(args)
    except InputError as exc:
        print(f"gslbench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except sqlite3.DatabaseError as exc:  # the store names its file (db_guard); this is a last resort
        print(f"gslbench {args.command}: error: results database: {exc}; check the file and its folder "
              "(nothing was removed)", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout went away (`gslbench table ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error when Python flushes
        return 1
    except OSError as exc:  # a path the user gave cannot be read or written
        where = f" {exc.filename}:" if exc.filename else ""  # the write layer names the file of a failed write
        print(f"gslbench {args.command}: error:{where} {exc.strerror or exc}; check the path, its permissions and the free space",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gslbench {args.command}: interrupted", file=sys.stderr)
        return 130
    except SystemError as exc:  # Ctrl-C inside a compiled kernel surfaces as SystemError
        from gslbench.benchmark.harness.signals import interrupt_of

        if interrupt_of(exc) is None:
            raise
        print(f"gslbench {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
