"""The in-memory model of one recording.

A :class:`Session` holds one stream per device, each with its own time array
in seconds from the shared trigger (docs/formats.md#units-and-frames). Units and
frames are converted once, by the importers: positions are metres in the session frame (right
handed, z up), orientations unit quaternions ``(w, x, y, z)``, pressures kPa
and forces newtons. A ``.traj`` recording keeps its file's own frame
(``TrackerStream.frame == "file"``).

Streams are frozen records of numpy arrays; a session converts to a plain dict
with :meth:`Session.to_dict` (arrays stay arrays).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

#: The labels a model can learn to predict.
TARGETS = ("task", "grasp")

#: Roles a tracker station may have.
STATION_ROLES = ("thumb", "index", "middle", "ring", "pinky", "wrist", "object")


class _Sampled:
    """What every stream tells of its time array ``t`` (seconds)."""

    t: np.ndarray

    @property
    def samples(self) -> int:
        """Number of samples (frames)."""
        return int(self.t.shape[0])

    @property
    def rate_hz(self) -> float:
        """Median sampling rate, Hz (0 when fewer than two samples)."""
        if self.t.size < 2:
            return 0.0
        dt = float(np.median(np.diff(self.t)))
        return 1.0 / dt if dt > 0 else 0.0

    @property
    def duration_s(self) -> float:
        """Duration of the stream including the last sample period, s."""
        if self.t.size == 0:
            return 0.0
        rate = self.rate_hz
        return float(self.t[-1] - self.t[0]) + (1.0 / rate if rate > 0 else 0.0)


@dataclass(frozen=True, eq=False)
class TrackerStream(_Sampled):
    """Poses of every tracker station, one row per tracker frame.

    Attributes
    ----------
    t : ndarray, shape (n,), seconds from the trigger
    positions : ndarray, shape (n, stations, 3), metres
    orientations : ndarray, shape (n, stations, 4), unit quaternions (w, x, y, z)
    stations : tuple of str
        The role of each station in order (``thumb``, ``index``, ..., ``wrist``,
        ``object``).
    frame : str
        ``"session"`` (z up) or ``"file"`` (a ``.traj`` file's own frame).
    """

    t: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    stations: tuple[str, ...]
    frame: str = "session"

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        s = len(self.stations)
        if self.positions.shape != (n, s, 3):
            raise ValueError(f"positions: expected shape ({n}, {s}, 3), got {self.positions.shape}")
        if self.orientations.shape != (n, s, 4):
            raise ValueError(
                f"orientations: expected shape ({n}, {s}, 4), got {self.orientations.shape}"
            )

    def has(self, role: str) -> bool:
        """Whether a station with ``role`` is present."""
        return role in self.stations

    def position(self, role: str) -> np.ndarray:
        """Positions of the station with ``role``, shape (n, 3), metres.

        Raises
        ------
        KeyError
            When no station has that role.
        """
        if role not in self.stations:
            have = ", ".join(self.stations)
            raise KeyError(f"no tracker station with role {role!r} (have {have})")
        return self.positions[:, self.stations.index(role), :]

    def orientation(self, role: str) -> np.ndarray:
        """Quaternions ``(w, x, y, z)`` of the station with ``role``, shape (n, 4)."""
        if role not in self.stations:
            have = ", ".join(self.stations)
            raise KeyError(f"no tracker station with role {role!r} (have {have})")
        return self.orientations[:, self.stations.index(role), :]

    def hand_role(self) -> str:
        """The station that stands for the hand: ``wrist`` if present, else the
        first finger in ``index, middle, thumb, ring, pinky`` order."""
        for role in ("wrist", "index", "middle", "thumb", "ring", "pinky"):
            if role in self.stations:
                return role
        raise KeyError("no hand station (wrist or finger) in the tracker stream")

    def hand_position(self) -> np.ndarray:
        """The hand's trajectory, shape (n, 3), metres: the wrist sensor, or the
        mean of the finger stations present (a stand-in for the palm centre)."""
        if "wrist" in self.stations:
            return self.position("wrist")
        fingers = [i for i, r in enumerate(self.stations) if r in STATION_ROLES[:5]]
        if not fingers:
            raise KeyError("no hand station (wrist or finger) in the tracker stream")
        return self.positions[:, fingers, :].mean(axis=1)


@dataclass(frozen=True, eq=False)
class GloveStream(_Sampled):
    """CyberGlove flexure samples.

    Attributes
    ----------
    t : ndarray, shape (n,), seconds
    raw : ndarray, shape (n, sensors), int (0-255, higher is more flexed)
    sensor_names : tuple of str, in the order of docs/formats.md#device-logs, 18 or 22 sensors
    angles : ndarray, shape (n, sensors), radians, or None when uncalibrated
    """

    t: np.ndarray
    raw: np.ndarray
    sensor_names: tuple[str, ...]
    angles: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class TactileStream(_Sampled):
    """Tekscan pressure frames.

    Attributes
    ----------
    t : ndarray, shape (n,), seconds
    pressure_kpa : ndarray, shape (n, rows, cols), kPa (blanked cells are NaN)
    total_force_n : ndarray, shape (n,), newtons
    sensel_area_m2 : float, area of one sensel, m²
    """

    t: np.ndarray
    pressure_kpa: np.ndarray
    total_force_n: np.ndarray
    sensel_area_m2: float


@dataclass(frozen=True, eq=False)
class CameraStream(_Sampled):
    """Hand and object tracks from video, one row per frame (pixels, origin top left).

    Attributes
    ----------
    t : ndarray, shape (n,), seconds
    center : ndarray, shape (n, 2), hand window centre (NaN where lost)
    box : ndarray, shape (n, 4), hand window ``x, y, w, h`` (NaN where lost)
    predicted : ndarray, shape (n, 2), predicted hand centre
    lost : ndarray, shape (n,), bool
    object_center : ndarray, shape (n, 2), NaN where the object was not found
    object_corners : ndarray, shape (n, 4, 2), NaN where not found
    object_inliers : ndarray, shape (n,), int
    image_size : tuple of int, ``(width, height)``
    """

    t: np.ndarray
    center: np.ndarray
    box: np.ndarray
    predicted: np.ndarray
    lost: np.ndarray
    object_center: np.ndarray
    object_corners: np.ndarray
    object_inliers: np.ndarray
    image_size: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class Phase:
    """One action phase, times in seconds from the session start."""

    name: str
    start: float
    end: float


@dataclass(frozen=True)
class Event:
    """A contact change (``grasp``, ``release``) with the hand position then.

    ``t`` is NaN when only the position is known (``.traj.res`` ground truth);
    ``position`` is in the tracker stream's frame, metres.
    """

    name: str
    t: float
    position: tuple[float, float, float] | None = None


@dataclass(frozen=True, eq=False)
class Session:
    """One recording: labels, device streams and ground truth where known.

    Attributes
    ----------
    name : str
        Short name (folder name or file stem).
    labels : dict of str to str
        ``task``, ``grasp``, ``subject``, ``object``, ``trial``, ... (all strings).
    tracker, glove, tactile, camera : stream or None
    truth_phases : tuple of Phase
        Ground-truth phases (simulated sessions).
    truth_events : tuple of Event
        Ground-truth contact events (simulated sessions; ``.traj.res``).
    object_position : ndarray, shape (3,), or None
        Where the object stands at the start, metres, when known without an
        object sensor (e.g. simulated wrist-only sessions).
    source : dict of str to str
        Where the data came from: device files, units, rates (strings).
    """

    name: str
    labels: dict[str, str] = field(default_factory=dict)
    tracker: TrackerStream | None = None
    glove: GloveStream | None = None
    tactile: TactileStream | None = None
    camera: CameraStream | None = None
    truth_phases: tuple[Phase, ...] = ()
    truth_events: tuple[Event, ...] = ()
    object_position: np.ndarray | None = None
    source: dict[str, str] = field(default_factory=dict)

    def streams(self) -> dict[str, TrackerStream | GloveStream | TactileStream | CameraStream]:
        """The streams that are present, by name (``tracker``, ``glove``, ...)."""
        out: dict[str, Any] = {}
        for key in ("tracker", "glove", "tactile", "camera"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        return out

    def label(self, key: str) -> str | None:
        """A label's value, or None."""
        return self.labels.get(key)

    def with_labels(self, extra: Mapping[str, str]) -> Session:
        """A copy with ``extra`` labels added (overriding existing keys)."""
        return replace(self, labels={**self.labels, **{k: str(v) for k, v in extra.items()}})

    def until(self, t_end: float) -> Session:
        """The session as seen up to time ``t_end`` (s): every stream cut there.

        Ground truth is kept whole; an online classifier sees only the streams.
        """
        cut: dict[str, Any] = {}
        for key, stream in self.streams().items():
            keep = stream.t <= t_end + 1e-12
            values = {}
            for name in stream.__dataclass_fields__:
                value = getattr(stream, name)
                if isinstance(value, np.ndarray) and value.shape[:1] == stream.t.shape:
                    value = value[keep]
                values[name] = value
            cut[key] = type(stream)(**values)
        return replace(self, **cut)

    def summary(self) -> dict[str, Any]:
        """The ``inspect --json`` object of docs/cli.md, without ``input``."""
        streams: dict[str, Any] = {}
        for key, stream in self.streams().items():
            entry: dict[str, Any] = {
                "samples": stream.samples,
                "rate_hz": round(stream.rate_hz, 3),
                "duration_s": round(stream.duration_s, 3),
            }
            if isinstance(stream, TrackerStream):
                entry["stations"] = list(stream.stations)
            if isinstance(stream, GloveStream):
                entry["sensors"] = int(stream.raw.shape[1])
            if isinstance(stream, TactileStream):
                entry["rows"], entry["cols"] = (int(v) for v in stream.pressure_kpa.shape[1:])
            streams[key] = entry
        return {"labels": dict(self.labels), "streams": streams}

    def __repr__(self) -> str:
        parts = []
        for key, stream in self.streams().items():
            parts.append(f"{key}={stream.samples}@{stream.rate_hz:.0f}Hz")
        labels = ", ".join(f"{k}={v}" for k, v in self.labels.items())
        return f"Session({self.name!r}, {' '.join(parts) or 'no streams'}, labels: {labels or '-'})"
