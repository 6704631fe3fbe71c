"""Atomic file and folder writes (nothing is ever left half-written) and safe reads.

Every writer of the project goes through these helpers: content is written to a temporary path
beside the target and renamed into place, so an interrupted run leaves either the old file or
the new one, never a truncated one. :func:`read_regular_file` reads an input file without
hanging on a FIFO or exhausting memory on a huge file.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


class OutputError(OSError):
    """An output path cannot be written (not writable, exists, ...)."""


class OutputWarning(UserWarning):
    """An output or cache path was replaced: a stale lock taken over, a cache moved to a
    temporary folder (the command lines print it as one ``warning: ...`` line)."""


class InputError(ValueError):
    """An input file cannot be read (missing, not a regular file, unreadable, too large)."""


def first_lines(exc: BaseException, lines: int = 2, limit: int = 300) -> str:
    """The first ``lines`` non-empty lines of ``exc``'s message, joined, at most ``limit``
    characters: a library's multi-line error (torch's state-dict mismatches) inside a message
    that must stay one line."""
    parts = [p.strip() for p in str(exc).splitlines() if p.strip()][:lines]
    text = " ".join(parts) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_writable_dir(path: Path) -> Path:
    """Create ``path`` if needed and check it is a writable folder; raise :class:`OutputError`."""
    path = Path(path)
    try:
        if path.exists() and not path.is_dir():
            raise OutputError(f"{path}: exists and is not a folder")
        path.mkdir(parents=True, exist_ok=True)
    except OutputError:
        raise
    except OSError as exc:  # a file on the way, no permission, a name too long ...
        raise OutputError(f"{path}: cannot create output folder ({exc.strerror})") from exc
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: output folder is not writable")
    return path


def writable_cache_dir(preferred: Path, name: str, hint: str = "") -> Path:
    """``preferred`` if it can be created and written, else a private temporary folder
    (``$TMPDIR/NAME-cache-UID``, reused by later runs) with an :class:`OutputWarning`: a
    read-only or missing HOME degrades the cache instead of failing the command. ``hint``
    ends the warning (how to choose a folder)."""
    preferred = Path(preferred)
    try:
        preferred.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=preferred)  # root on EROFS too
        os.close(fd)
        os.unlink(probe)
        return preferred
    except OSError as exc:
        reason = exc.strerror or str(exc)
    fallback = Path(tempfile.gettempdir()) / f"{name}-cache-{os.getuid()}"
    try:
        fallback.mkdir(mode=0o700, exist_ok=True)
        info = fallback.lstat()
        if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid():
            raise PermissionError  # someone else's folder (or a link) under a shared /tmp
    except OSError:
        fallback = Path(tempfile.mkdtemp(prefix=f"{name}-cache-"))
    more = f" ({hint})" if hint else ""
    warnings.warn(
        f"{preferred}: cache folder not writable ({reason}); using {fallback}{more}",
        OutputWarning,
        stacklevel=2,
    )
    return fallback


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            # a full disk (ENOSPC) or a vanished folder: one error naming the file
            raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise


def fsync_dir(path: Path) -> None:
    """Flush a directory's entries (a rename or a new file in it) to disk; best effort: a
    file system that cannot open or sync a directory is left as it is."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def dumps_json(obj: Any) -> str:
    """Deterministic JSON text (sorted keys, compact separators, trailing newline)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":")) + "\n"


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, dumps_json(obj))


@contextmanager
def atomic_directory(path: Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``path`` when the block ends without an error.

    The temporary folder lives beside ``path`` (same file system, so the final rename is
    atomic). On an exception it is removed and ``path`` is left as it was.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise OutputError(f"{path}: already exists (pass overwrite to replace it)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700; give the usual mode
    old = None
    if path.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
        os.replace(path, old / "content")
    try:
        os.replace(tmp, path)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            os.replace(old / "content", path)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def read_regular_file(
    path: Path, max_bytes: int, error: type[Exception] = InputError, hint: str = ""
) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; every failure is one ``error``.

    The file is opened non-blocking, so a FIFO without a writer does not hang the reader; its
    type is checked on the open descriptor (no race with a swap after a ``stat``). ``hint``
    ends the message of a file over the limit (how to raise it).
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except PermissionError:
        raise error(f"{path}: permission denied") from None
    except OSError as exc:
        raise error(f"{path}: cannot open ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{path}: not a regular file ({_file_kind(info.st_mode)})")
        if info.st_size > max_bytes:
            more = f" ({hint})" if hint else ""
            raise error(f"{path}: {info.st_size} bytes, more than the limit of {max_bytes}{more}")
        chunks = []
        size = 0
        while size <= max_bytes:  # the file may grow after the fstat
            chunk = os.read(fd, min(1 << 24, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise error(f"{path}: more than the limit of {max_bytes} bytes")
    return b"".join(chunks)


def _file_kind(mode: int) -> str:
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a plain file")
