"""The end-to-end pipeline the CLI and notebooks share: load, train, classify, evaluate.

It only composes the five packages: sessions from :mod:`datasets`, camera
tracks from :mod:`tracking`, steps and features from :mod:`tasks`, decisions
from :mod:`fusion`.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from datasets.derived import CameraModel
from datasets.errors import DatasetError
from datasets.fields import Fields
from datasets.loader import load_sessions
from datasets.recording_time import dated_by_file
from datasets.session import TARGETS, Session
from fusion.errors import FusionError, ModelMismatchError  # noqa: F401  (re-exported for the CLI)
from fusion.model_file import load_model, save_model
from fusion.recogniser import RecogniserConfig, TaskRecogniser, paper_config
from fusion.recognition import Recognition
from prehension.domain import InputDomain, one_modality
from tasks.errors import TaskError
from tasks.generalize import GeneralizeConfig, GeneralTrajectory, generalize_sessions
from tasks.grasp_types import GraspTypeModel
from tasks.phases import check_hand_tracker
from tasks.steps import (
    StepConfig,
    StepFeatures,
    extract_prefixes,
    extract_steps,
    hand_trajectory,
)

#: Glove frames (at most, evenly spaced) the grasp types are learned from.
GRASP_TYPE_SAMPLE_FRAMES = 20_000

Progress = Callable[[Iterable[Any], str, int], Iterable[Any]] | None


def _no_progress(items: Iterable[Any], label: str, total: int) -> Iterable[Any]:
    return items


# -- loading --------------------------------------------------------------------------
def load(
    *paths: str | os.PathLike[str],
    labels: Mapping[str, str] | None = None,
    object_image: str | os.PathLike[str] | None = None,
) -> list[Session]:
    """Load every session under ``paths``: .mcap files, raw folders, .traj, videos.

    Videos are run through the camera path (:func:`tracking.video.track_video`)
    and become sessions with a camera stream; ``object_image`` is the template
    of the object to locate in them.
    """
    return load_sessions(paths, labels,
                         videos=lambda video: track_session(video, object_image=object_image))


def track_session(
    video: str | os.PathLike[str],
    *,
    object_image: str | os.PathLike[str] | None = None,
    labels: Mapping[str, str] | None = None,
    skin: Any = None,
    hand: str = "auto",
    progress: Callable[[int, int], None] | None = None,
) -> Session:
    """Run the camera path on a video and return the session of its camera track
    (``skin`` and ``hand`` as for :func:`track`)."""
    return camera_session(video, track(video, object_image=object_image, skin=skin, hand=hand,
                                       progress=progress), labels)


def track(
    video: str | os.PathLike[str],
    *,
    object_image: str | os.PathLike[str] | None = None,
    skin: Any = None,
    hand: str = "auto",
    progress: Callable[[int, int], None] | None = None,
) -> Any:
    """The camera path on one video (:func:`tracking.video.track_video`).

    Parameters
    ----------
    video : path-like
    object_image : path-like, optional
        The template of the object to locate
        (:meth:`perception.sift.ObjectLocator.from_image_file`); without it
        no object is tracked and there is no grasp frame.
    skin : perception.skin.SkinModel, optional
        Learned from the faces of the first frames when None.
    hand : {"auto", "left", "right"}
        Which hand to track (:class:`tracking.hand_choice.HandChoiceConfig`).
    progress : callable(index, total), optional

    Returns
    -------
    tracking.video.TrackResult

    Raises
    ------
    ImageReadError, TooFewFeatures
        A bad object template.
    VideoError, NoFaceFound
        As :func:`tracking.video.track_video`.
    """
    from tracking.hand_choice import HandChoiceConfig
    from tracking.video import TrackConfig, track_video

    locator = None
    if object_image is not None:
        from perception.sift import ObjectLocator

        locator = ObjectLocator.from_image_file(object_image)
    return track_video(video, skin=skin, locator=locator, progress=progress,
                       config=TrackConfig(hand_choice=HandChoiceConfig(hand=hand)))


def annotate_video(video: str | os.PathLike[str], result: Any,
                   out: str | os.PathLike[str],
                   classification: Classification | None = None) -> str:
    """Write ``video`` with its tracks drawn on it to ``out``: the phases of the
    track (reach until the grasp, then manipulation:
    :func:`tasks.grasp_event.camera_phases`) and, with a ``classification``,
    the posterior of each step from the moment it is known.

    Returns
    -------
    str
        The codec written (:func:`tracking.annotate.write_annotated`).

    Raises
    ------
    VideoError
        As :func:`tracking.annotate.write_annotated`.
    """
    from tasks.grasp_event import camera_phases
    from tracking.annotate import write_annotated

    phases = list(camera_phases(result.camera)[0])
    probabilities = None if classification is None else [
        (step.t_end, dict(step.posterior)) for step in classification.recognition.steps]
    return write_annotated(video, result, out, phases=phases, probabilities=probabilities)


def camera_session(
    video: str | os.PathLike[str], result: Any, labels: Mapping[str, str] | None = None
) -> Session:
    """The session of a camera track (:class:`tracking.video.TrackResult`), named
    after the video, as ``track -o`` writes it and ``train`` reads it."""
    session = Session(
        name=Path(video).stem, labels=dict(labels or {}), camera=result.camera,
        source={"video": Path(video).name, "format": "video",
                "video_fps": f"{result.video_fps:g}"},
    )
    return dated_by_file(session, video)


def camera_model(calibration: Any, image_size: tuple[int, int]) -> CameraModel:
    """The pinhole camera of a ``calibrate`` file for ``/camera/calibration``:
    ``K`` from the fitted projection, ``P = K [I | 0]`` in the camera's own frame."""
    intrinsic, _, _ = calibration.decompose()
    projection = np.hstack([intrinsic, np.zeros((3, 1))])
    return CameraModel(int(image_size[0]), int(image_size[1]), intrinsic, projection)


