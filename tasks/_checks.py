"""Boundary checks of :mod:`tasks`: coerce the input of a public function or raise.

Every public function of the package validates its arrays with these small
``check_*`` helpers, so that bad input fails at the boundary with one line
naming the argument, what was expected and what came; inside, the data are
trusted.
"""

from __future__ import annotations

import numpy as np

from datasets.session import Session, TrackerStream
from tasks.errors import MissingStream, TaskError, TrajectoryTooShort

#: Station roles that can stand for the hand (TrackerStream.hand_role's order).
HAND_ROLES = ("wrist", "index", "middle", "thumb", "ring", "pinky")


def check_points(
    points: object, name: str = "points", dims: tuple[int, ...] = (3,)
) -> np.ndarray:
    """Coerce a trajectory to a finite float64 ``(n, d)`` array.

    Parameters
    ----------
    points : array_like, shape (n, d)
        The trajectory.
    name : str
        Argument name for the error message.
    dims : tuple of int
        Accepted values of ``d``.

    Returns
    -------
    ndarray, shape (n, d), float64

    Raises
    ------
    TaskError
        When the array is not 2-D, has a column count outside ``dims``, or
        holds NaN or infinite values.
    """
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] not in dims:
        expected = " or ".join(f"(n, {d})" for d in dims)
        raise TaskError(f"{name}: expected an array of shape {expected}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise TaskError(f"{name}: expected finite values, found NaN or infinity")
    return array


def check_length(array: np.ndarray, needed: int, name: str, why: str) -> None:
    """Raise :class:`TrajectoryTooShort` when ``len(array) < needed``."""
    if len(array) < needed:
        raise TrajectoryTooShort(name, needed, len(array), why)


def check_boundaries(
    boundaries: object, n: int | None, name: str = "boundaries"
) -> np.ndarray:
    """Coerce slice or phase boundaries to a non-decreasing int array within ``[0, n]``.

    Parameters
    ----------
    boundaries : array_like, shape (k + 1,)
        Start index of every slice followed by the end of the last one.
    n : int or None
        Length of the sequence being sliced (``None``: no upper bound).
    name : str
        Argument name for the error message.

    Returns
    -------
    ndarray, shape (k + 1,), int64

    Raises
    ------
    TaskError
        When there are fewer than two boundaries, they decrease, or they fall
        outside ``[0, n]``.
    """
    array = np.asarray(boundaries)
    if array.ndim != 1 or array.size < 2 or not np.issubdtype(array.dtype, np.integer):
        raise TaskError(
            f"{name}: expected at least 2 integer indices in a 1-D array, got {array!r}"
        )
    array = array.astype(np.int64)
    upper = np.inf if n is None else n
    if np.any(np.diff(array) < 0) or array[0] < 0 or array[-1] > upper:
        raise TaskError(
            f"{name}: expected non-decreasing indices within [0, {upper}], "
            f"got {array.tolist()}"
        )
    return array


def check_hand_tracker(session: Session, why: str) -> TrackerStream:
    """The session's tracker stream, checked to hold a station for the hand.

    Parameters
    ----------
    session : Session
    why : str
        What the hand trajectory is needed for, for the error message.

    Returns
    -------
    TrackerStream
        Whose :meth:`~datasets.session.TrackerStream.hand_position` works.

    Raises
    ------
    MissingStream
        When the session has no tracker stream, or none of its stations is
        the wrist or a finger (e.g. a Liberty log whose stations are only
        numbered ``station<n>``).
    TaskError
        When the hand's position is not finite at some sample (a NaN in the
        log), naming the session, the station and the first such sample.
    """
    tracker = session.tracker
    if tracker is None:
        raise MissingStream(session.name, "tracker", why)
    if not any(tracker.has(role) for role in HAND_ROLES):
        raise MissingStream(
            session.name,
            "tracker station for the hand (wrist or a finger)",
            why,
            f"{', '.join(tracker.stations) or 'no stations'} (name the stations' roles "
            "in a session.json)",
        )
    lost = ~np.all(np.isfinite(tracker.hand_position()), axis=1)
    if lost.any():
        first = int(np.argmax(lost))
        raise TaskError(
            f"{session.name}: tracker station {tracker.hand_role()!r}: expected finite "
            f"positions ({why}), found NaN or infinity at sample {first + 1} of "
            f"{len(lost)} (t = {float(tracker.t[first]):.3f} s)")
    return tracker
