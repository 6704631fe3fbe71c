"""What every command-line entry point shares: expected errors become one line and exit 2;
flags whose defaults are read from the fields of a config dataclass (one source of defaults).

Expected errors (bad files, unknown names, unwritable folders ...) print ``error: ...`` on
stderr, without a traceback; set ``VSG_SIM_DEBUG=1`` to see the traceback instead. A command
that writes an output names it (``run_command(..., out="out")``): it is checked and locked
before any work (one run per output). The project's output warnings (a stale lock taken over,
a cache moved to a temporary folder) print as one ``warning: ...`` line. A reader
that closes the pipe early (``vsg-sim data stats | head``) ends the command quietly with
status 141, as for tools stopped by SIGPIPE.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import select
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from vsg_sim.data.fileio import OutputError, OutputWarning, writable_cache_dir
from vsg_sim.data.taxonomy import TaxonomyError

if TYPE_CHECKING:
    from vsg_sim.runtime.out_lock import OutputKind

#: Exceptions a command reports as a one-line error (all project errors derive from these).
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    TaxonomyError,
    OutputError,
    ValueError,
    KeyError,
    FileNotFoundError,
)
#: Exit status after the reader of stdout went away (128 + SIGPIPE, what a shell reports).
BROKEN_PIPE_STATUS = 141


def run_command(
    command: Callable[[argparse.Namespace], int],
    args: argparse.Namespace,
    out: str | None = None,
    kind: OutputKind = "folder",
) -> int:
    """``command(args)``, with expected errors printed as one line and exit status 2.

    Args:
        out: the attribute of ``args`` naming the command's output (``"out"`` for ``--out``):
            checked and held (:func:`~vsg_sim.runtime.out_lock.hold_output`) before the command
            does any work, so a bad path or a live run on it is refused at once; ``None`` in
            the attribute (an optional output) is not held.
        kind: what the output is (``"folder"``, ``"file"``, ``"tree"``).
    """
    from vsg_sim.runtime.out_lock import hold_output

    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            _usable_matplotlib_dir()
            target = getattr(args, out) if out is not None else None
            with hold_output(target, kind) if target is not None else contextlib.nullcontext():
                status = int(command(args))
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's final flush
        return status
    except BrokenPipeError:
        if not _stdout_reader_gone():
            raise  # another pipe broke (a worker): a real error, keep its traceback
        _silence_stdout()
        return BROKEN_PIPE_STATUS
    except EXPECTED_ERRORS as exc:
        if os.environ.get("VSG_SIM_DEBUG"):
            raise
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"error: {' '.join(str(message).split())}", file=sys.stderr)  # one line, always
        return 2


def precheck_output(argv: Sequence[str], kind: OutputKind = "folder") -> int | None:
    """Exit status 2 (after one ``error:`` line) if ``argv``'s ``--out`` cannot be written or
    a live run holds it, else ``None``; for commands whose modules take seconds to import (torch), checked before
    importing them so that a bad ``--out`` fails within a second. The command checks it again
    (and holds it) through :func:`run_command`."""
    from vsg_sim.runtime.out_lock import (
        OutputBusyError,
        busy_message,
        check_output_path,
        live_holder,
    )

    out = next(
        (
            a.split("=", 1)[1] if "=" in a else (argv[i + 1] if i + 1 < len(argv) else None)
            for i, a in enumerate(argv)
            if a == "--out" or a.startswith("--out=")
        ),
        None,
    )
    if out is None or any(a in ("-h", "--help") for a in argv):
        return None
    try:
        check_output_path(Path(out), kind)
        holder = live_holder(Path(out), kind)
        if holder is not None:
            raise OutputBusyError(busy_message(Path(out), holder), holder)
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return None


def _usable_matplotlib_dir() -> None:
    """Point ``MPLCONFIGDIR`` at a temporary folder (one warning) when matplotlib's own cannot
    be written (a read-only HOME): set here, it is shared by the workers, which would
    otherwise each make a temporary folder of their own and rebuild the font cache."""
    if os.environ.get("MPLCONFIGDIR"):
        return
    try:
        base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    except RuntimeError:  # no HOME and no passwd entry
        base = Path("/nonexistent")
    preferred = base / "matplotlib"
    usable = writable_cache_dir(preferred, "matplotlib", "set MPLCONFIGDIR to choose one")
    if usable != preferred:
        os.environ["MPLCONFIGDIR"] = str(usable)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """The project's output warnings as one ``warning: ...`` line; others as Python prints."""
    if issubclass(category, OutputWarning):
        print(f"warning: {message}", file=sys.stderr, flush=True)
    else:
        _PYTHON_SHOW_WARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOW_WARNING = warnings.showwarning


def _stdout_reader_gone() -> bool:
    """Whether stdout is a pipe whose reader has closed it (poll reports POLLERR)."""
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError):
        return True  # no descriptor to ask (captured output): trust the exception
    if not hasattr(select, "poll"):  # pragma: no cover - Windows
        return True
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & select.POLLERR for _, events in poller.poll(0))


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
        pass


def field_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls`` (a ``default_factory``'s value).

    Raises:
        KeyError: ``cls`` has no field ``name``.
        TypeError: the field has no default.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    f = fields[name]
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise TypeError(f"{cls.__name__}.{name} has no default")


def add_field_flags(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: type,
    names: Sequence[str],
    helps: Mapping[str, str] | None = None,
) -> None:
    """One ``--field-name`` flag per scalar (int, float, str) field of dataclass ``cls``, typed
    and defaulted by the field's default; read them back with :func:`field_values`."""
    for name in names:
        default = field_default(cls, name)
        kind = type(default)
        if kind not in (int, float, str):
            raise TypeError(f"{cls.__name__}.{name}: no generated flag for a {kind.__name__}")
        text = (helps or {}).get(name, "")
        parser.add_argument(
            "--" + name.replace("_", "-"),
            type=kind,
            default=default,
            help=f"{text} ({default})" if text else f"({default})",
        )


def field_values(args: argparse.Namespace, names: Sequence[str]) -> dict[str, Any]:
    """The values of the flags :func:`add_field_flags` added for ``names``, by field name."""
    return {name: getattr(args, name) for name in names}
