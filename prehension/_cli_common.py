"""What every ``prehension`` command shares: error reporting, progress, JSON, labels.

docs/cli.md: bad input ends a command with one line on stderr naming the file,
the line or field and what was expected, and exit code 1 (no traceback);
usage errors keep click's exit code 2; Ctrl-C exits 130 and SIGTERM 143,
after the command's output plan has rolled back (:func:`install_signal_handlers`
turns SIGTERM into an exception so that every ``finally`` runs); progress goes
to stderr and only when stderr is a terminal; ``--json`` output is one compact
JSON object per line.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path, PurePath
from typing import IO, TYPE_CHECKING, Any, TypeVar

import click
import numpy as np

from datasets.errors import DatasetError, PrehensionError
from prehension.exit_codes import INPUT_ERROR_EXIT, INTERRUPTED_EXIT, TERMINATED_EXIT

if TYPE_CHECKING:
    from datasets.session import Session
    from prehension.parallel import Workers

#: The errors that mean "the input was wrong" (exit code 1), not a bug: the
#: project's root (every package's errors derive from it) and the system's
#: (``prehension.parallel.SchedulerError``, an unreachable scheduler, among them).
INPUT_ERRORS: tuple[type[Exception], ...] = (PrehensionError, OSError)

#: A label key: starts with a letter or underscore, then letters, digits, ``_ . -``.
_LABEL_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")

F = TypeVar("F", bound=Callable[..., Any])
T = TypeVar("T")
R = TypeVar("R")


class InputError(click.ClickException):
    """Bad input: printed as ``prehension: error: <message>`` on one line, exit code 1."""

    exit_code = INPUT_ERROR_EXIT

    def __init__(self, message: str) -> None:
        # One line whatever the library said: a message split over lines
        # would break "one line on stderr" for scripts that read it.
        super().__init__(" ".join(message.split()))

    def show(self, file: IO[Any] | None = None) -> None:
        click.echo(f"prehension: error: {self.format_message()}", err=True, file=file)


def command_summary(command: click.Command) -> str:
    """The one-line summary of ``command``: its ``short_help`` or its docstring's first paragraph.

    click cuts a summary at about 45 characters with "..."; the first
    paragraph is shown whole instead, wrapped by the help formatter.
    """
    if command.short_help:
        return command.short_help
    first = (command.help or "").strip().split("\n\n", 1)[0]
    return " ".join(first.split())


class PrehensionGroup(click.Group):
    """The ``prehension`` group: every sub-command listed with its untruncated summary."""

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = []
        for name in self.list_commands(ctx):
            command = self.get_command(ctx, name)
            if command is not None and not command.hidden:
                rows.append((name, command_summary(command)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


def error_message(exc: BaseException) -> str:
    """The one-line text of an input error (OSError gets its file name in front)."""
    if isinstance(exc, OSError) and not isinstance(exc, DatasetError):
        where = exc.filename if exc.filename is not None else ""
        what = exc.strerror or str(exc)
        return f"{where}: {what}" if where else what
    return str(exc) or type(exc).__name__


class Terminated(BaseException):
    """SIGTERM, raised where the program is so that clean-up runs (not an error)."""


#: Seconds after a SIGTERM within which another is the same request.
REPEATED_TERM_S = 2.0

#: When the last SIGTERM arrived (time.monotonic), None before the first.
_last_term: float | None = None


def _raise_terminated(signum: int, frame: Any) -> None:
    # timeout(1) and job schedulers send SIGTERM to the command and then to its
    # process group, so it often arrives twice: the second one, raised in the
    # middle of the clean-up the first started (a multiprocessing finaliser),
    # printed a traceback and left the pool's semaphores behind
    global _last_term
    import time

    now = time.monotonic()
    repeated = _last_term is not None and now - _last_term < REPEATED_TERM_S
    _last_term = now
    if not repeated:
        raise Terminated()


def install_signal_handlers() -> None:
    """Make SIGTERM raise :class:`Terminated` (Python's default kills the process
    without running ``finally`` blocks, leaving temporary files behind)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)