# -- the model ------------------------------------------------------------------------
@dataclass
class Model:
    """A trained recogniser with what it needs to read new sessions.

    Attributes
    ----------
    recogniser : TaskRecogniser
    step_config : StepConfig
    domain : InputDomain
        What it was trained on: the sessions it can judge (:mod:`prehension.domain`).
    grasp_model : GraspTypeModel or None
        Glove grasp types learned from the training sessions' flexure.
    n_sessions : int
        The sessions learned from.
    left_out : tuple of str
        The training sessions left out because they hold no step (camera tracks
        in which no hand was seen); not saved with the model.
    """

    recogniser: TaskRecogniser
    step_config: StepConfig
    domain: InputDomain
    grasp_model: GraspTypeModel | None = None
    n_sessions: int = 0
    left_out: tuple[str, ...] = ()

    @property
    def target(self) -> str:
        return self.recogniser.target

    @property
    def classes(self) -> tuple[str, ...]:
        return self.recogniser.classes_

    def features(self, session: Session) -> StepFeatures:
        """The steps of ``session`` as this model reads them (what was seen, nothing more)."""
        return extract_steps(session, self.step_config, grasp_model=self.grasp_model)

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "recogniser",
            "target": self.target,
            "classes": list(self.classes),
            "step_config": asdict(self.step_config),
            "input": self.domain.to_dict(),
            "recogniser": self.recogniser.to_dict(),
            "grasp_model": self.grasp_model.to_dict() if self.grasp_model else None,
            "n_sessions": self.n_sessions,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model as a versioned JSON file (atomic)."""
        save_model(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Model:
        """Read a model file, every field checked.

        Raises
        ------
        ModelMismatchError
            A file of another format or version, changed since it was written
            (its digest), or with a field missing, of the wrong type or range,
            or disagreeing with another (the target and classes of the file,
            its recogniser and its tables): one line naming the file and the field.
        """
        fields = Fields(load_model(path), path, error=ModelMismatchError)
        fields.text("kind", ("recogniser",))
        target = fields.text("target", TARGETS)
        classes = fields.names("classes", 2)
        try:
            steps = StepConfig.from_dict(fields.raw("step_config"), str(path))
            grasp = None if fields.is_null("grasp_model") else \
                GraspTypeModel.from_dict(fields.raw("grasp_model"), str(path))
        except TaskError as error:
            raise ModelMismatchError(str(error), path) from None
        recogniser = TaskRecogniser.from_dict(fields.raw("recogniser"), str(path))
        part = fields.sub("recogniser")
        part.same("target", recogniser.target, target, "the file's target")
        part.same("classes", recogniser.classes_, classes, "the file's classes")
        table = recogniser.tables_.get("grasp_type")
        if table is not None:
            if grasp is None:
                fields.fail("grasp_model", "the glove's grasp types (the recogniser has a "
                            "'grasp_type' table)", None)
            part.sub("tables").sub("grasp_type").same(
                "tables", table.tables_.shape[2], len(grasp.type_names_),
                "one column per grasp type:")
        domain = InputDomain.from_dict(fields.raw("input"), str(path))
        return cls(recogniser, steps, domain, grasp, fields.integer("n_sessions", 1))

    def __repr__(self) -> str:
        return (f"Model(target={self.target!r}, classes={list(self.classes)}, "
                f"method={self.recogniser.config.method!r}, steps={self.step_config.steps!r}, "
                f"models={list(self.recogniser.model_names())}, sessions={self.n_sessions})")


def check_target(target: str) -> str:
    if target not in TARGETS:
        raise FusionError(f"--target: expected one of {', '.join(TARGETS)}, got {target!r}")
    return target


def recogniser_config(method: str) -> RecogniserConfig:
    """The recogniser configuration of ``--method``."""
    if method == "paper":
        return paper_config()
    if method == "default":
        return RecogniserConfig()
    raise FusionError(f"--method: expected 'default' or 'paper', got {method!r}")


def step_config(method: str, **overrides: Any) -> StepConfig:
    """Step layout of ``--method``: the papers' 8 arc-length slices, per-axis rescale."""
    base = StepConfig(steps="slices", n_steps=8, rescale="per-axis") if method == "paper" \
        else StepConfig()
    return replace(base, **overrides) if overrides else base


