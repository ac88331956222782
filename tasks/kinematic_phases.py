"""Action phases and contact events from one hand sensor alone (docs/design.md#methods).

Without tactile force or an object sensor, the contact changes of a
manipulation show in the hand's kinematics: the hand slows to a stop to take
or leave an object and speeds up again (003 §4.1; Johansson & Flanagan's
grasp and release events). Each pronounced speed minimum in the motion is a
contact change, and the hand position there says *where* it happened.

Measured on the 330 FasTrak trajectories of the hand-polhemus dataset (wrist
sensor, 100 Hz): the hand-labelled ``.traj.res`` points lie on the wrist's
own path (median distance to the nearest wrist sample 5 mm), so the wrist
position at the speed minimum is reported without an offset correction.

Phases: ``reach`` from the start to the first event; between a ``grasp`` and
the next ``release`` ``transport``, between a ``release`` and the next
``grasp`` ``reach``; ``withdraw`` after the last event. Two or more events
alternate ``grasp``, ``release``, ... (pick-and-place: take, then put down);
a single event cannot tell a placement (a release) from a removal (a
grasp) from the kinematics, so it is named ``contact``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from datasets.session import Event, Phase
from tasks import _signal
from tasks._checks import check_length, check_points
from tasks.errors import TaskError


@dataclass(frozen=True)
class Segmentation:
    """Action phases and contact events of one trial.

    Attributes
    ----------
    phases : tuple of Phase
        In time order, seconds from the session start, contiguous.
    events : tuple of Event
        ``grasp`` / ``release`` (or ``contact``) with the hand position
        ``(x, y, z)`` then, metres, in the tracker stream's frame.
    method : str
        ``"multimodal"`` (force and/or object sensor) or ``"kinematic"``.
    """

    phases: tuple[Phase, ...]
    events: tuple[Event, ...]
    method: str

    def phase(self, name: str) -> Phase | None:
        """The first phase called ``name``, or None when it was not found."""
        for phase in self.phases:
            if phase.name == name:
                return phase
        return None


# The wrist-only segmentation's parameters, chosen on the hand-polhemus dataset
# (330 trials; tests/tasks/test_kinematic_phases.py holds the measured accuracy).
#: Moving-average window on the positions, s: the FasTrak wrist track carries
#: a ~20 Hz jitter that makes the raw speed useless for finding minima.
SMOOTHING_S = 0.15
#: Percentile of the speed taken as the trial's peak speed (robust to a single jump).
PEAK_PERCENTILE = 95.0
#: A speed minimum is a contact only when the speed there is below this
#: fraction of the peak speed.
STOP_FRACTION = 0.2
#: The speed must rise by this fraction of the peak speed on both sides of a
#: minimum; shallower dips are hesitations inside one movement, not a stop.
PROMINENCE_FRACTION = 0.15
#: When ``up`` is known, a contact lies at most this high above the lowest
#: point of the motion, m: the wrist height at a grasp varies with the object,
#: 0.34 m at most between the two contacts of a pick-and-place trial in the dataset.
CONTACT_BAND_M = 0.4
#: Fewest samples a trajectory needs.
MIN_SAMPLES = 10
#: A hand whose peak speed (:data:`PEAK_PERCENTILE`) stays below this, m/s,
#: never moved: no contact events (the 330 dataset trials peak at 1.15 m/s at
#: the least; a still hand's smoothed speed is rounding noise, ~1e-13 m/s,
#: whose minima would otherwise count as contacts).
MOVING_SPEED_M_S = 0.05


@dataclass(frozen=True)
class OnlineStopConfig:
    """The causal stop detector of :func:`online_stops`.

    Chosen on the 330 FasTrak trajectories of the hand-polhemus dataset
    (wrist, 100 Hz), counting the stops against the task (a pick-and-place
    takes and puts down, 2 stops; a placement or removal 1): with these
    values 108/110 and 219/220 trials have the right count when seen whole
    (``benchmarks/RESULTS.md``, "Online steps").

    Attributes
    ----------
    smoothing_s : float
        Trailing mean over positions and again over velocities, s (0.08: the
        ~20 Hz wrist jitter of the FasTrak; 0.15 s, the offline window,
        missed 12 more second stops).
    stop_speed_m_s : float
        The hand is stopped once its speed falls below this (0.6 m/s; the
        dataset's speed minima have a median of 0.06 and a 95th percentile of
        0.27 m/s after the heavier offline smoothing, and the trailing mean
        lags the dip, so a higher level catches the stop earlier).
    go_speed_m_s : float
        ...and moving again once it rises above this (0.8 m/s). The gap is the
        hysteresis that keeps noise at one level from making two stops.

    The detection lag - from the speed minimum to the moment a stop is
    known - is the group delay of the two trailing means, about
    ``smoothing_s`` (0.08 s) in all, within the 0.15 s the online contract
    allows; a stop is decided from the samples up to it alone.
    """

    smoothing_s: float = 0.08
    stop_speed_m_s: float = 0.6
    go_speed_m_s: float = 0.8


@dataclass(frozen=True)
class OnlineKinematics:
    """The causal kinematics of one hand trajectory.

    Attributes
    ----------
    smoothed : ndarray, shape (n, d)
        Trailing-mean positions.
    velocity : ndarray, shape (n, d)
        Trailing-mean backward-difference velocity, units per second.
    stops : ndarray, shape (k,), int
        Sample indices where the hand was found stopped (moving -> stopped).
    """

    smoothed: np.ndarray
    velocity: np.ndarray
    stops: np.ndarray


def online_stops(
    t: np.ndarray, positions: np.ndarray, config: OnlineStopConfig = OnlineStopConfig()
) -> OnlineKinematics:
    """Smoothed positions, velocities and hand stops, every one computed causally.

    The value at sample ``i`` depends on samples ``0..i`` only, so a trajectory
    cut at any sample gives the same values up to the cut (the online
    contract). A stop is the moving -> stopped transition of a hysteresis on
    the speed (:class:`OnlineStopConfig`); the hand must have moved first.

    Parameters
    ----------
    t : ndarray, shape (n,), seconds, increasing
    positions : ndarray, shape (n, d), metres (the stop levels are in m/s)
    config : OnlineStopConfig

    Returns
    -------
    OnlineKinematics
    """
    t = np.asarray(t, dtype=float)
    points = np.asarray(positions, dtype=float)
    # the samples of the last smoothing_s seconds: a window in time, not in
    # samples, so that it does not depend on a rate estimated from the whole
    index = np.arange(len(t))
    before = index - np.searchsorted(t, t - config.smoothing_s + 1e-9, side="left")
    smoothed = _signal.moving_average(points, before, 0)
    velocity = _signal.moving_average(_signal.trailing_velocity(t, smoothed), before, 0)
    speed = np.linalg.norm(velocity, axis=1)
    moving = _signal.hysteresis(speed, config.go_speed_m_s, config.stop_speed_m_s)
    stops = np.flatnonzero(moving[:-1] & ~moving[1:]) + 1
    return OnlineKinematics(smoothed, velocity, stops.astype(np.int64))


def contact_indices(
    t: np.ndarray, positions: np.ndarray, *, up: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of the contact changes and the smoothed trajectory.

    Parameters
    ----------
    t : ndarray, shape (n,), seconds, increasing
    positions : ndarray, shape (n, 3), metres
    up : ndarray, shape (3,), or None
        Unit vector away from the table; when given, minima higher than
        :data:`CONTACT_BAND_M` above the lowest point are dropped.

    Returns
    -------
    indices : ndarray, shape (k,), int, increasing
    smoothed : ndarray, shape (n, 3), metres

    Raises
    ------
    TaskError
        On malformed input (see :func:`segment_kinematic`).
    """
    t, positions, up_vector = _check_inputs(t, positions, up)
    rate = 1.0 / float(np.median(np.diff(t)))
    half = _signal.window_samples(SMOOTHING_S, rate) // 2
    smoothed = _signal.moving_average(positions, half, half)
    hand_speed = _signal.speed(t, smoothed)
    peak = float(np.percentile(hand_speed, PEAK_PERCENTILE))
    if peak < MOVING_SPEED_M_S:
        return np.zeros(0, dtype=np.int64), smoothed  # the hand never moved
    relative = hand_speed / peak
    minima = [
        i
        for i in _signal.valleys(relative, PROMINENCE_FRACTION)
        if relative[i] < STOP_FRACTION
    ]
    if up_vector is not None and minima:
        height = smoothed @ up_vector
        minima = [i for i in minima if height[i] - height.min() <= CONTACT_BAND_M]
    return np.asarray(minima, dtype=np.int64), smoothed


