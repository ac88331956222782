"""Reading the fields of a stored JSON document, each checked, with one-line errors.

A file the program wrote earlier (a model, a calibration) is still input: it
may have been edited, damaged or written by another version. :class:`Fields`
reads one JSON object field by field and refuses, in one line naming the file
and the field's dotted path, anything that is not what the program wrote::

    m.json: field 'recogniser.config.threshold': expected a number in [0, 1], found '0.7'

Nothing is coerced: a number stored as text, a boolean where a number belongs,
``null`` or a missing field are refused, never read as a default, so a damaged
file cannot silently behave like a different model.

:func:`truth_to_json` and :func:`truth_from_json` are the one JSON form of a
session's ground truth, which ``session.json`` and MCAP session metadata hold.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

import numpy as np

from datasets.errors import DatasetError, PrehensionError, SessionFormatError
from datasets.session import Event, Phase, Session

__all__ = ["Fields", "is_number", "truth_from_json", "truth_to_json"]


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def is_number(value: Any) -> bool:
    """Whether a JSON value is a number (``true`` and ``false`` are not)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _has_flag(value: list[Any]) -> bool:
    text = json.dumps(value)
    return "true" in text or "false" in text


def _bounds(low: float | None, high: float | None, low_open: bool) -> str:
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{low:g}, {high:g}]"
    if low is not None:
        return f" {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f" <= {high:g}"
    return ""


class Fields:
    """The fields of one JSON object from ``source``, read with checks.

    Parameters
    ----------
    data : Any
        The JSON value that should be an object.
    source : path-like
        The file, named first in every message.
    where : str, default ""
        Dotted path of this object inside the document (``"recogniser.kernel"``).
    error : PrehensionError subclass, default DatasetError
        What is raised; its constructor takes the message.

    Raises
    ------
    error
        When ``data`` is not a JSON object.
    """

    def __init__(
        self, data: Any, source: str | os.PathLike[str], where: str = "",
        error: type[PrehensionError] = DatasetError,
    ) -> None:
        self.source = str(source)
        self.where = where
        self.error = error
        if not isinstance(data, dict):
            self._fail_at(where or "(top level)", "an object", data)
        self.data: dict[str, Any] = data

    # -- errors ---------------------------------------------------------------------
    def path(self, key: str | int) -> str:
        """Dotted path of ``key`` (``where.key`` or ``where[3]``)."""
        if isinstance(key, int):
            return f"{self.where}[{key}]"
        return f"{self.where}.{key}" if self.where else key

    def _fail_at(self, path: str, expected: str, found: Any) -> NoReturn:
        raise self.error(f"{self.source}: field {path!r}: expected {expected}, found "
                         f"{_shown(found)}")

    def fail(self, key: str, expected: str, found: Any) -> NoReturn:
        """Raise the one-line error for field ``key``."""
        self._fail_at(self.path(key), expected, found)

    # -- access ---------------------------------------------------------------------
    def __contains__(self, key: str) -> bool:
        return key in self.data

    def keys(self) -> Iterator[str]:
        return iter(self.data)

    def raw(self, key: str) -> Any:
        """The value of ``key`` unchecked; a missing field is refused."""
        if key not in self.data:
            raise self.error(f"{self.source}: missing field {self.path(key)!r}")
        return self.data[key]

    def is_null(self, key: str) -> bool:
        """Whether ``key`` holds ``null`` (a missing field is refused)."""
        return self.raw(key) is None

    def sub(self, key: str) -> Fields:
        """The object at ``key``."""
        return Fields(self.raw(key), self.source, self.path(key), self.error)

    def number(
        self, key: str, low: float | None = None, high: float | None = None, *,
        low_open: bool = False,
    ) -> float:
        """A finite number (not text, not a boolean) in ``[low, high]``
        (``(low, high]`` with ``low_open``)."""
        value = self.raw(key)
        expected = "a number" + _bounds(low, high, low_open)
        if not is_number(value) or not math.isfinite(value):
            self.fail(key, expected, value)
        if (low is not None and (value <= low if low_open else value < low)) or (
                high is not None and value > high):
            self.fail(key, expected, value)
        return float(value)

    def integer(self, key: str, low: int | None = None, high: int | None = None) -> int:
        """A whole number (``3``, not ``3.0`` or ``"3"``) in ``[low, high]``."""
        value = self.raw(key)
        expected = "an integer" + _bounds(low, high, False)
        if not isinstance(value, int) or isinstance(value, bool) or (
                low is not None and value < low) or (high is not None and value > high):
            self.fail(key, expected, value)
        return int(value)

    def flag(self, key: str) -> bool:
        """``true`` or ``false``."""
        value = self.raw(key)
        if not isinstance(value, bool):
            self.fail(key, "true or false", value)
        return value

    def text(self, key: str, choices: Sequence[str] | None = None) -> str:
        """A non-empty text, one of ``choices`` when given."""
        value = self.raw(key)
        if choices is not None and value not in choices:
            self.fail(key, "one of " + ", ".join(map(repr, choices)), value)
        if not isinstance(value, str) or not value:
            self.fail(key, "a non-empty text", value)
        return value

    def names(
        self, key: str, minimum: int = 1, allowed: Sequence[str] | None = None
    ) -> tuple[str, ...]:
        """A list of at least ``minimum`` distinct non-empty texts (each from ``allowed``)."""
        value = self.raw(key)
        if not isinstance(value, list) or len(value) < minimum:
            self.fail(key, f"a list of at least {minimum} name(s)", value)
        for i, name in enumerate(value):
            if not isinstance(name, str) or not name or (
                    allowed is not None and name not in allowed):
                wanted = "a non-empty text" if allowed is None else \
                    "one of " + ", ".join(map(repr, allowed))
                self._fail_at(f"{self.path(key)}[{i}]", wanted, name)
        if len(set(value)) != len(value):
            self.fail(key, "distinct names", value)
        return tuple(value)

    def numbers(
        self, key: str, names: Sequence[str] | None = None, low: float | None = None,
        high: float | None = None,
    ) -> dict[str, float]:
        """An object of name -> finite number in ``[low, high]``; with ``names``,
        exactly those keys."""
        inner = self.sub(key)
        if names is not None and set(inner.keys()) != set(names):
            self.fail(key, "an object with the keys " + ", ".join(names),
                      sorted(inner.keys()))
        return {name: inner.number(name, low, high) for name in list(inner.keys())}

    def array(
        self, key: str, shape: Sequence[int | None], low: float | None = None,
        high: float | None = None, *, low_open: bool = False, integer: bool = False,
    ) -> np.ndarray:
        """A rectangular array of finite numbers (no text, no null) of ``shape``
        (None: any length), every element in the bounds; float64 (int64 with
        ``integer``)."""
        value = self.raw(key)
        kind = "integers" if integer else "numbers"
        try:
            array = np.asarray(value)
        except ValueError:
            self.fail(key, f"a rectangular array of {kind}", value)
        # text, null or nested objects make another dtype; true/false among
        # numbers would read as 1/0 (JSON's C encoder finds them faster than a walk)
        if not isinstance(value, list) or array.dtype.kind not in "iuf" or (
                _has_flag(value)):
            self.fail(key, f"an array of {kind}", value)
        array = array.astype(np.float64)
        if array.ndim != len(shape) or any(
                n is not None and n != m for n, m in zip(shape, array.shape, strict=False)):
            wanted = " x ".join("n" if n is None else str(n) for n in shape)
            self.fail(key, f"an array of shape {wanted}", f"shape {array.shape}")
        if not np.all(np.isfinite(array)):
            self.fail(key, f"finite {kind}", value)
        if integer and not np.all(array == np.round(array)):
            self.fail(key, "integers", value)
        if array.size and ((low is not None and (
                array.min() <= low if low_open else array.min() < low))
                or (high is not None and array.max() > high)):
            bad = array.min() if low is not None and (
                array.min() <= low if low_open else array.min() < low) else array.max()
            self.fail(key, kind + _bounds(low, high, low_open), float(bad))
        return array.astype(np.int64) if integer else array

    def same(self, key: str, value: Any, expected: Any, what: str) -> None:
        """Refuse ``key`` unless ``value == expected`` (agreement between fields)."""
        if value != expected:
            self.fail(key, f"{what} {_shown(expected)}", value)


