"""What the commands derive from a session and store beside it in its MCAP file.

``segment -o`` and ``classify -o`` write the session again with these
records (docs/formats.md#mcap-sessions: ``/phases``, ``/events``, ``/posterior``); ``track -o``
adds the video frames (``/camera/image``) and the camera model
(``/camera/calibration``), which ``segment -o`` and ``classify -o`` of that
MCAP carry over (:func:`datasets.mcap_io.read_camera_extras`). Phases and events are
:class:`datasets.session.Phase` and :class:`datasets.session.Event`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from datasets.session import Event, Phase


@dataclass(frozen=True)
class PosteriorRecord:
    """One step of the online classifier as stored on ``/posterior``.

    Attributes
    ----------
    t : float, seconds from the session start (end of the step)
    step : int, 1-based step number
    probabilities : mapping of class name to posterior probability
    phase : str, the step's action phase or period name ("" when unknown)
    """

    t: float
    step: int
    probabilities: Mapping[str, float]
    phase: str = ""


@dataclass(frozen=True)
class Decision:
    """The classifier's decision, written as a ``decision`` event on ``/events``.

    Attributes
    ----------
    t : float, seconds from the session start: the end of the step from which
        the decision holds (the last step when undecided)
    target : str, the label predicted (``task`` or ``grasp``)
    label : str, the most probable class
    confidence : float, its posterior
    decided : bool, whether the posterior reached the threshold
    step : int or None, ``decided_at_step``
    """

    t: float
    target: str
    label: str
    confidence: float
    decided: bool
    step: int | None

    def message(self) -> str:
        """The event's text, e.g. ``task = pick-and-place (p 0.93), decided at step 4``."""
        what = f"{self.target} = {self.label} (p {self.confidence:.2f})"
        if self.decided and self.step is not None:
            return f"{what}, decided at step {self.step}"
        return f"{what}, undecided"


@dataclass(frozen=True, eq=False)
class CameraFrames:
    """Encoded video frames for ``/camera/image`` (``foxglove.CompressedImage``).

    Attributes
    ----------
    t : ndarray, shape (n,), seconds from the session start
    data : sequence of bytes, one encoded image each
    format : str, ``jpeg`` or ``png``
    stride : int, every ``stride``-th video frame was kept
    """

    t: np.ndarray
    data: Sequence[bytes]
    format: str = "jpeg"
    stride: int = 1


@dataclass(frozen=True, eq=False)
class CameraModel:
    """A pinhole camera for ``/camera/calibration`` (``foxglove.CameraCalibration``).

    Attributes
    ----------
    width, height : int, image size in pixels
    intrinsic : ndarray, shape (3, 3), ``K``
    projection : ndarray, shape (3, 4), ``P``
    rotation : ndarray, shape (3, 3), ``R`` (identity for a monocular camera)
    distortion : ndarray, shape (k,), plumb-bob coefficients (empty: none)
    """

    width: int
    height: int
    intrinsic: np.ndarray
    projection: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Derived:
    """What is written beside a session's own streams (all optional): action
    phases (``/phases``), contact events (``/events``), the classifier's steps
    (``/posterior``) and decision (a ``decision`` event on ``/events``), the
    video frames (``/camera/image``) and the camera (``/camera/calibration``)."""

    phases: Sequence[Phase] = ()
    events: Sequence[Event] = ()
    posteriors: Sequence[PosteriorRecord] = ()
    decision: Decision | None = None
    images: CameraFrames | None = None
    camera_model: CameraModel | None = None
