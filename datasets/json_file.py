"""The project's small versioned JSON files: model files, skin models, calibrations, video truths.

Each is one JSON object whose ``format`` field names what it holds and whose
``version`` field the version of that format::

    {"format": "prehension.skin", "version": 1, ...payload...}

:func:`write_json` serialises the whole document before it opens the file and
writes it atomically (:func:`datasets.output.atomic_write`), so a bad value
leaves nothing behind. :func:`read_json` reads it back with a one-line error
naming the file (and the line) for every way the file can be wrong, up to the
format and version; what the payload must hold is checked by the code that
reads it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from datasets.output import atomic_write

__all__ = ["read_json", "write_json"]


def write_json(path: str | os.PathLike[str], document: dict[str, Any], *,
               default: Callable[[Any], Any] | None = None) -> None:
    """Write ``document`` as indented JSON, atomically.

    Parameters
    ----------
    path : path-like
        Destination; its folder is created if needed.
    document : dict
        The whole document, ``format`` and ``version`` included.
    default : callable, optional
        As for :func:`json.dumps`: turns a value JSON cannot hold (a numpy
        array) into one it can.

    Raises
    ------
    TypeError
        A value JSON cannot represent (nothing is written).
    ValueError
        NaN or infinity, which JSON has no spelling for (nothing is written).
    """
    text = json.dumps(document, default=default, allow_nan=False, indent=1)
    with atomic_write(path, "w") as handle:
        handle.write(text + "\n")


def read_json(
    path: str | os.PathLike[str], *, what: str, file_format: str, version: int,
    error: Callable[[str], Exception],
) -> dict[str, Any]:
    """Read a document written by :func:`write_json` and check its format and version.

    Parameters
    ----------
    path : path-like
    what : str
        What the file holds, for the messages (``"skin model"``).
    file_format : str
        The required value of the ``format`` field.
    version : int
        The newest version of the format this program reads.
    error : callable
        Builds the exception to raise from its one-line message (the
        reading package's error class).

    Returns
    -------
    dict
        The whole document, ``format`` and ``version`` included.

    Raises
    ------
    Exception
        Built by ``error``, when the file cannot be read, is not UTF-8 JSON
        (or holds NaN or infinity, which :func:`write_json` never writes), is
        not a JSON object, is of another format, or has a version that is
        not a positive integer or is newer than ``version``.
    """
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{name}: cannot read {what} ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise error(f"{name}: expected a JSON {what}, found binary data") from None
    try:
        document = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{name}:{exc.lineno}: expected a JSON {what} ({exc.msg})") from None
    except _NonFinite as exc:
        raise error(f"{name}: expected finite numbers, found {exc.args[0]}") from None
    if not isinstance(document, dict):
        raise error(f"{name}: expected a JSON object at the top level")
    if document.get("format") != file_format:
        raise error(f"{name}: field 'format': expected {file_format!r}, "
                    f"found {document.get('format')!r}")
    found = document.get("version")
    if not isinstance(found, int) or isinstance(found, bool) or found < 1:
        raise error(f"{name}: field 'version': expected a positive integer, found {found!r}")
    if found > version:
        raise error(f"{name}: {what} version {found} is newer than this program reads "
                    f"(up to {version}); upgrade prehension")
    return document


class _NonFinite(ValueError):
    pass


def _no_constant(name: str) -> Any:
    # json reads NaN and Infinity by default; these files hold finite numbers only
    raise _NonFinite(name)
