"""Writing the Liberty variants that no command writes, for the reader tests:
binary (F1) logs, a raw folder whose log is binary or in other units, station
tokens with a suffix (``01C``). ``simulate --raw`` writes ASCII logs in inches
(datasets.liberty.write_liberty_ascii); the project reads all of these."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from datasets import _liberty_binary as binary
from datasets.liberty import DEFAULT_FIELDS, DEFAULT_RATE_HZ, _records_to_write
from datasets.output import atomic_write
from datasets.session import TrackerStream


def write_liberty_binary(
    stream: TrackerStream,
    path: str | os.PathLike[str],
    *,
    fields: Sequence[str] = DEFAULT_FIELDS,
    units: str = "in",
    rate_hz: float = DEFAULT_RATE_HZ,
    first_frame: int = 0,
    station_numbers: Sequence[int] | None = None,
) -> None:
    """Write ``stream`` as a Liberty binary (F1) log (inverse of ``read_liberty_binary``).

    Raises
    ------
    SessionFormatError
        Unknown ``units`` or ``fields``, or ``station_numbers`` that do not fit.
    """
    numbers, items = _records_to_write(
        path, stream, fields, units, rate_hz, first_frame, station_numbers
    )
    dtype = binary.record_dtype(fields)
    out = np.zeros((stream.samples, len(numbers)), dtype=dtype)
    out["sync"] = binary.SYNC
    out["station"] = np.asarray(numbers, dtype=np.uint8)
    out["command"] = ord("C")  # the init command of continuous output
    out["size"] = dtype.itemsize - binary.HEADER.itemsize
    for name in fields:
        out[name] = items[name]
    with atomic_write(path, "wb") as handle:
        handle.write(out.tobytes())


def suffix_stations(path: Path, suffix: bytes) -> None:
    """Append ``suffix`` to every station token of an ASCII log (``01`` -> ``01C``)."""
    lines = path.read_bytes().split(b"\r\n")
    path.write_bytes(b"\r\n".join(
        line.replace(b" ", suffix + b" ", 1) if line else line for line in lines
    ))


def make_binary_folder(folder: Path, tracker: TrackerStream, *, units: str = "in",
                       first_frame: int = 0) -> None:
    """Turn the raw folder ``write_raw_folder`` wrote for ``tracker`` into one whose
    Polhemus log is binary (``polhemus.bin``) in ``units``, counting from ``first_frame``."""
    doc = json.loads((folder / "session.json").read_text())
    block = doc["polhemus"]
    shifted = TrackerStream(tracker.t - tracker.t[0], tracker.positions, tracker.orientations,
                            tracker.stations, tracker.frame)
    write_liberty_binary(shifted, folder / "polhemus.bin", fields=block["fields"], units=units,
                         rate_hz=block["rate_hz"], first_frame=first_frame)
    (folder / block["file"]).unlink()
    block.update(file="polhemus.bin", format="binary", units=units)
    (folder / "session.json").write_text(json.dumps(doc, indent=2) + "\n")
