"""Writing Tekscan exports in units other than kPa, for the reader tests: the
project writes kPa only (``simulate --raw``, datasets.tekscan.write_tekscan)
and reads every unit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from datasets.session import TactileStream
from datasets.tekscan import FORCE_N, PRESSURE_KPA, UNIT_NAMES, _unit_key, write_tekscan

#: Largest raw count of an 8-bit sensel.
RAW_FULL_SCALE = 255


def write_tekscan_in(stream: TactileStream, path: Path, units: str) -> None:
    """Write ``stream`` with its values in ``units``: ``kPa``, ``N/cm^2``, ``MPa``,
    ``psi``, ``N``, ``lbf`` (per-sensel force) or ``Raw`` (counts 0-255 with a
    ``SCALE_FACTOR`` mapping the largest pressure to full scale)."""
    unit = _unit_key(units)
    pressure = np.asarray(stream.pressure_kpa, dtype=float)
    scale = 1.0
    if unit in PRESSURE_KPA:
        cells = pressure / PRESSURE_KPA[unit]
    elif unit in FORCE_N:
        cells = pressure * 1000.0 * stream.sensel_area_m2 / FORCE_N[unit]
    else:
        assert unit == "raw", units
        peak = float(np.nanmax(pressure)) if np.isfinite(pressure).any() else 0.0
        scale = peak / RAW_FULL_SCALE if peak > 0 else 1.0
        cells = np.rint(pressure / scale)
    write_tekscan(TactileStream(stream.t, cells, stream.total_force_n, stream.sensel_area_m2), path)
    text = path.read_bytes()
    text = text.replace(b"\r\nSCALE_FACTOR 1\r\n", f"\r\nSCALE_FACTOR {scale:.9g}\r\n".encode())
    text = text.replace(b"\r\nUNITS kPa\r\n", f"\r\nUNITS {UNIT_NAMES[unit]}\r\n".encode())
    path.write_bytes(text)