def truth_to_json(session: Session) -> dict[str, Any]:
    """The session's ground truth as JSON values, the one form of ``session.json``'s
    ``truth`` and of an MCAP session's metadata: ``phases`` (``{name, start,
    end}``), ``events`` (``{name, t, position}``; ``t`` null when unknown) and
    ``object_position`` (``[x, y, z]``), each only when known."""
    out: dict[str, Any] = {}
    if session.truth_phases:
        out["phases"] = [{"name": p.name, "start": p.start, "end": p.end}
                         for p in session.truth_phases]
    if session.truth_events:
        out["events"] = [
            {"name": e.name, "t": None if math.isnan(e.t) else e.t,
             "position": None if e.position is None else [float(v) for v in e.position]}
            for e in session.truth_events
        ]
    if session.object_position is not None:
        out["object_position"] = [float(v) for v in session.object_position]
    return out


def truth_from_json(
    path: str | os.PathLike[str], phases: Any, events: Any, object_position: Any,
    fields: tuple[str, str, str] = ("truth.phases", "truth.events", "truth.object_position"),
) -> tuple[tuple[Phase, ...], tuple[Event, ...], np.ndarray | None]:
    """Phases, events and object position from :func:`truth_to_json`'s values
    (None: absent), every entry checked.

    Raises
    ------
    SessionFormatError
        Naming the entry; ``fields`` are the three values' names in the file.
    """
    phase_field, event_field, position_field = fields
    read_phases = []
    for i, p in enumerate(_json_list(path, phase_field, phases)):
        if (not isinstance(p, dict) or not isinstance(p.get("name"), str)
                or not is_number(p.get("start")) or not is_number(p.get("end"))):
            raise SessionFormatError(path, f"{phase_field}[{i}]", "{name, start, end}")
        read_phases.append(Phase(p["name"], float(p["start"]), float(p["end"])))
    read_events = []
    for i, e in enumerate(_json_list(path, event_field, events)):
        if (not isinstance(e, dict) or not isinstance(e.get("name"), str)
                or not (e.get("t") is None or is_number(e.get("t")))):
            raise SessionFormatError(path, f"{event_field}[{i}]", "{name, t, position}")
        position = e.get("position")
        read_events.append(Event(
            e["name"], math.nan if e.get("t") is None else float(e["t"]),
            None if position is None else _xyz(path, f"{event_field}[{i}].position", position),
        ))
    where = None if object_position is None else np.array(
        _xyz(path, position_field, object_position))
    return tuple(read_phases), tuple(read_events), where


def _json_list(path: str | os.PathLike[str], name: str, value: Any) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise SessionFormatError(path, name, "a list")
    return value


def _xyz(path: str | os.PathLike[str], name: str, value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3 or not all(is_number(v) for v in value):
        raise SessionFormatError(path, name, "[x, y, z] in metres")
    return (float(value[0]), float(value[1]), float(value[2]))