def segment_kinematic(
    t: np.ndarray, positions: np.ndarray, *, up: np.ndarray | None = None
) -> Segmentation:
    """Phases and contact events of a trial from one hand sensor.

    Parameters
    ----------
    t : ndarray, shape (n,), seconds, increasing
    positions : ndarray, shape (n, 3), metres, any fixed frame
    up : ndarray, shape (3,), or None
        Direction away from the table in the positions' frame (``(0, 0, 1)``
        for the session frame; :func:`estimate_up` for a set of ``.traj``
        files). ``None`` skips the height test: the speed structure alone
        decides (a single trial does not fix the table plane - measured on
        the dataset, per-trial estimates were 40-75 degrees off).

    Returns
    -------
    Segmentation
        ``method == "kinematic"``; event positions are the smoothed hand
        positions at the speed minima.

    Raises
    ------
    TaskError
        When ``t`` is not an increasing 1-D array matching ``positions``,
        ``positions`` is not a finite ``(n, 3)`` array, ``up`` is not a
        non-zero 3-vector, or there are fewer than :data:`MIN_SAMPLES`
        samples.
    """
    t = np.asarray(t, dtype=float)
    indices, smoothed = contact_indices(t, positions, up=up)
    names = _event_names(len(indices))
    events = tuple(
        Event(name, float(t[i]), _as_tuple(smoothed[i]))
        for name, i in zip(names, indices, strict=True)
    )
    return Segmentation(_phases(float(t[0]), float(t[-1]), events), events, "kinematic")


