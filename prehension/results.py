"""Results stored in the recording: a session written again with what was derived from it.

``segment -o`` and ``classify -o`` (docs/cli.md) write each input's session to
MCAP with ``/phases`` (the action phases: name, start, end), ``/events``
(the contact events and the classifier's decision, as ``foxglove.Log``) and,
for ``classify``, ``/posterior`` (one number field per class after every
step), so that Foxglove's State Transitions, Log and Plot panels show them
beside the recording.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from datasets.derived import CameraFrames, CameraModel, Decision, Derived, PosteriorRecord
from datasets.mcap_io import read_camera_extras, write_session_mcap
from datasets.session import Phase, Session
from fusion.recognition import Recognition
from tasks.kinematic_phases import Segmentation


def posterior_records(recognition: Recognition) -> list[PosteriorRecord]:
    """The fused posterior after every step, at the step's end."""
    return [PosteriorRecord(s.t_end, s.step, dict(s.posterior), s.phase)
            for s in recognition.steps]


def decision(recognition: Recognition) -> Decision | None:
    """The decision at the end of ``decided_at_step`` (the last step when undecided)."""
    if not recognition.steps:
        return None
    at = recognition.decided_at_step
    step = recognition.steps[at - 1] if at else recognition.steps[-1]
    return Decision(step.t_end, recognition.target, recognition.label, recognition.confidence,
                    recognition.decided, at)


def step_phases(recognition: Recognition) -> list[Phase]:
    """The classifier's steps as phases (each from the previous step's end)."""
    phases, start = [], 0.0
    for s in recognition.steps:
        phases.append(Phase(s.phase, start, s.t_end))
        start = s.t_end
    return phases


def camera_extras(session: Session, source: str | os.PathLike[str]
                  ) -> tuple[CameraFrames | None, CameraModel | None]:
    """The video frames and camera model a camera session's MCAP ``source`` holds
    (``track -o`` stores them), so that the session written again with its
    results keeps them (a Foxglove layout's image panel); (None, None) for any
    other session or source."""
    path = Path(source)
    if session.camera is None or path.suffix.lower() != ".mcap" or not path.is_file():
        return None, None
    return read_camera_extras(path)


def write_results(
    session: Session,
    path: str | Path,
    *,
    segmentation: Segmentation | None = None,
    recognition: Recognition | None = None,
    images: CameraFrames | None = None,
    camera_model: CameraModel | None = None,
) -> None:
    """Write ``session`` to ``path`` (MCAP) with its segmentation and classification.

    ``/phases`` holds the segmentation's phases, or the classifier's steps
    when the session could not be segmented; ``/events`` the contact events
    and the decision; ``/posterior`` the classifier's steps; a camera
    session's frames and camera model go to ``/camera/image`` and
    ``/camera/calibration``.

    Raises
    ------
    DatasetError
        As :func:`datasets.mcap_io.write_session_mcap`.
    """
    extra: dict[str, Any] = {"images": images, "camera_model": camera_model}
    if segmentation is not None:
        extra["phases"] = segmentation.phases
        extra["events"] = segmentation.events
    if recognition is not None:
        extra.setdefault("phases", step_phases(recognition))
        extra["posteriors"] = posterior_records(recognition)
        extra["decision"] = decision(recognition)
    write_session_mcap(session, path, Derived(**extra))