def handle_errors(command: F) -> F:
    """Decorate a command body so that bad input ends it with one line and exit code 1.

    Catches :data:`INPUT_ERRORS` (the project's exception root and
    ``OSError`` on the input and output paths) and re-raises them as
    :class:`InputError`; any other exception is a bug and keeps its traceback.
    Ctrl-C and SIGTERM end the command with one line and exit 130 / 143,
    once the ``with`` blocks inside it have rolled back.
    """

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except BrokenPipeError:
            # The reader of stdout went away (``| head``): not an input error.
            # Point stdout at devnull so that the interpreter's final flush
            # does not fail again, and stop quietly.
            devnull = os.open(os.devnull, os.O_WRONLY)
            with contextlib.suppress(OSError, ValueError):
                os.dup2(devnull, sys.stdout.fileno())
            raise click.exceptions.Exit(INPUT_ERROR_EXIT) from None
        except INPUT_ERRORS as exc:
            raise InputError(error_message(exc)) from None
        except KeyboardInterrupt:
            click.echo("prehension: interrupted; earlier files are as they were", err=True)
            raise click.exceptions.Exit(INTERRUPTED_EXIT) from None
        except Terminated:
            click.echo("prehension: terminated; earlier files are as they were", err=True)
            raise click.exceptions.Exit(TERMINATED_EXIT) from None

    return wrapper  # type: ignore[return-value]


def warn_outside(name: str, outside: Sequence[str]) -> None:
    """Warn on stderr that ``name`` lies outside what the model was trained on
    (:attr:`prehension.pipeline.Classification.outside`); nothing if it does not."""
    if outside:
        click.echo(f"prehension: warning: {name}: outside what the model was trained on "
                   f"({'; '.join(outside)}): the result may mean nothing", err=True)


def warn_nothing_seen(name: str, nothing_seen: bool) -> None:
    """Warn on stderr that no hand was seen in ``name``'s camera track, so its
    classification is the prior, undecided
    (:attr:`prehension.pipeline.Classification.nothing_seen`); nothing otherwise."""
    if nothing_seen:
        click.echo(f"prehension: warning: {name}: no hand was seen (the camera track holds "
                   "fewer than 2 hand positions): no step, the prior, undecided", err=True)


def keep_file_name_bytes() -> None:
    """Print a file name that is not UTF-8 (Python holds its bytes as lone
    surrogates) as the bytes it has, as ``ls`` does, instead of failing."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="surrogateescape")


def stderr_is_terminal() -> bool:
    """Whether progress should be shown (stderr is a terminal)."""
    stream = sys.stderr
    return stream is not None and hasattr(stream, "isatty") and stream.isatty()


def progress(iterable: Iterable[T], label: str, total: int | None = None) -> Iterator[T]:
    """Iterate ``iterable``, with a progress bar on stderr when it is a terminal.

    Parameters
    ----------
    iterable : iterable
    label : str
        Shown before the bar.
    total : int, optional
        Number of items, when ``iterable`` has no length.
    """
    if not stderr_is_terminal():
        yield from iterable
        return
    with click.progressbar(iterable, length=total, label=label, file=sys.stderr) as bar:
        yield from bar


@contextlib.contextmanager
def progress_callback(label: str) -> Iterator[Callable[[int, int], None] | None]:
    """A ``callback(index, total)`` that advances a stderr bar (None off a terminal).

    For library functions that report progress through a callback, such as
    :func:`tracking.video.track_video`; ``total`` 0 means unknown.
    """
    if not stderr_is_terminal():
        yield None
        return
    bars: list[Any] = []
    with contextlib.ExitStack() as stack:

        def advance(index: int, total: int) -> None:
            if not bars:
                bars.append(stack.enter_context(click.progressbar(
                    length=total or None, label=label, file=sys.stderr)))
            bars[0].update(1)

        yield advance


#: Decimal places of every number in ``--json`` output and the JSON files the CLI
#: writes (the same rounding in every command: micrometres, microseconds, 1e-6 of a
#: probability).
JSON_DECIMALS = 6


def plain(value: Any) -> Any:
    """``value`` as plain JSON data: arrays and numpy scalars to lists and numbers
    (floats rounded to :data:`JSON_DECIMALS` places), NaN and infinities to None,
    paths to strings, dataclasses to dicts."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float):
        return round(value, JSON_DECIMALS) if math.isfinite(value) else None
    if isinstance(value, PurePath):
        return str(value)
    if is_dataclass(value) and not isinstance(value, type):
        return plain(asdict(value))
    return value