def estimate_up(
    trajectories: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    trim_fraction: float = 0.2,
) -> np.ndarray:
    """The table normal of a recording set-up, from many trials' contact points.

    The contacts of all trials lie near the table plane (offset by the object
    heights); a plane is fitted to them by least squares, the worst
    ``trim_fraction`` of residuals dropped and the plane refitted. The normal
    points toward the trials' start and end samples (the hand enters and
    leaves from above the table). On the 330 dataset files it is 4 degrees
    from the file frame's z axis.

    Parameters
    ----------
    trajectories : sequence of (t, positions)
        ``t`` shape (n,), seconds; ``positions`` shape (n, 3), metres.
    trim_fraction : float
        Share of contact points dropped as outliers before the refit.

    Returns
    -------
    ndarray, shape (3,), unit vector

    Raises
    ------
    TaskError
        When fewer than 3 contact points are found or they are collinear.
    """
    contacts: list[np.ndarray] = []
    ends: list[np.ndarray] = []
    for t, positions in trajectories:
        indices, smoothed = contact_indices(t, positions)
        contacts.extend(smoothed[indices])
        ends.extend((smoothed[0], smoothed[-1]))
    if len(contacts) < 3:
        raise TaskError(f"trajectories: expected at least 3 contact points, found {len(contacts)}")
    points = np.asarray(contacts)
    normal = _plane_normal(points)
    residual = np.abs((points - points.mean(axis=0)) @ normal)
    keep = residual <= np.quantile(residual, 1.0 - trim_fraction)
    if keep.sum() >= 3:
        normal = _plane_normal(points[keep])
    if float((np.mean(ends, axis=0) - points.mean(axis=0)) @ normal) < 0.0:
        normal = -normal
    return normal


def _plane_normal(points: np.ndarray) -> np.ndarray:
    """Unit normal of the least-squares plane through ``points`` (smallest singular vector)."""
    centred = points - points.mean(axis=0)
    _, singular, vt = np.linalg.svd(centred, full_matrices=False)
    if singular[1] <= 1e-9 * max(singular[0], 1e-300):
        raise TaskError("trajectories: contact points are collinear, the table plane is undefined")
    return np.asarray(vt[2] / np.linalg.norm(vt[2]))


def _event_names(count: int) -> list[str]:
    """``contact`` for a lone event, else alternating ``grasp`` / ``release``."""
    if count == 1:
        return ["contact"]
    return ["grasp" if k % 2 == 0 else "release" for k in range(count)]


def _phases(start: float, end: float, events: tuple[Event, ...]) -> tuple[Phase, ...]:
    """Contiguous phases between the events (see the module docstring)."""
    if not events:
        return (Phase("reach", start, end),)
    phases = [Phase("reach", start, events[0].t)]
    for before, after in zip(events[:-1], events[1:], strict=True):
        name = "transport" if before.name == "grasp" else "reach"
        phases.append(Phase(name, before.t, after.t))
    phases.append(Phase("withdraw", events[-1].t, end))
    return tuple(phases)


def _as_tuple(point: np.ndarray) -> tuple[float, float, float]:
    return (float(point[0]), float(point[1]), float(point[2]))


def _check_inputs(
    t: object, positions: object, up: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Coerce and validate the public arguments (see :func:`segment_kinematic`)."""
    points = check_points(positions, "positions")
    times = np.asarray(t, dtype=float)
    if times.ndim != 1 or times.shape[0] != points.shape[0]:
        raise TaskError(
            f"t: expected a 1-D array of {points.shape[0]} times matching positions, "
            f"got shape {times.shape}"
        )
    check_length(points, MIN_SAMPLES, "positions", "a kinematic segmentation")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise TaskError("t: expected finite, strictly increasing times in seconds")
    if up is None:
        return times, points, None
    up_vector = np.asarray(up, dtype=float)
    norm = float(np.linalg.norm(up_vector)) if up_vector.shape == (3,) else 0.0
    if not np.isfinite(norm) or norm == 0.0:
        raise TaskError(f"up: expected a non-zero finite 3-vector, got {up!r}")
    return times, points, up_vector / norm
