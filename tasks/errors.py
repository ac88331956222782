"""The exception family of :mod:`tasks`.

Every error a public function of the package raises for unusable input is a
:class:`TaskError`, with a one-line message naming the argument or session,
what was expected and what came. The boundary checks that raise them live in
:mod:`tasks._checks`. :class:`TaskError` is a
``datasets.errors.PrehensionError``; an estimator used before :meth:`fit`
raises the project's one :class:`~datasets.errors.NotFittedError`,
re-exported here.
"""

from __future__ import annotations

from datasets.errors import NotFittedError, PrehensionError

__all__ = [
    "MissingStream", "NoContact", "NoHandSeen", "NotFittedError", "TaskError", "TrajectoryTooShort",
]


class TaskError(PrehensionError):
    """Root of every error raised by :mod:`tasks` for unusable input."""


class TrajectoryTooShort(TaskError):
    """A trajectory has fewer samples than an algorithm needs.

    Parameters
    ----------
    name : str
        The argument (e.g. ``"points"``).
    needed : int
        The minimum number of samples.
    given : int
        The number of samples received.
    why : str
        What the samples are needed for (e.g. ``"8 slices"``).
    """

    def __init__(self, name: str, needed: int, given: int, why: str) -> None:
        self.name = name
        self.needed = needed
        self.given = given
        super().__init__(
            f"{name}: needed at least {needed} samples for {why}, given {given}"
        )


class MissingStream(TaskError):
    """A session lacks a stream, or a station of its stream, that an algorithm needs.

    Parameters
    ----------
    session : str
        The session's name (or the input it came from).
    stream : str
        What is missing: a stream (``"tracker"``) or a station role of it.
    why : str
        What it is needed for (e.g. ``"action phases"``).
    found : str, optional
        What the session has instead, for a missing station.
    """

    def __init__(self, session: str, stream: str, why: str, found: str | None = None) -> None:
        self.session = session
        self.stream = stream
        if found is None:
            message = f"{session}: no {stream} stream, needed for {why}"
        else:
            message = f"{session}: no {stream}, needed for {why}; found {found}"
        super().__init__(message)


class NoContact(TaskError):
    """A multimodal session shows no contact yet: the grip force never rises and
    the object never moves (a whole recording without a grasp, or one cut
    during the reach)."""


class NoHandSeen(TaskError):
    """A camera track in which the hand was seen on fewer than 2 frames: a video
    where the hand never showed (or never became the tracked hand), or one cut
    before it did. There is no hand trajectory, but the recording is valid: it
    classifies as the prior, undecided (:func:`tasks.steps.extract_steps` gives
    it no step).

    Parameters
    ----------
    session : str
        The session's name (or the input it came from).
    frames : int
        The frames of the camera track.
    seen : int
        The frames with a hand position (0 or 1).
    """

    def __init__(self, session: str, frames: int, seen: int) -> None:
        self.session = session
        self.frames = frames
        self.seen = seen
        super().__init__(f"{session}: the camera track holds fewer than 2 hand positions "
                         f"({seen} of {frames} frames): no hand trajectory")