def json_line(obj: Any) -> str:
    """``obj`` as one compact JSON line (JSON Lines), plain data first (:func:`plain`)."""
    return json.dumps(plain(obj), separators=(",", ":"), allow_nan=False)


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one compact JSON line on stdout (JSON Lines)."""
    click.echo(json_line(obj))


def parse_labels(values: Iterable[str]) -> dict[str, str]:
    """``("task=pick-and-place", ...)`` to ``{"task": "pick-and-place", ...}``.

    Raises
    ------
    click.BadParameter
        For an item that is not ``key=value`` with a non-empty value and a key
        that starts with a letter (exit code 2).
    """
    labels: dict[str, str] = {}
    for item in values:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not value or not _LABEL_KEY.fullmatch(key):
            raise click.BadParameter(
                f"expected key=value (e.g. task=pick-and-place), got {item!r}",
                param_hint="--label",
            )
        labels[key] = value
    return labels


def _labels_callback(
    ctx: click.Context, param: click.Parameter, values: tuple[str, ...]
) -> dict[str, str]:
    return parse_labels(values)


def label_option(command: F) -> F:
    """The repeatable ``--label k=v`` option, parsed into a dict argument ``labels``."""
    return click.option(
        "--label", "labels", multiple=True, metavar="KEY=VALUE", callback=_labels_callback,
        help="Add or override a label (repeatable), e.g. --label task=pick-and-place.",
    )(command)


def overwrite_option(command: F) -> F:
    """The ``--overwrite`` flag (argument ``overwrite``) of every command that writes."""
    return click.option(
        "--overwrite", is_flag=True,
        help="Replace output files that already exist (never the command's own inputs).",
    )(command)


def skin_option(command: F) -> F:
    """The camera path's ``--skin IMAGE`` option (argument ``skin_image``), for videos
    without a face (``track``, and ``classify`` of a video)."""
    return click.option(
        "--skin", "skin_image", type=click.Path(exists=True, path_type=Path),
        help="Image of skin only (or a saved skin model .json) when the video shows no face.",
    )(command)


def hand_option(command: F) -> F:
    """The camera path's ``--hand auto|left|right`` option (argument ``hand``)."""
    return click.option(
        "--hand", type=click.Choice(["auto", "left", "right"]), default="auto",
        show_default=True,
        help="Which hand to track: the one that moves (auto), or the subject's left or "
             "right hand when both move (as a camera facing the subject sees them; "
             "swap them for a mirrored selfie view).",
    )(command)


def json_option(command: F) -> F:
    """The ``--json`` flag (argument ``as_json``)."""
    return click.option(
        "--json", "as_json", is_flag=True, help="Print one JSON object per line instead."
    )(command)


def _scheduler_callback(
    ctx: click.Context, param: click.Parameter, value: str | None
) -> str | None:
    from prehension.parallel import check_scheduler

    if value is None:
        return None
    try:
        return check_scheduler(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc).removeprefix("scheduler: ")) from None