def _labelled(sessions: Sequence[Session], target: str) -> list[Session]:
    missing = [s.name for s in sessions if target not in s.labels]
    if missing:
        raise DatasetError(
            f"{missing[0]}: label {target!r} is missing (give it with --label {target}=VALUE)"
        )
    return list(sessions)


def train(
    sessions: Sequence[Session],
    target: str = "task",
    *,
    method: str = "default",
    steps: StepConfig | None = None,
    recogniser: RecogniserConfig | None = None,
    progress: Progress = None,
) -> Model:
    """Learn a model for ``target`` from labelled sessions.

    A camera track in which no hand was seen holds no evidence: it is left
    out of the learning (:attr:`Model.left_out`).

    Raises
    ------
    DatasetError
        A session lacks the target label.
    FusionError
        Unknown target or method, fewer than two classes.
    TaskError
        A session cannot be cut into steps (no hand trajectory, too short).
    """
    check_target(target)
    sessions = _labelled(sessions, target)
    one_modality(sessions)  # refused before any work
    config = steps or step_config(method)
    show = progress or _no_progress
    grasp_model = None
    gloves = [s.glove.raw for s in sessions if s.glove is not None]
    if gloves and len(gloves) == len(sessions):
        frames = np.concatenate(gloves)
        # k-means on an evenly spaced sample: its cost stays bounded for large datasets
        step = max(1, len(frames) // GRASP_TYPE_SAMPLE_FRAMES)
        grasp_model = GraspTypeModel().fit(frames[::step])
    features, prefixes, learned, left_out = [], [], [], []
    for s in show(sessions, "features", len(sessions)):
        steps_of = extract_steps(s, config, grasp_model=grasp_model)
        if not steps_of.n_steps:
            left_out.append(s.name)  # a camera track with no hand seen: no evidence
            continue
        learned.append(s)
        features.append(steps_of)
        # sessions whose steps in progress are phases also learn from their prefixes
        prefixes.append(extract_prefixes(s, config, grasp_model=grasp_model))
    sessions = learned
    labels = [s.labels[target] for s in sessions]
    subjects = [s.labels.get("subject") for s in sessions]
    groups = [str(v) for v in subjects] if all(v is not None for v in subjects) else None
    learner = TaskRecogniser(target, recogniser or recogniser_config(method)).fit(
        features, labels, groups, prefixes if any(prefixes) else None)
    return Model(learner, config, InputDomain.of(sessions), grasp_model, len(sessions),
                 tuple(left_out))


def general_trajectories(
    sessions: Sequence[Session], target: str, n_points: int = 50
) -> dict[str, GeneralTrajectory]:
    """The general hand trajectory of each class of ``target`` (003 §4.2-4.4),
    by class in sorted order (:func:`tasks.generalize.generalize_sessions`).

    Raises
    ------
    DatasetError
        When a session has no ``target`` label (the message names it).
    MissingStream
        When a session has no hand trajectory.
    TaskError
        As :func:`tasks.generalize.generalize_sessions`.
    """
    groups: dict[str, list[Session]] = {}
    for session in sessions:
        value = session.label(target)
        if value is None:
            raise DatasetError(f"{session.name}: no {target!r} label; expected labelled "
                               f"sessions (add one with prehension import --label {target}=...)")
        check_hand_tracker(session, "a general trajectory")
        groups.setdefault(value, []).append(session)
    config = GeneralizeConfig(n_points=n_points)
    return {value: generalize_sessions(group, config) for value, group in sorted(groups.items())}


# -- classification -------------------------------------------------------------------
@dataclass(frozen=True)
class Classification:
    """A classified input: the recognition, where it came from, and whether the
    model could judge it (``outside``: why it lies beyond the training data)."""

    input: str
    recognition: Recognition
    outside: tuple[str, ...] = ()

    @property
    def in_distribution(self) -> bool:
        """Whether the input is within what the model was trained on."""
        return not self.outside

    @property
    def label(self) -> str:
        return self.recognition.label

    @property
    def nothing_seen(self) -> bool:
        """No step at all: a camera track in which the hand was never seen
        (:class:`tasks.errors.NoHandSeen`), classified as the prior, undecided."""
        return not self.recognition.steps

    @property
    def decided_at_step(self) -> int | None:
        return self.recognition.decided_at_step

    def to_dict(self) -> dict[str, Any]:
        return {"input": self.input, **self.recognition.to_dict(),
                "in_distribution": self.in_distribution,
                **({"outside": list(self.outside)} if self.outside else {})}

    def __repr__(self) -> str:
        r = self.recognition
        return (f"Classification({self.input!r}: {r.target}={r.label} p={r.confidence:.3f}, "
                f"decided={r.decided}, decided_at_step={r.decided_at_step}, steps={len(r.steps)})")


def classify(
    model: Model, session: Session, *, name: str | None = None, until: float | None = None
) -> Classification:
    """Classify one session step by step with ``model``.

    ``until`` (seconds from the session's first sample) classifies what had
    been seen at that moment (:meth:`datasets.session.Session.until`).

    Raises
    ------
    ModelMismatchError
        The session is labelled with a value of the model's target that the
        model does not know (it was trained for other classes), or is of
        another modality or lacks a stream the model needs
        (:meth:`prehension.domain.InputDomain.check`).
    TaskError, FusionError
        The session has no hand trajectory, is too short, or lacks every feature.
    """
    value = session.labels.get(model.target)
    if value is not None and value not in model.classes:
        raise ModelMismatchError(
            f"{name or session.name}: {model.target}={value!r} is not a class of the model "
            f"(trained for {model.target}: {', '.join(model.classes)})"
        )
    if name is not None:
        # the errors of tasks name session.name: make it the input the caller knows
        session = replace(session, name=name)
    session = seen_until(session, until)
    outside = model.domain.check(session, session.name)
    with _naming(session.name):
        recognition = model.recogniser.classify(model.features(session))
    return Classification(session.name, recognition, outside)


@contextlib.contextmanager
def _naming(name: str) -> Iterator[None]:
    """Prefix ``name`` to a step or fusion error that names no input
    (``points: expected finite values``, ``every class has zero likelihood``)."""
    try:
        yield
    except (TaskError, FusionError) as error:
        if str(error).startswith(f"{name}:"):
            raise
        kind = TaskError if isinstance(error, TaskError) else FusionError
        raise kind(f"{name}: {error}") from None


def seen_until(session: Session, seconds: float | None) -> Session:
    """``session`` as seen ``seconds`` after its first hand sample (all of it for None)."""
    if seconds is None:
        return session
    return session.until(session_start(session) + seconds)


def session_start(session: Session) -> float:
    """Time of the session's first hand sample, s (what ``--until`` counts from); of
    a camera track, its first frame (where the hand was seen or not)."""
    if session.tracker is None and session.camera is not None and len(session.camera.t):
        return float(session.camera.t[0])
    return float(hand_trajectory(session)[0][0])


__all__ = [
    "TARGETS", "Classification", "Model", "ModelMismatchError", "StepConfig", "camera_session",
    "annotate_video", "check_target", "classify", "general_trajectories", "load",
    "recogniser_config", "seen_until", "session_start", "step_config", "track", "track_session",
    "train",
]
