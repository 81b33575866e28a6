"""Wake a process when a file lands in a folder: Linux inotify, else plain sleeping.

``DirWatcher(folder).wait(timeout)`` returns True as soon as a file is created in, renamed or
hard-linked into, or closed after writing in a watched folder, and False after ``timeout``
seconds without one.  Events that happened since the previous ``wait`` are queued by the
kernel, so a caller that checks its condition and then waits never misses a wake-up.

It only makes the local case fast.  inotify does not see what other nodes write over NFS or
Lustre, so callers keep their configured polling interval as the timeout and re-check their
condition after every return, True or False; a spurious wake-up costs one check.  Where
inotify is unavailable (not Linux, the call fails, ``enabled=False``) ``wait`` sleeps for the
timeout, which is plain polling.

Temporary names of :mod:`adp.fileio` (``.name.tmp``) are ignored: only the final rename or
link of a complete file wakes.  A folder that does not exist yet is watched through its
nearest existing ancestor until it appears; with ``subdirs`` the folders created inside a
watched one later are watched as well (``transitions/actor-<id>/`` of actors that start after
the learner).  The descriptor is closed by :meth:`DirWatcher.close` (or ``with``).

:func:`checkpoint_watcher` and :func:`episode_watcher` are the two watchers of a run
directory (``transport.notify`` switches them on).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import select
import struct
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from adp.fileio import is_temp
from adp.rundir import RunDir, parse_actor_name, parse_episode_name

IN_CLOSE_WRITE = 0x00000008
IN_MOVED_TO = 0x00000080
IN_CREATE = 0x00000100
IN_Q_OVERFLOW = 0x00004000
IN_IGNORED = 0x00008000
IN_ONLYDIR = 0x01000000
IN_ISDIR = 0x40000000
WATCH_MASK = IN_MOVED_TO | IN_CREATE | IN_CLOSE_WRITE | IN_ONLYDIR
_EVENT = struct.Struct("iIII")  # wd, mask, cookie, len; then len bytes of name

NameFilter = Callable[[str], bool]


def _libc() -> Any | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        init, add, rm = libc.inotify_init1, libc.inotify_add_watch, libc.inotify_rm_watch
    except (OSError, AttributeError):
        return None
    init.argtypes, init.restype = [ctypes.c_int], ctypes.c_int
    add.argtypes, add.restype = [ctypes.c_int, ctypes.c_char_p, ctypes.c_uint32], ctypes.c_int
    rm.argtypes, rm.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return libc


_LIBC = _libc()


def inotify_available() -> bool:
    """True where this module can use inotify (Linux with the libc calls)."""
    return _LIBC is not None


class DirWatcher:
    """Waits for files appearing in folders; see the module docstring.

    ``match``: wake only for file names it accepts (``None``: any name but temporaries).
    ``subdirs``: also watch the subfolders (existing and future) whose names it accepts.
    """

    def __init__(
        self,
        folders: str | Path | Iterable[str | Path] = (),
        *,
        match: NameFilter | None = None,
        subdirs: NameFilter | None = None,
        enabled: bool = True,
    ) -> None:
        self.match = match
        self.subdirs = subdirs
        self._fd: int | None = None
        self._poll: Any = None
        self._targets: dict[Path, bool] = {}  # folder -> its subfolders are watched too
        self._wd_path: dict[int, Path] = {}  # wd -> the folder it watches
        self._refs: dict[int, set[Path]] = {}  # wd -> targets it serves (itself or an ancestor)
        self._pending: set[Path] = set()  # targets that do not exist yet
        if enabled and _LIBC is not None:
            fd = _LIBC.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
            if fd >= 0:
                self._fd = fd
                self._poll = select.poll()
                self._poll.register(fd, select.POLLIN)
        if isinstance(folders, str | Path):
            folders = [folders]
        for f in folders:
            self.add(f)

    # --- public -----------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """True while inotify is in use (False: ``wait`` only sleeps)."""
        return self._fd is not None

    def add(self, folder: str | Path, *, subdirs: bool | None = None) -> None:
        """Watch ``folder`` (it may not exist yet); ``subdirs``: default: whether a subfolder
        filter was given."""
        path = Path(os.path.abspath(folder))
        self._targets[path] = (self.subdirs is not None) if subdirs is None else subdirs
        if self._fd is not None:
            self._attach(path)

    def wait(self, timeout: float) -> bool:
        """Block until a file lands in a watched folder (True) or ``timeout`` s pass (False)."""
        if self._fd is None:
            if timeout > 0:
                time.sleep(timeout)
            return False
        deadline = time.monotonic() + max(0.0, timeout)
        while True:
            if self.drain():
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._poll.poll(max(1, int(left * 1000 + 0.999)))

    def drain(self) -> bool:
        """Read the queued events without blocking; True if one of them should wake."""
        if self._fd is None:
            return False
        woke = False
        while True:
            try:
                data = os.read(self._fd, 65536)
            except BlockingIOError:
                break
            except InterruptedError:
                continue
            if not data:
                break
            woke = self._handle(data) or woke
        return woke

    def close(self) -> None:
        """Release the inotify descriptor (idempotent); ``wait`` only sleeps from then on."""
        fd, self._fd = self._fd, None
        if fd is not None:
            with contextlib.suppress(Exception):
                self._poll.unregister(fd)
            os.close(fd)
        self._poll = None
        self._wd_path.clear()
        self._refs.clear()
        self._pending.clear()

    def __enter__(self) -> DirWatcher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # a safety net; close() is the way
        with contextlib.suppress(Exception):
            self.close()

    # --- internals --------------------------------------------------------------------------
    def _add_watch(self, path: Path) -> int | None:
        assert _LIBC is not None and self._fd is not None
        wd = _LIBC.inotify_add_watch(self._fd, os.fsencode(path), WATCH_MASK)
        if wd < 0:
            err = ctypes.get_errno()
            if err in (errno.ENOENT, errno.ENOTDIR):
                return None
            # ENOSPC (the watch limit), EACCES, ...: no wake-ups for it; callers still poll.
            return None
        self._wd_path[wd] = path
        self._refs.setdefault(wd, set())
        return wd

    def _attach(self, target: Path) -> None:
        """Watch ``target``; if it does not exist, its nearest existing ancestor until it does."""
        self._release(target)
        wd = self._add_watch(target)
        if wd is not None:
            self._pending.discard(target)
            self._refs[wd].add(target)
            if self._targets.get(target):
                self._attach_children(target)
            return
        self._pending.add(target)
        for parent in target.parents:
            wd = self._add_watch(parent)
            if wd is not None:
                self._refs[wd].add(target)
                return

    def _attach_children(self, folder: Path) -> None:
        try:
            entries = list(os.scandir(folder))
        except OSError:
            return
        for e in entries:
            self._maybe_child(folder / e.name, e.is_dir(follow_symlinks=False))

    def _maybe_child(self, path: Path, is_dir: bool) -> bool:
        if not is_dir or self.subdirs is None or not self.subdirs(path.name):
            return False
        if path not in self._targets:
            self._targets[path] = False
            self._attach(path)
        return True

    def _release(self, target: Path) -> None:
        """Drop ``target`` from every watch serving it; remove the watches left serving none."""
        assert _LIBC is not None
        for wd, refs in list(self._refs.items()):
            if target in refs:
                refs.discard(target)
                if not refs:
                    _LIBC.inotify_rm_watch(self._fd, wd)
                    self._refs.pop(wd, None)
                    self._wd_path.pop(wd, None)

    def _handle(self, data: bytes) -> bool:
        woke = False
        offset = 0
        while offset + _EVENT.size <= len(data):
            wd, mask, _cookie, length = _EVENT.unpack_from(data, offset)
            raw = data[offset + _EVENT.size : offset + _EVENT.size + length]
            offset += _EVENT.size + length
            name = os.fsdecode(raw.split(b"\0", 1)[0])
            if mask & IN_Q_OVERFLOW:
                woke = True  # events were lost: the caller must look
                continue
            folder = self._wd_path.get(wd)
            if mask & IN_IGNORED:  # the watched folder went away (deleted, unmounted)
                refs = self._refs.pop(wd, set())  # empty after our own inotify_rm_watch
                self._wd_path.pop(wd, None)
                for target in sorted(refs):
                    if target in self._targets:
                        self._attach(target)  # back to watching an ancestor until it returns
                woke = woke or bool(refs)
                continue
            if folder is None or not name:
                continue
            path = folder / name
            refs = self._refs.get(wd, set())
            if folder in refs:  # an event in a watched folder itself
                if self._targets.get(folder) and self._maybe_child(path, bool(mask & IN_ISDIR)):
                    woke = True  # a new watched subfolder: files may be in it already
                elif (
                    not mask & IN_ISDIR
                    and not is_temp(path)
                    and (self.match is None or self.match(name))
                ):
                    woke = True
            if self._pending & refs:  # something appeared in an ancestor of a missing target
                for target in sorted(self._pending & refs):
                    self._attach(target)
                    if target not in self._pending:
                        woke = True  # it exists now
        return woke


def checkpoint_watcher(rd: RunDir) -> DirWatcher:
    """Wakes when ``checkpoints/latest.json`` is replaced: an actor waiting for a newer policy."""
    name = rd.latest_pointer_path.name
    return DirWatcher(
        rd.checkpoints_dir, match=lambda n: n == name, enabled=rd.config.transport.notify
    )


def episode_watcher(rd: RunDir) -> DirWatcher:
    """Wakes when an episode file is completed in any ``transitions/actor-<id>/`` folder,
    including the folders of actors that start later: the learner waiting for data."""
    return DirWatcher(
        rd.transitions_dir,
        match=lambda n: parse_episode_name(n) is not None,
        subdirs=lambda n: parse_actor_name(n) is not None,
        enabled=rd.config.transport.notify,
    )
