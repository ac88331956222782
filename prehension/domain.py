"""What a model can judge: the input it was trained on, recorded in the model.

A model learned from tracker sessions reads hand positions in metres; one
learned from camera tracks reads pixels. Its features assume the streams it
was trained with (a tactile stream changes the step layout, a glove adds the
grasp types), and its tables and neighbours have only seen recordings of the
durations and sizes of its training set. :class:`InputDomain` records that
at training time, and at classification time

* refuses an input of another modality (so other units) or without a stream
  every training session had: the answer would be a number with no meaning
  (:class:`~fusion.errors.ModelMismatchError`, one line saying what the model
  needs);
* lists what is far outside the training ranges - longer or larger by more
  than :data:`RANGE_FACTOR`, or with streams the model never saw - so that
  the result says ``"in_distribution": false`` and the command warns.

A recording cut early (``classify --until``, or one that stopped) is a prefix
of something seen in training: shorter is never flagged, and smaller only
against what the training recordings had covered *by the same elapsed time*
(:data:`SMALL_FACTOR`): a session in smaller units (millimetres read as
metres) or a hand that never moves is nothing a training recording did, and
a prefix of one is not flagged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from datasets.fields import Fields
from datasets.session import Session
from fusion.errors import FusionError, ModelMismatchError
from tasks.errors import NoHandSeen
from tasks.steps import hand_trajectory

#: Units of the hand positions of each modality (docs/formats.md#units-and-frames).
UNITS = {"tracker": "metres", "camera": "pixels"}

#: How far beyond the longest (largest) training recording an input is still
#: judged in distribution. Measured on the 330 real FasTrak trajectories
#: leaving one user out: no held-out trial is longer or larger than 1.25x the
#: other users' longest and largest (``benchmarks/RESULTS.md``, "What a model
#: can judge"); 1.5 leaves room for a slower or wider subject.
RANGE_FACTOR = 1.5

#: How far below the smallest extent any training recording had reached by the
#: same elapsed time an input is still judged in distribution. Measured on the
#: 330 real FasTrak trajectories leaving one user out, at 0.1-4 s: no held-out
#: trial covered less than 0.5x the other users' smallest by then (user 1 at
#: 1 s; ``benchmarks/RESULTS.md``, "What a model can judge"); 4 leaves room.
#: A session in millimetres read as metres is 1000x below.
SMALL_FACTOR = 4.0

#: Elapsed times (s from the first sample) at which the training recordings'
#: extent so far is kept (:attr:`InputDomain.reach`).
REACH_TIMES = (0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)

#: The streams a session may hold, in the order they are named.
STREAMS = ("tracker", "glove", "tactile", "camera")


def modality(session: Session) -> str | None:
    """``tracker`` or ``camera``: where the hand trajectory comes from
    (:func:`tasks.steps.hand_trajectory` reads the tracker first); None for
    a session with neither (which the step extraction refuses)."""
    if session.tracker is not None:
        return "tracker"
    return "camera" if session.camera is not None else None


def one_modality(sessions: Sequence[Session]) -> str:
    """The modality of the training sessions.

    Raises
    ------
    FusionError
        When they mix tracker sessions and camera tracks (metres and pixels).
    """
    first: dict[str, str] = {}
    for session in sessions:
        kind = modality(session)
        if kind is not None:
            first.setdefault(kind, session.name)
    if len(first) > 1:
        raise FusionError(
            f"{first['camera']}: a camera track (pixels) among tracker sessions (metres, "
            f"e.g. {first['tracker']}): train one model per modality")
    return next(iter(first), "tracker")


def _extent(points: np.ndarray) -> float:
    """Diagonal of the hand path's bounding box, in the modality's units."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    if len(finite) == 0:
        return 0.0
    return float(np.linalg.norm(finite.max(axis=0) - finite.min(axis=0)))


def _measure(session: Session) -> tuple[float, float, tuple[float, ...]]:
    """Duration, extent and the extent reached by each of :data:`REACH_TIMES`
    (the whole extent for a recording that ended before)."""
    try:
        t, points = hand_trajectory(session)
    except NoHandSeen:
        # no hand seen: nothing that could lie beyond the training
        return 0.0, 0.0, (0.0,) * len(REACH_TIMES)
    if len(t) == 0:
        return 0.0, 0.0, (0.0,) * len(REACH_TIMES)
    elapsed = t - t[0]
    reach = tuple(_extent(points[elapsed <= when]) for when in REACH_TIMES)
    return float(elapsed[-1]), _extent(points), reach


