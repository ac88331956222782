"""Checked access to the fields of ``session.json`` for :mod:`datasets.folder`.

Every helper raises :class:`SessionFormatError` naming the dotted field
(``polhemus.units``) and what it should hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from datasets.errors import SessionFormatError
from datasets.fields import is_number
from datasets.liberty import FIELD_WIDTHS

T = TypeVar("T")


def text(value: float) -> str:
    """A number as label or source text: ``4`` for integers, ``repr`` otherwise."""
    if isinstance(value, int) or (isinstance(value, float) and value.is_integer()):
        return str(int(value))
    return repr(value)


def labels(path: Path, doc: Mapping[str, Any], reserved: Sequence[str]) -> dict[str, str]:
    """Every top-level string or number that is not a device block, as a string label."""
    out: dict[str, str] = {}
    for key, value in doc.items():
        if key in reserved or value is None:
            continue
        if isinstance(value, str):
            out[key] = value
        elif is_number(value):
            out[key] = text(value)
        elif key in ("subject", "task", "grasp", "object", "trial"):
            raise SessionFormatError(path, key, "a string or a number")
    return out


def block(path: Path, doc: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = doc[key]
    if not isinstance(value, dict):
        raise SessionFormatError(path, key, "an object (a device block)")
    return value


def string(path: Path, block: Mapping[str, Any], device: str, key: str) -> str:
    value = block.get(key)
    if not isinstance(value, str) or not value:
        raise SessionFormatError(path, f"{device}.{key}", "a file name (string)")
    return value


def choice(
    path: Path, block: Mapping[str, Any], device: str, key: str, allowed: Sequence[T], default: T
) -> T:
    value = block.get(key, default)
    if isinstance(value, bool) or value not in allowed:
        raise SessionFormatError(path, f"{device}.{key}",
                                 "one of " + ", ".join(str(v) for v in allowed))
    return value


def number(
    path: Path, block: Mapping[str, Any], device: str, key: str, default: float,
    *, positive: bool = False,
) -> float:
    value = block.get(key, default)
    if not is_number(value) or not math.isfinite(value) or (positive and value <= 0):
        raise SessionFormatError(path, f"{device}.{key}",
                                 "a positive number" if positive else "a number")
    return float(value)


def fields(path: Path, block: Mapping[str, Any], default: Sequence[str]) -> tuple[str, ...]:
    value = block.get("fields", list(default))
    if (not isinstance(value, list) or not value
            or not all(isinstance(v, str) and v in FIELD_WIDTHS for v in value)):
        raise SessionFormatError(path, "polhemus.fields",
                                 "a list of items from " + ", ".join(FIELD_WIDTHS))
    if "position" not in value:
        raise SessionFormatError(path, "polhemus.fields", "a list including 'position'")
    return tuple(value)


def stations(path: Path, block: Mapping[str, Any]) -> dict[str, str] | None:
    value = block.get("stations")
    if value is None:
        return None
    if not isinstance(value, dict) or not all(
        isinstance(k, str) and k.isdigit() and isinstance(v, str) and v for k, v in value.items()
    ):
        raise SessionFormatError(path, "polhemus.stations",
                                 'an object of station number to role, e.g. {"1": "thumb"}')
    # Liberty station tokens may carry leading zeros ("01"); the readers key on "1".
    return {str(int(k)): v for k, v in value.items()}
