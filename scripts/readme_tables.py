"""Keep the README's result tables equal to the committed outputs they show.

A block of the README between a line ``<!-- include PATH -->`` and the next ``<!-- end include
-->`` holds the content of PATH (relative to the repository). ``python scripts/readme_tables.py``
rewrites every block from its file; ``--check`` changes nothing and exits 1 naming the blocks
that differ (tests/test_readme_tables.py runs it, so a README that shows stale numbers fails the
tests).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
START = re.compile(r"<!-- include (\S+) -->")
END = "<!-- end include -->"
MARKER = re.compile(r"\s*<!--\s*(end\s*)?include\b")
"""A line that starts like either marker; one that matches this but neither exact form is an
error (a mistyped end marker would otherwise let a block run on over the next one).  Prose
that mentions a marker inside a line is left alone."""


class BlockError(ValueError):
    """A malformed include block, named by its line."""


def sync(text: str, root: Path) -> tuple[str, list[str]]:
    """`text` with every block replaced by its file's content, and the paths whose blocks
    changed.  A block naming a missing file is a FileNotFoundError naming the block; a marker
    that is malformed, an end without a start, a start inside a block or a block without an
    end is a BlockError naming the line."""
    stale: list[str] = []
    out: list[str] = []
    lines = text.splitlines(keepends=True)
    i = 0
    while i < len(lines):
        line = lines[i].rstrip("\n")
        m = START.fullmatch(line)
        if m is None:
            if line == END:
                raise BlockError(f"line {i + 1}: {END} without an include before it")
            if MARKER.match(line):
                raise BlockError(f"line {i + 1}: malformed include marker {line!r}")
            out.append(lines[i])
            i += 1
            continue
        path, first = m.group(1), i + 1
        j = first
        while j < len(lines) and lines[j].rstrip("\n") != END:
            if START.fullmatch(lines[j].rstrip("\n")) or MARKER.match(lines[j]):
                raise BlockError(
                    f"line {j + 1}: {lines[j].rstrip()!r} inside the block of {path} opened on "
                    f"line {first} (its {END} is missing or mistyped)"
                )
            j += 1
        if j == len(lines):
            raise BlockError(f"line {first}: the block of {path} has no {END}")
        try:
            content = (root / path).read_text()
        except FileNotFoundError:
            raise FileNotFoundError(
                f"README block <!-- include {path} -->: no file {path}"
            ) from None
        content = content.rstrip("\n") + "\n"
        if content != "".join(lines[first:j]):
            stale.append(path)
        out.append(f"<!-- include {path} -->\n{content}{END}")
        out.append("\n" if lines[j].endswith("\n") else "")
        i = j + 1
    return "".join(out), stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--readme", type=Path, default=REPO / "README.md")
    ap.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 if a block is stale"
    )
    args = ap.parse_args(argv)
    root = args.readme.resolve().parent
    text = args.readme.read_text()
    try:
        new, stale = sync(text, root)
    except (BlockError, FileNotFoundError) as exc:
        print(f"{args.readme}: {exc}", file=sys.stderr)
        return 2
    if args.check:
        for path in stale:
            print(f"{args.readme}: the block of {path} differs from the file", file=sys.stderr)
        if stale:
            print("run: python scripts/readme_tables.py", file=sys.stderr)
        return 1 if stale else 0
    if new != text:
        from adp.fileio import atomic_write_text

        atomic_write_text(args.readme, new)
    print(f"{len(stale)} block(s) updated: {', '.join(stale) or '-'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
