"""Tekscan I-Scan / Grip ASCII movie exports (docs/formats.md#device-logs).

An export starts with header lines ``KEY value``, the key and the value (and
its unit) separated by spaces or, as a CSV export writes them, by commas
(``ROWS 16,,,,``, ``ROWS,16,,,``, ``SENSEL_AREA,1.6129,cm2,,``), then for every frame a line
``Frame N`` (possibly followed by comma separated extras), ``ROWS`` lines of
``COLS`` comma separated values, and a blank line. ``B`` marks a blanked
cell: NaN in the pressure, left out of the force.

Unit decisions (Tekscan writes the unit beside some values):

- ``SENSEL_AREA`` is a number with an optional area unit, ``mm2`` (also
  ``mm^2``), ``cm2``, ``in2`` or ``m2``; without a unit it is mm², the unit of
  the spacings in Tekscan's metric exports.
- ``UNITS`` is the unit of the cell values. Pressures (``kPa``, ``N/cm^2``,
  ``MPa``, ``psi``) are converted to kPa and the force is pressure x sensel
  area summed over cells. Per-sensel forces (``N``, ``lbf``) are summed for
  the force and divided by the sensel area for the pressure.
- ``Raw`` counts are calibrated linearly as ``raw x SCALE_FACTOR x
  10**EXPONENT`` kPa (``EXPONENT`` defaults to 0; ``SCALE_FACTOR`` is then
  required). ``NOISE_THRESHOLD`` is informative: exports are already
  thresholded.
"""

from __future__ import annotations

import os
import re

import numpy as np

from datasets._text import read_bytes, read_table
from datasets.errors import LogParseError
from datasets.output import atomic_write
from datasets.session import TactileStream

#: kPa per unit of a pressure export.
PRESSURE_KPA = {"kpa": 1.0, "n/cm2": 10.0, "mpa": 1000.0, "psi": 6.894757293168361}
#: Newtons per unit of a per-sensel force export.
FORCE_N = {"n": 1.0, "lbf": 4.4482216152605}
#: Square metres per unit of ``SENSEL_AREA``.
AREA_M2 = {"mm2": 1e-6, "cm2": 1e-4, "in2": 0.00064516, "m2": 1.0}
#: Area unit assumed when ``SENSEL_AREA`` has none.
DEFAULT_AREA_UNIT = "mm2"
#: Spelling of each unit in an export.
UNIT_NAMES = {
    "raw": "Raw",
    "kpa": "kPa",
    "n/cm2": "N/cm^2",
    "mpa": "MPa",
    "psi": "psi",
    "n": "N",
    "lbf": "lbf",
}
#: The cell of a blanked sensel (read in either case).
_BLANK = "B"

_Path = str | os.PathLike[str]
_HEADER_LINE = re.compile(r"([A-Za-z][A-Za-z0-9_]*)(?:[ \t]*,|[ \t]+|$)(.*)")
_FRAME_LINE = re.compile(r"frame[ \t]+(\d+)", re.IGNORECASE)
_REQUIRED = ("ROWS", "COLS", "SENSEL_AREA", "SECONDS_PER_FRAME", "UNITS")


def _unit_key(text: str) -> str:
    """``N/cm^2`` -> ``n/cm2``: case and the caret do not matter."""
    return text.strip().lower().replace("^", "").replace("²", "2")


class _Header:
    """Header values with the line each came from."""

    def __init__(self, path: _Path) -> None:
        self.path = path
        self.values: dict[str, tuple[str, int]] = {}

    def text(self, key: str) -> tuple[str, int]:
        if key not in self.values:
            raise LogParseError(self.path, None, f"a header line '{key} <value>'", "none")
        return self.values[key]

    def number(self, key: str, *, positive: bool = True, default: float | None = None) -> float:
        if default is not None and key not in self.values:
            return default
        value, line = self.text(key)
        token = value.split()[0] if value.split() else value
        try:
            number = float(token)
        except ValueError:
            number = float("nan")
        if not np.isfinite(number) or (positive and number <= 0):
            raise LogParseError(
                self.path, line, f"{key} {'> 0' if positive else 'a number'}", value
            )
        return number

    def count(self, key: str) -> int:
        number = self.number(key)
        if number != int(number):
            raise LogParseError(
                self.path, self.values[key][1], f"{key} a whole number", self.values[key][0]
            )
        return int(number)


def _sensel_area_m2(header: _Header) -> float:
    value, line = header.text("SENSEL_AREA")
    area = header.number("SENSEL_AREA")
    parts = value.split()
    unit = _unit_key(parts[1]) if len(parts) > 1 else DEFAULT_AREA_UNIT
    if unit not in AREA_M2:
        raise LogParseError(
            header.path, line, f"SENSEL_AREA unit one of {', '.join(AREA_M2)}", value
        )
    return area * AREA_M2[unit]


