"""Files that another process reads: atomic writes, JSON-lines appends, tolerant reads.

A file another process reads is written under a temporary name in the same directory, flushed
and fsynced, then renamed onto its final name (``os.replace`` is atomic on one filesystem), and
the directory is fsynced so the rename survives a crash.  A reader therefore sees either the
old file, or the complete new one, never a partial one.  Temporary names start with ``.`` and
end with ``.tmp`` (:func:`is_temp`); every reader of a shared folder skips them, and
:func:`remove_stale_temps` clears the ones a killed writer left behind.

JSON-lines logs (metrics) are appended one whole line per ``write`` on an ``O_APPEND``
descriptor, so concurrent appenders never interleave inside a line; a reader drops a final
line without its newline (a writer killed mid-line).

Reading is :mod:`adp.sharedfs`'s business: :func:`read_json` and :func:`read_jsonl` go through
its retries, so that a stale handle or a torn view on a shared filesystem is read again.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Literal, overload

from adp.errors import AdpError
from adp.sharedfs import SharedReadError, TornRead, read_shared, read_with_stat, retrying

TEMP_PREFIX = "."
TEMP_SUFFIX = ".tmp"


class FileFormatError(AdpError, ValueError):
    """A shared file is missing, unreadable or malformed; the message names the file."""

    def __init__(self, path: str | Path, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)


def temp_path(final: str | Path) -> Path:
    """A fresh temporary name beside ``final``: ``.<name>.<pid>-<random>.tmp``."""
    final = Path(final)
    tag = f"{os.getpid()}-{secrets.token_hex(4)}"
    return final.with_name(f"{TEMP_PREFIX}{final.name}.{tag}{TEMP_SUFFIX}")


def is_temp(path: str | Path) -> bool:
    """True for names readers must ignore: temporaries of an unfinished atomic write."""
    name = Path(path).name
    return name.startswith(TEMP_PREFIX) or name.endswith(TEMP_SUFFIX)


def fsync_dir(directory: str | Path) -> None:
    """Make a rename or creation inside ``directory`` durable."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@overload
def atomic_open(
    path: str | Path, mode: Literal["wb"] = "wb", *, overwrite: bool = True, durable: bool = True
) -> contextlib.AbstractContextManager[IO[bytes]]: ...
@overload
def atomic_open(
    path: str | Path, mode: Literal["w"], *, overwrite: bool = True, durable: bool = True
) -> contextlib.AbstractContextManager[IO[str]]: ...
def atomic_open(
    path: str | Path, mode: str = "wb", *, overwrite: bool = True, durable: bool = True
) -> contextlib.AbstractContextManager[IO[Any]]:
    """Open ``path`` for writing so that it appears only complete, when the block exits cleanly.

    On an exception the temporary file is removed and ``path`` is untouched.  With
    ``overwrite=False`` the final step fails with FileExistsError if ``path`` exists (a hard
    link, which unlike a rename refuses to replace).  ``durable=False`` skips the fsyncs: the
    file still appears whole to readers, but may be lost in a machine crash (fine for a
    heartbeat rewritten every few seconds, and cheaper on network filesystems).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_open mode must be 'wb' or 'w', got {mode!r}")
    return _atomic_open(Path(path), mode, overwrite, durable)


@contextlib.contextmanager
def _atomic_open(path: Path, mode: str, overwrite: bool, durable: bool) -> Iterator[IO[Any]]:
    tmp = temp_path(path)
    kwargs = {"encoding": "utf-8", "newline": ""} if mode == "w" else {}
    try:
        # "x": never write through a temp name that somehow exists already.
        handle = open(tmp, mode.replace("w", "x"), **kwargs)  # type: ignore[call-overload]  # noqa: SIM115
    except FileExistsError:
        raise  # not ours to remove
    except BaseException:
        # A signal handler's exception at open's return: the file exists, unreferenced.
        tmp.unlink(missing_ok=True)
        raise
    try:
        with handle:
            yield handle
            handle.flush()
            if durable:
                os.fsync(handle.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)
            tmp.unlink()
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if durable:
        fsync_dir(path.parent)


def atomic_write_bytes(
    path: str | Path, data: bytes, *, overwrite: bool = True, durable: bool = True
) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, "wb", overwrite=overwrite, durable=durable) as handle:
        handle.write(data)


def atomic_write_text(
    path: str | Path, text: str, *, overwrite: bool = True, durable: bool = True
) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite, durable=durable)


def atomic_write_json(
    path: str | Path, obj: Any, *, overwrite: bool = True, durable: bool = True
) -> None:
    """Write ``obj`` as indented JSON atomically; NaN and infinity are refused (not JSON)."""
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"
    atomic_write_text(path, text, overwrite=overwrite, durable=durable)


def finite_json(obj: Any) -> Any:
    """``obj`` with every NaN and infinity as None (JSON null), in dicts, lists and tuples.
    JSON has no NaN and browsers' JSON.parse rejects it: a diverging loss, or a correlation
    that does not exist, is written as null instead."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    return obj


