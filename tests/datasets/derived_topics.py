"""Reading back the derived topics of a session file (``/phases``, ``/posterior``),
for the tests of what ``write_session_mcap``, ``segment -o`` and ``classify -o``
write: nothing in the project reads them, Foxglove shows them."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader

from datasets.derived import PosteriorRecord
from datasets.session import Phase


def read_derived(path: str | Path) -> tuple[tuple[Phase, ...], tuple[PosteriorRecord, ...]]:
    """The ``/phases`` and ``/posterior`` records of an MCAP session, in log-time order."""
    phases: list[Phase] = []
    posteriors: list[PosteriorRecord] = []
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        origin = 0
        for entry in reader.iter_metadata():
            if entry.name == "session":
                origin = int(entry.metadata.get("time_origin_ns", "0"))
        for _, channel, message in reader.iter_messages(log_time_order=True):
            msg = json.loads(message.data)
            if channel.topic == "/phases":
                phases.append(Phase(msg["name"], float(msg["start"]), float(msg["end"])))
            elif channel.topic == "/posterior":
                classes = json.loads(channel.metadata["classes"])
                fields = json.loads(channel.metadata["fields"])
                probabilities = {c: float(msg[f]) for c, f in zip(classes, fields, strict=True)}
                posteriors.append(PosteriorRecord((message.log_time + origin) / 1e9, msg["step"],
                                                  probabilities, msg.get("phase", "")))
    return tuple(phases), tuple(posteriors)