def _to_kpa_and_n(
    header: _Header, cells: np.ndarray, area_m2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Cell values in UNITS -> pressure (kPa) and total force (N) per frame."""
    value, line = header.text("UNITS")
    unit = _unit_key(value)
    if unit in PRESSURE_KPA:
        pressure = cells * PRESSURE_KPA[unit]
    elif unit in FORCE_N:
        pressure = cells * FORCE_N[unit] / area_m2 / 1000.0
    elif unit == "raw":
        scale = header.number("SCALE_FACTOR")
        exponent = header.number("EXPONENT", positive=False, default=0.0)
        pressure = cells * scale * 10.0**exponent
    else:
        names = ", ".join(UNIT_NAMES.values())
        raise LogParseError(header.path, line, f"UNITS one of {names}", value)
    force = np.nansum(pressure, axis=(1, 2)) * 1000.0 * area_m2
    return pressure, force


def read_tekscan(path: _Path) -> TactileStream:
    """Read a Tekscan ASCII movie export (see the module docstring for units).

    Returns
    -------
    TactileStream
        ``t`` (n,) s, ``(N - first N) * SECONDS_PER_FRAME``; ``pressure_kpa``
        (n, ROWS, COLS) with NaN for blanked cells; ``total_force_n`` (n,);
        ``sensel_area_m2``.

    Raises
    ------
    DatasetError
        Missing file.
    LogParseError
        A missing or bad header value, an unknown ``UNITS`` or area unit (with
        its line), a frame with too few rows, a row with the wrong number of
        cells, a cell that is neither a number nor ``B``, frame numbers that do
        not increase, or no frame at all.
    """
    lines = read_bytes(path).decode("latin-1").splitlines()
    header = _Header(path)
    index = 0
    while index < len(lines) and not _FRAME_LINE.match(lines[index].strip()):
        match = _HEADER_LINE.match(lines[index].strip())
        if match:
            # comma-separated cells (a value, then maybe its unit) read as space-separated
            parts = [part.strip() for part in match[2].split(",")]
            header.values[match[1].upper()] = (" ".join(p for p in parts if p), index + 1)
        index += 1
    for key in _REQUIRED:
        header.text(key)
    rows, cols = header.count("ROWS"), header.count("COLS")
    rate_hz = 1.0 / header.number("SECONDS_PER_FRAME")
    area_m2 = _sensel_area_m2(header)
    frame_numbers: list[int] = []
    # The cells at their own line numbers, every other line blank.
    data = [""] * len(lines)
    while index < len(lines):
        text = lines[index].strip()
        index += 1
        if not text.strip(",") or text.startswith("@@"):
            continue
        match = _FRAME_LINE.match(text)
        if match is None:
            raise LogParseError(path, index, "a line 'Frame <n>'", text)
        number = int(match[1])
        if frame_numbers and number <= frame_numbers[-1]:
            raise LogParseError(path, index, f"a frame number above {frame_numbers[-1]}", text)
        frame_numbers.append(number)
        for row in range(rows):
            if index >= len(lines) or not lines[index].strip().strip(","):
                found = lines[index] if index < len(lines) else "the end of the file"
                raise LogParseError(
                    path, index + 1, f"row {row + 1} of {rows} of frame {number}", found
                )
            cells = lines[index].strip().split(",")
            while len(cells) > cols and not cells[-1].strip():
                cells.pop()  # comma padding
            if len(cells) != cols or any(not c.strip() for c in cells):
                raise LogParseError(
                    path, index + 1, f"{cols} comma separated values (or {_BLANK})", lines[index]
                )
            # A blank may be written in either case; every other cell is
            # parsed as written, so that a bad one is reported as such.
            data[index] = " ".join(_BLANK if c.strip().upper() == _BLANK else c for c in cells)
            index += 1
    if not frame_numbers:
        raise LogParseError(path, None, "at least one 'Frame <n>' block", "no frames")
    table = read_table(path, "\n".join(data), cols, "a row of cells", blank=_BLANK)
    cells_array = table.values.reshape(len(frame_numbers), rows, cols)
    pressure, force = _to_kpa_and_n(header, cells_array, area_m2)
    t = (np.asarray(frame_numbers, dtype=float) - frame_numbers[0]) / rate_hz
    return TactileStream(t=t, pressure_kpa=pressure, total_force_n=force, sensel_area_m2=area_m2)


def write_tekscan(stream: TactileStream, path: _Path) -> None:
    """Write ``stream`` as a Tekscan ASCII movie export in kPa (inverse of :func:`read_tekscan`)."""
    cells = np.asarray(stream.pressure_kpa, dtype=float)
    n, rows, cols = cells.shape
    rate_hz = stream.rate_hz if stream.rate_hz > 0 else 1.0
    numbers = 1 + np.rint((stream.t - (stream.t[0] if n else 0.0)) * rate_hz).astype(int)
    spacing_mm = float(np.sqrt(stream.sensel_area_m2 * 1e6))
    out = [
        "DATA_TYPE MOVIE",
        "SENSOR_TYPE prehension",
        f"ROWS {rows}",
        f"COLS {cols}",
        f"ROW_SPACING {spacing_mm:.6g} mm",
        f"COL_SPACING {spacing_mm:.6g} mm",
        f"SENSEL_AREA {stream.sensel_area_m2 * 1e6:.9g} mm2",
        "NOISE_THRESHOLD 0",
        f"SECONDS_PER_FRAME {1.0 / rate_hz:.9g}",
        "SCALE_FACTOR 1",
        "EXPONENT 0",
        f"START_FRAME {numbers[0] if n else 1}",
        f"END_FRAME {numbers[-1] if n else 0}",
        "UNITS kPa",
        "ASCII_DATA @@",
        "",
    ]
    for number, frame in zip(numbers.tolist(), cells.tolist(), strict=True):
        out.append(f"Frame {number}")
        out += [",".join(_BLANK if v != v else f"{v:.9g}" for v in row) for row in frame]
        out.append("")
    with atomic_write(path, "w") as handle:
        handle.write("\r\n".join(out) + "\r\n")
