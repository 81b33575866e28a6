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
BLOCK = re.compile(r"^<!-- include (\S+) -->\n(.*?)^<!-- end include -->$", re.S | re.M)


def sync(text: str, root: Path) -> tuple[str, list[str]]:
    """`text` with every block replaced by its file's content, and the paths whose blocks
    changed.  A block naming a missing file is a FileNotFoundError naming the block."""
    stale: list[str] = []

    def fill(m: re.Match[str]) -> str:
        path = m.group(1)
        try:
            content = (root / path).read_text()
        except FileNotFoundError:
            raise FileNotFoundError(
                f"README block <!-- include {path} -->: no file {path}"
            ) from None
        content = content.rstrip("\n") + "\n"
        if content != m.group(2):
            stale.append(path)
        return f"<!-- include {path} -->\n{content}<!-- end include -->"

    return BLOCK.sub(fill, text), stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--readme", type=Path, default=REPO / "README.md")
    ap.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 if a block is stale"
    )
    args = ap.parse_args(argv)
    root = args.readme.resolve().parent
    text = args.readme.read_text()
    new, stale = sync(text, root)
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