def append_jsonl(path: str | Path, record: dict[str, Any]) -> None:
    """Append ``record`` as one JSON line with a single O_APPEND write (non-finite floats -> null)."""
    line = (json.dumps(finite_json(record), separators=(",", ":"), allow_nan=False) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        view = memoryview(line)
        while view:  # a regular file takes the whole line at once; loop only for safety
            view = view[os.write(fd, view) :]
    finally:
        os.close(fd)


_RAISE: Any = object()


def _json_of(data: bytes) -> Any:
    try:
        return json.loads(data.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        # The file is replaced whole, never written in place: a bad read is a stale or torn
        # view that a fresh read may fix (adp.sharedfs retries it, then names it).
        raise TornRead(f"not valid JSON: {exc}") from None


def read_json(path: str | Path, default: Any = _RAISE) -> Any:
    """Read a JSON file; a missing file gives ``default`` when one is given.

    Reads go through :mod:`adp.sharedfs`: ESTALE, EIO, short reads and content that does not
    parse are retried with the process's backoff policy.  Any other problem (missing without a
    default, unreadable after the retries, not JSON) raises FileFormatError naming the file.
    """
    got = read_json_mtime(path)
    if got is not None:
        return got[0]
    if default is not _RAISE:
        return default
    raise FileFormatError(Path(path), "no such file")


def read_json_mtime(path: str | Path) -> tuple[Any, float] | None:
    """A JSON file and its mtime as the open that read it saw it (the shared filesystem's
    clock, fresh: see ``adp.sharedfs.FsClock``), None if it does not exist; the same retries
    and errors as :func:`read_json`."""
    path = Path(path)

    def attempt() -> tuple[Any, float]:
        raw, st = read_with_stat(path)
        return _json_of(raw), st.st_mtime

    try:
        return retrying(path, attempt)
    except FileNotFoundError:
        return None
    except SharedReadError as exc:
        if isinstance(exc.last, TornRead):
            raise FileFormatError(path, f"{exc.last} ({exc.attempts} reads)") from None
        raise FileFormatError(path, f"cannot read: {exc.strerror}") from None
    except OSError as exc:
        raise FileFormatError(path, f"cannot read: {exc}") from None


def read_jsonl(path: str | Path) -> list[Any]:
    """All records of a JSON-lines file; a final line without newline (being written) is skipped.

    A malformed complete line raises FileFormatError naming the file and line number.
    """
    path = Path(path)
    try:
        data = read_shared(path, bytes, exact=False)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read: {exc}") from None
    lines = data.split(b"\n")
    records = []
    for number, line in enumerate(lines[:-1], start=1):  # lines[-1] is b"" or an unfinished line
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise FileFormatError(path, f"line {number} is not valid JSON: {exc}") from None
    return records


def remove_stale_temps(directory: str | Path, older_than_s: float = 3600.0) -> list[Path]:
    """Delete temporaries (``.*.tmp``) in ``directory`` older than ``older_than_s``; return them.

    Age-based so that a writer still working on its temporary is left alone.
    """
    removed = []
    cutoff = time.time() - older_than_s
    for entry in Path(directory).iterdir():
        name = entry.name
        if name.startswith(TEMP_PREFIX) and name.endswith(TEMP_SUFFIX) and entry.is_file():
            with contextlib.suppress(FileNotFoundError):
                if entry.stat().st_mtime < cutoff:
                    entry.unlink()
                    removed.append(entry)
    return removed


def write_output(path: str | Path, text: str) -> None:
    """Write a command's output file (a table, a comparison) atomically, its directory made
    if needed: readers (a README build, LaTeX) never see half a file.  AdpError naming the path
    when it cannot be written."""
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(p, text)
    except OSError as exc:
        raise AdpError(f"{p}: cannot write ({exc.strerror})") from None