@dataclass(frozen=True)
class InputDomain:
    """The input a model was trained on.

    Attributes
    ----------
    modality : str
        ``tracker`` or ``camera``.
    streams : tuple of str
        The streams every training session had (:data:`STREAMS` order).
    duration_s : (float, float)
        Shortest and longest hand trajectory, s.
    extent : (float, float)
        Smallest and largest bounding-box diagonal of the hand path, in :attr:`units`.
    reach : tuple of float
        The smallest extent any training recording had reached by each of
        :data:`REACH_TIMES`, in :attr:`units`.
    """

    modality: str
    streams: tuple[str, ...]
    duration_s: tuple[float, float]
    extent: tuple[float, float]
    reach: tuple[float, ...]

    @property
    def units(self) -> str:
        return UNITS[self.modality]

    @classmethod
    def of(cls, sessions: Sequence[Session]) -> InputDomain:
        """The domain of the training sessions (each with a hand trajectory).

        Raises
        ------
        FusionError
            When they mix tracker sessions and camera tracks (:func:`one_modality`).
        """
        kind = one_modality(sessions)
        shared = set.intersection(*(set(s.streams()) for s in sessions))
        measured = [_measure(s) for s in sessions]
        sizes = np.array([m[:2] for m in measured])
        reach = np.array([m[2] for m in measured]).min(axis=0)
        return cls(kind, tuple(k for k in STREAMS if k in shared),
                   (float(sizes[:, 0].min()), float(sizes[:, 0].max())),
                   (float(sizes[:, 1].min()), float(sizes[:, 1].max())),
                   tuple(float(r) for r in reach))

    def needs(self) -> str:
        """What the model needs, in words."""
        what = "camera tracks" if self.modality == "camera" else "tracker sessions"
        return (f"{what} (hand positions in {self.units}; streams: "
                f"{', '.join(self.streams)})")

    def check(self, session: Session, name: str) -> tuple[str, ...]:
        """Refuse what the model cannot judge; list what lies outside its training.

        Returns
        -------
        tuple of str
            Why ``session`` is out of distribution, one phrase each; empty
            when it is within.

        Raises
        ------
        ModelMismatchError
            Another modality, or a stream the model needs is missing.
        """
        kind = modality(session)
        if kind is None:
            return ()  # no hand trajectory: the step extraction says so
        if kind != self.modality:
            what = "a camera track" if kind == "camera" else "a tracker session"
            raise ModelMismatchError(
                f"{name}: {what} (hand positions in {UNITS[kind]}); the model was trained on "
                f"{self.needs()}")
        have = set(session.streams())
        missing = [k for k in self.streams if k not in have]
        if missing:
            raise ModelMismatchError(
                f"{name}: no {' or '.join(missing)} stream; the model was trained on "
                f"{self.needs()}")
        outside = []
        extra = [k for k in STREAMS if k in have and k not in self.streams]
        if extra:
            outside.append(f"it has {' and '.join(extra)}, which the model was not trained on")
        duration, extent, reach = _measure(session)
        if duration > RANGE_FACTOR * self.duration_s[1]:
            outside.append(f"{duration:.1f} s long; the model was trained on "
                           f"{self.duration_s[0]:.1f}-{self.duration_s[1]:.1f} s")
        if extent > RANGE_FACTOR * self.extent[1]:
            outside.append(f"the hand spans {extent:.3g} {self.units}; the model was trained "
                           f"on {self.extent[0]:.3g}-{self.extent[1]:.3g} {self.units}")
        below = self._below(duration, reach)
        if below is not None:
            when, seen, least = below
            outside.append(f"the hand moved {seen:.3g} {self.units} in its first {when:g} s; "
                           f"every training recording had moved at least {least:.3g} "
                           f"{self.units} by then")
        return tuple(outside)

    def _below(self, duration: float, reach: tuple[float, ...]
               ) -> tuple[float, float, float] | None:
        """The first elapsed time by which the input covered less than
        1 / :data:`SMALL_FACTOR` of the least a training recording had: (time,
        the input's extent, the training's); None when there is none."""
        for when, seen, least in zip(REACH_TIMES, reach, self.reach, strict=True):
            if when > duration:
                break
            if seen * SMALL_FACTOR < least:
                return when, seen, least
        return None

    def to_dict(self) -> dict[str, Any]:
        return {"modality": self.modality, "units": self.units, "streams": list(self.streams),
                "duration_s": list(self.duration_s), "extent": list(self.extent),
                "reach": {"t": list(REACH_TIMES), "extent": list(self.reach)}}

    @classmethod
    def from_dict(cls, data: Any, source: str, where: str = "input") -> InputDomain:
        """Read :meth:`to_dict` output back, every field checked.

        Raises
        ------
        ModelMismatchError
        """
        fields = Fields(data, source, where, ModelMismatchError)
        kind = fields.text("modality", tuple(UNITS))
        fields.same("units", fields.text("units", tuple(UNITS.values())), UNITS[kind],
                    f"the units of {kind} sessions:")
        streams = fields.names("streams", 1, STREAMS)
        if kind not in streams:
            fields.fail("streams", f"a list holding {kind!r}", list(streams))
        ranges = []
        for key in ("duration_s", "extent"):
            low, high = fields.array(key, (2,), 0)
            if low > high:
                fields.fail(key, "[shortest, longest]", [low, high])
            ranges.append((float(low), float(high)))
        inner = fields.sub("reach")
        times = inner.array("t", (len(REACH_TIMES),), 0)
        if tuple(float(x) for x in times) != REACH_TIMES:
            inner.fail("t", f"the times {list(REACH_TIMES)}", times.tolist())
        reach = tuple(float(x) for x in inner.array("extent", (len(REACH_TIMES),), 0))
        return cls(kind, streams, ranges[0], ranges[1], reach)
