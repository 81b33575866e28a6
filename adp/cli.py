"""The ``adp`` command.

Subcommands are registered through the ``adp.commands`` entry-point group (see pyproject.toml):
each entry names a ``register(subparsers)`` function that adds one subcommand and sets its
handler as ``func``.  The library's own commands and those of ``actors/``, ``learner/`` and
``cluster/`` come in the same way, so ``adp/`` never imports those packages.  Register
functions must be cheap: heavy imports (torch, pybullet) belong inside the handlers.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

from adp.errors import AdpError


class _Version(argparse.Action):
    """``--version``: the version and the commit, found only when asked (git may be run)."""

    def __init__(self, option_strings: list[str], dest: str, **kw: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print the version and commit")

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from adp.version import version_text

        print(version_text())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="adp",
        description="Adaptive Dynamics Planning: planners, BARN simulation, distributed TD3 training.",
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for ep in sorted(entry_points(group="adp.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except AdpError as exc:
        print(f"adp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"adp {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


def entry() -> int:
    """The ``adp`` program (the console script and ``python -m adp.cli``): :func:`main`, then,
    however it ended, the stop signals ignored while the interpreter exits (see
    :func:`adp.jobenv.ignore_stop_signals`; not in :func:`main`, which the tests call
    in-process).  A command's own block of handled stop signals also ends in ignoring them
    (:func:`adp.jobenv.exit_ignoring_stop_signals`), so that none comes between its end and
    this one."""
    from adp.jobenv import exit_ignoring_stop_signals

    exit_ignoring_stop_signals()
    try:
        return main()
    finally:
        from adp.jobenv import ignore_stop_signals

        ignore_stop_signals()


if __name__ == "__main__":
    sys.exit(entry())
