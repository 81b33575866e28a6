"""``adp export``: results files (JSON Lines of run records) to the paper's tables.

Registered through the ``adp.commands`` entry point; :func:`register` only builds the parser,
the handler does the work.  Warnings about the data (truncated lines, duplicates, uneven run
counts, missing methods) go to stderr as ``adp export: warning: ...``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from adp.errors import AdpError

if TYPE_CHECKING:
    from adp.evaluation.records import RunRecord

_SUFFIX_FORMATS = {".md": "md", ".tex": "tex", ".csv": "csv"}


def _float_list(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    if not values or any(not (v > 0 and v < float("inf")) for v in values):
        raise argparse.ArgumentTypeError(f"expected positive speeds in m/s, got {text!r}")
    return values


def _name_list(text: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated method names, got {text!r}")
    return names


def parse_ids(text: str) -> list[int]:
    """``"0,4,10-12"`` -> ``[0, 4, 10, 11, 12]``; ranges are inclusive."""
    out: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"bad world id {part!r} in {text!r}; expected e.g. 0,4,10-12"
            ) from None
        if a < 0 or b < a:
            raise argparse.ArgumentTypeError(f"bad world id range {part!r} in {text!r}")
        out.extend(range(a, b + 1))
    if not out:
        raise argparse.ArgumentTypeError(f"expected world ids, got {text!r}")
    return out


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "export",
        help="turn evaluation results (JSONL) into the paper's tables (Markdown, LaTeX, CSV)",
        description=(
            "Aggregate run records with the paper's protocol (per world: drop the n//4 best and "
            "n//4 worst runs by score, average the rest, a failed run counting 50 s; then average "
            "over worlds) and print a table like the paper's Table I (main), II (hard50) or III "
            "(ablation)."
        ),
    )
    p.add_argument(
        "files", nargs="+", metavar="FILE", help="results files (.jsonl or .jsonl.gz), merged"
    )
    p.add_argument(
        "--format",
        choices=("md", "tex", "csv"),
        default=None,
        help="output format: md (README), tex (booktabs, as in the paper), csv (one line per "
        "method and speed); default: from the --out suffix, else md",
    )
    p.add_argument(
        "--out", metavar="PATH", default=None, help="write the table here (default: stdout)"
    )
    p.add_argument(
        "--speeds",
        type=_float_list,
        default=None,
        metavar="S1,S2,...",
        help="max speeds (m/s) to show, e.g. 1.0,1.5,2.0 (default: every speed in the files)",
    )
    p.add_argument(
        "--methods",
        type=_name_list,
        default=None,
        metavar="A,B,...",
        help="methods to show (rows stay in the paper's order; default: every method in the "
        "files, the ablation variants only in --table ablation)",
    )
    p.add_argument(
        "--table",
        choices=("main", "hard50", "ablation"),
        default="main",
        help="main: Table I (5 metrics); hard50: Table II on the hard50 worlds; ablation: Table "
        "III (ADP's runs fill the ADP-Dec and ADP-75 rows when those have none of their own)",
    )
    p.add_argument(
        "--ids",
        type=parse_ids,
        default=None,
        metavar="IDS",
        help="restrict to these world ids, e.g. 0,4,10-20 (for hard50: instead of the hard50 split)",
    )
    add_robot_arguments(p, "a table shows one; default: the files' only one")
    p.set_defaults(func=run_export)


def add_robot_arguments(p: argparse.ArgumentParser, why: str) -> None:
    """--plant and --compute-scale: select the runs of one robot (``select_robot``)."""
    from typing import get_args

    from adp.config.schema import Plant

    p.add_argument(
        "--plant",
        choices=get_args(Plant),
        default=None,
        help=f"only the runs on this robot ({why})",
    )
    p.add_argument(
        "--compute-scale",
        type=float,
        default=None,
        help="only the runs at this compute scale of the barn plant's latency",
    )


def hard50_ids() -> list[int]:
    """The hard50 split from ``adp.worlds.splits`` (imported only when needed)."""
    name = "adp.worlds.splits"
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        raise AdpError(
            f"--table hard50 needs {name}.split_ids('hard50'), which is not available yet; "
            "pass the world ids with --ids"
        ) from None
    split_ids = getattr(module, "split_ids", None)
    if split_ids is None:
        raise AdpError(f"{name} has no split_ids(); pass the world ids with --ids")
    return [int(i) for i in split_ids("hard50")]


def run_export(args: argparse.Namespace) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            text, fmt = _export(args)
        finally:
            for w in caught:
                print(f"adp export: warning: {w.message}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(text)
    else:
        _write_atomic(Path(args.out), text)
        print(f"adp export: wrote {args.table} table ({fmt}) to {args.out}", file=sys.stderr)
    return 0


def _export(args: argparse.Namespace) -> tuple[str, str]:
    from adp.evaluation.records import ResultsError
    from adp.evaluation.results_file import read_records
    from adp.evaluation.tables import HARD50_SOURCE, build_table, render

    fmt = args.format
    if fmt is None:
        suffix = Path(args.out).suffix.lower() if args.out else ""
        fmt = _SUFFIX_FORMATS.get(suffix, "md")
    records = []
    for f in args.files:
        got = read_records(f)
        if not got:
            raise ResultsError(f"{f}: empty results file (no records)")
        records.extend(got)
    records = select_robot(records, args.plant, args.compute_scale)
    ids: Sequence[int] | None = args.ids
    source = "--ids"
    if args.table == "hard50" and ids is None:
        ids, source = hard50_ids(), HARD50_SOURCE
    table = build_table(
        records,
        kind=args.table,
        speeds=args.speeds,
        methods=args.methods,
        world_ids=ids,
        world_ids_source=source,
    )
    return render(table, fmt), fmt


def select_robot(
    records: list[RunRecord], plant: str | None, compute_scale: float | None
) -> list[RunRecord]:
    """The records of one plant (and compute scale) when asked; ResultsError if none is left."""
    from adp.evaluation.records import ResultsError

    kept = [
        r
        for r in records
        if (plant is None or r.plant == plant)
        and (compute_scale is None or r.compute_scale == compute_scale)
    ]
    if not kept:
        have = sorted({(r.plant, r.compute_scale) for r in records})
        raise ResultsError(
            f"no runs on plant {plant or 'any'} at compute scale "
            f"{'any' if compute_scale is None else f'{compute_scale:g}'}; the files have "
            + ", ".join(f"{p} ({c:g})" for p, c in have)
        )
    return kept


def _write_atomic(path: Path, text: str) -> None:
    # Readers (a README build, LaTeX) never see a half-written table: temp file, then rename.
    from adp.evaluation.records import ResultsError
    from adp.fileio import atomic_write_text

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot write ({exc.strerror})") from None
