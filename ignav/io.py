"""Atomic writes: build aside, rename into place, so an interruption never leaves a half-written result;
and `portable_paths`, how a fingerprint holds a path under the data root (relative to it).

The temporary copy is a dot-prefixed sibling named after its final path, `.<name>.tmp-<8 hex>`. A
directory build holds an advisory lock (flock) on its temporary directory while it runs; the kernel
drops the lock when the process dies, however it dies. So a killed build's copy is recognisable as
stale (same final path, same name pattern, no lock), and the next build of the same final path removes
it before starting, without touching the copy of a build that is still running.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import re
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path

log = logging.getLogger(__name__)


def _temp_sibling(final: Path) -> Path:
    # A sibling (same filesystem) so the final rename is atomic; dot-prefixed so globs skip it.
    return final.with_name(f".{final.name}.tmp-{uuid.uuid4().hex[:8]}")


def _temp_pattern(final: Path) -> re.Pattern:
    """The names `_temp_sibling` gives the temporary copies of `final` (and nothing else)."""
    return re.compile(re.escape(f".{final.name}.tmp-") + r"[0-9a-f]{8}")


def _try_lock(fd: int) -> bool:
    """Take an exclusive advisory lock without waiting; False if another process holds it."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def remove_stale_temp_dirs(final_path: str | os.PathLike) -> list[Path]:
    """Remove the temporary directories of `final_path` left by killed builds; returns them.

    Only siblings named like this path's own temporary copies are considered, and only those no live
    build holds locked are removed.
    """
    final = Path(final_path)
    if not final.parent.is_dir():
        return []
    pattern = _temp_pattern(final)
    removed = []
    for path in sorted(final.parent.iterdir()):
        if not pattern.fullmatch(path.name) or path.is_symlink() or not path.is_dir():
            continue
        try:
            fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            continue  # vanished meanwhile (its build finished) or unreadable: not ours to judge
        try:
            if not _try_lock(fd):
                continue  # a running build's copy
            shutil.rmtree(path)
            removed.append(path)
        except OSError as err:
            log.warning("could not remove the stale temporary copy %s: %s", path, err)
        finally:
            os.close(fd)
    if removed:
        log.info("removed %d stale temporary copies of %s", len(removed), final)
    return removed


def _locked_temp_dir(final: Path) -> tuple[Path, int]:
    """A fresh temporary directory for `final` and the fd holding its lock (held until closed)."""
    for _ in range(8):
        tmp = _temp_sibling(final)
        tmp.mkdir()
        fd = os.open(tmp, os.O_RDONLY | os.O_DIRECTORY)
        # Another build's sweep may have caught the directory between mkdir and lock: then it holds
        # the lock or has removed the directory, and a new name is tried.
        if _try_lock(fd) and tmp.is_dir():
            return tmp, fd
        os.close(fd)
    raise OSError(f"could not create a locked temporary directory beside {final}")


@contextlib.contextmanager
def atomic_dir(final_path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary directory that replaces `final_path` only if the block succeeds."""
    final = Path(final_path)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temp_dirs(final)  # copies of this path that killed builds left behind
    tmp, lock = _locked_temp_dir(final)
    try:
        yield tmp
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
    finally:
        os.close(lock)
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(final_path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary file path that replaces `final_path` only if the block succeeds."""
    final = Path(final_path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_sibling(final)
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()


ROOT_TAG = "<root>"  # a fingerprint holds an absolute path under the data root as <root>/<relative>


def portable_paths(value, root: str | os.PathLike):
    """`value` (plain dicts, lists, strings) with every absolute path string under `root` (the
    data root, `paths.root_dir`) written as `<root>/<relative>`, so a fingerprint taken over it
    holds where things are relative to the root and survives a moved root; other values as they
    are."""
    root = Path(root).resolve()
    if isinstance(value, dict):
        return {k: portable_paths(v, root) for k, v in value.items()}
    if isinstance(value, list):
        return [portable_paths(v, root) for v in value]
    if isinstance(value, str) and value.startswith("/"):
        path = Path(value).resolve()
        if path.is_relative_to(root):
            return f"{ROOT_TAG}/{path.relative_to(root).as_posix()}".rstrip("/")
    return value