def workers_option(command: F) -> F:
    """``--jobs N`` and ``--scheduler ADDRESS``, passed on as one argument ``workers``
    (:class:`prehension.parallel.Workers`); giving both is a usage error (exit 2)."""

    @functools.wraps(command)
    def wrapper(*args: Any, jobs: int, scheduler: str | None, **kwargs: Any) -> Any:
        from prehension.parallel import Workers

        ctx = click.get_current_context()
        if scheduler is not None and \
                ctx.get_parameter_source("jobs") is click.core.ParameterSource.COMMANDLINE:
            raise click.UsageError("give --jobs (local processes) or --scheduler (a Dask "
                                   "cluster), not both")
        return command(*args, workers=Workers(jobs=jobs, scheduler=scheduler), **kwargs)

    wrapper = click.option(
        "--scheduler", metavar="ADDRESS", callback=_scheduler_callback,
        help="Run on the Dask scheduler at ADDRESS (tcp://host:port); the workers read "
             "the inputs from the same paths (needs prehension[cluster]).",
    )(wrapper)
    wrapper = click.option(
        "-j", "--jobs", type=click.IntRange(min=0), default=1, show_default=True,
        help="Worker processes (0: one per core); results are identical and in input order.",
    )(wrapper)
    return wrapper  # type: ignore[return-value]


#: What a session input may be, for the "no session found" message.
INPUTS_HELP = ".mcap files, raw session folders, .traj files, Liberty logs or folders of them"


def session_paths(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """The session inputs (folders expanded, videos skipped), in order.

    Raises
    ------
    DatasetError
        When there is none.
    """
    from datasets.loader import find_inputs, is_video

    paths = [p for p in find_inputs(inputs) if not is_video(p)]
    if not paths:
        raise DatasetError(f"{', '.join(map(str, inputs))}: no session found; "
                           f"expected {INPUTS_HELP}")
    return paths


def read_sessions(inputs: Sequence[str | os.PathLike[str]],
                  labels: Mapping[str, str] | None = None, *,
                  named_by_input: bool = False) -> list[Session]:
    """Every session of the inputs (:func:`datasets.loader.load_sessions`), with
    ``labels`` added and a progress bar on a terminal; at least one."""
    from datasets.loader import load_sessions

    return load_sessions(session_paths(inputs), labels, named_by_input=named_by_input,
                         progress=lambda paths: progress(paths, "Reading"))


@dataclass(frozen=True)
class Source:
    """One input of a batch command, as a task sees it.

    Attributes
    ----------
    name : str
        The path as the user gave it: what results and messages are named after.
    path : Path
        Where the worker reads it (absolute on a Dask cluster, see
        :meth:`prehension.parallel.Workers.worker_path`).
    """

    name: str
    path: Path


def stream_paths(task: Callable[[Source, Any], R], paths: Sequence[Path], workers: Workers,
                 label: str | None, shared: Any = None,
                 preload: Sequence[str] = ()) -> Iterator[tuple[Path, R]]:
    """``task(Source(path), shared)`` for every input path on ``workers``, yielded in
    input order as the results come (see :func:`prehension.parallel.map_inputs`,
    which also says what ``preload`` is), with a progress bar labelled ``label``
    (None: the task shows its own)."""
    from prehension.parallel import map_inputs

    sources = [Source(str(p), workers.worker_path(p)) for p in paths]
    # a worker imports the main script again, i.e. the whole CLI: once, in the fork server
    results = map_inputs(task, sources, workers, shared=shared,
                         preload=("prehension.cli", *preload))
    shown = results if label is None else progress(results, label, len(paths))
    return zip(paths, shown, strict=True)


def map_paths(task: Callable[[Source, Any], R], paths: Sequence[Path], workers: Workers,
              label: str, shared: Any = None) -> list[tuple[Path, R]]:
    """:func:`stream_paths`, every result collected before the caller prints any.

    So one bad input ends the run with its one error line and nothing on
    stdout, as with ``--jobs 1``; the results are small records (not
    sessions), so memory stays bounded however many inputs there are.
    """
    return list(stream_paths(task, paths, workers, label, shared))
