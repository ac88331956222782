"""Steps of online classification and the features observed in each.

A trial is classified step by step (000 §V.B, 003 §4.5). This module turns a
:class:`~datasets.session.Session` into the sequence of steps and, for every
step, the evidence the classifiers of :mod:`fusion` consume:

* discrete **feature counts** per family (learning-table input, 000 eq. 16):
  ``curvature`` (3D, 9 classes about the object, 000 eq. 2-15; 2D
  down/line/up for camera tracks, 001 eq. 2-5), ``orientation`` (top/side,
  000 §IV.C), ``object_curvature`` (003 eq. 5), ``grasp_type`` (glove, 003
  §4.3), ``events`` (contact changes in the step) and ``duration`` (phase
  length bins, phases only);
  (3D curvature and object curvature in the ``slices`` and ``phases``
  layouts only: their "still" test uses the median step of the trajectory,
  whole or up to the phase's end);
* continuous **descriptors**: the state of the motion at each step's end
  (:data:`DESCRIPTOR_NAMES`: elapsed time, hand position and velocity, the
  stops so far, distance travelled, palm verticality, grip aperture, object
  displacement), read by the kernel models of :mod:`fusion`.

Step layouts (:class:`StepConfig` ``steps``):

``"period"``
    Fixed periods of ``period_s`` seconds from the first sample, and the
    default (``auto``). It needs no length: a step is complete once a sample
    at or after its end has arrived, and the samples after the last complete
    step form one *partial* step, the step in progress, so a session cut at
    any moment has evidence. Everything read in this layout is causal: the
    positions and velocities are trailing means
    (:func:`tasks.kinematic_phases.online_stops`), the events are the hand's
    stops found online with hysteresis, and the descriptors are the *state*
    of the motion at the step's end (:data:`DESCRIPTOR_NAMES`). The features
    of a step ending by time t are therefore the same whether the session is
    seen up to t or whole (``tests/tasks/test_steps.py`` checks it on
    simulated and real sessions at random cuts).
``"phases"``
    The action phases of :func:`tasks.phases.segment_phases` in the canonical
    order :data:`CANONICAL_PHASES`; a phase that does not occur is an empty
    step whose evidence arrives when a later phase has ended. Online: the
    phase found last is the one in progress, a *partial* step that is
    ``open_ended`` (its length is not known, so its counts are left empty and
    only the state of the motion at the last sample speaks for it); a phase
    that began less than ``confirm_s`` before the last sample is not yet
    trusted (the smoothing's edge), and before any contact the reach alone is
    in progress. The features inside a complete phase are read when it has
    ended, from the samples up to its end (the curvature in metres, its still
    test against the median step seen by then), so they stay the same whatever
    is seen after (``tests/tasks/test_steps.py`` checks it at random cuts).
``"slices"``
    ``n_steps`` slices of equal arc length of the whole trajectory (000 §IV.A,
    the paper default 8): the papers' assumption that the trajectory's extent
    is known a priori; used by ``--method paper``.
``"auto"``
    ``phases`` when the session has tactile force or an object sensor
    (multimodal sessions), otherwise ``period``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from datasets.fields import Fields
from datasets.session import Phase, Session
from tasks import _step_parts as _parts
from tasks._checks import check_hand_tracker
from tasks._step_parts import (
    CANONICAL_PHASES,
    DESCRIPTOR_NAMES,
    N_DESCRIPTORS,
    SEQUENCE_COLUMNS,
)
from tasks.curvature import (
    CURVATURE_2D,
    CURVATURE_3D,
    curvature_2d,
    curvature_3d,
    object_curvature,
)
from tasks.errors import NoContact, NoHandSeen, TaskError, TrajectoryTooShort
from tasks.fingers import grip_aperture
from tasks.grasp_types import GraspTypeModel
from tasks.kinematic_phases import OnlineStopConfig, online_stops
from tasks.orientation import (
    ORIENTATIONS,
    hand_plane_normal,
    orientation_classes,
    sensor_orientation_classes,
)
from tasks.phases import segment_phases
from tasks.preprocess import RESCALE_MODES, mean_filter, rescale_transform

__all__ = [
    "CANONICAL_PHASES", "DESCRIPTOR_NAMES", "DURATION_EDGES_S", "MIN_SAMPLES", "N_DESCRIPTORS",
    "PREFIX_EVERY_S", "SEQUENCE_COLUMNS", "STEP_LAYOUTS", "StepConfig", "StepFeatures",
    "extract_prefixes", "extract_steps", "hand_seen", "hand_trajectory", "resolve_layout",
]

#: The hand's position and its start among the descriptors (:attr:`StepFeatures.displacement`).
_POSITION = [DESCRIPTOR_NAMES.index(n) for n in ("x", "y", "z")]
_START = [DESCRIPTOR_NAMES.index(n) for n in ("start_x", "start_y", "start_z")]

#: Step layouts, see the module docstring.
STEP_LAYOUTS = ("auto", "period", "phases", "slices")

#: Fewest hand samples a trial needs to be classified: a velocity needs two and
#: a change of it three; with fewer there is no evidence at all.
MIN_SAMPLES = 3

#: Upper edges of the phase-duration bins, seconds; bin 0 means "absent". Chosen
#: to split the simulator's phase lengths (:mod:`datasets._trial`) into bins of
#: similar occupancy; the ``phases`` layout only. Measured on 48 simulated sessions
#: (6 subjects x 2 trials, seed 7): 312 detected phases of 0.14-2.2 s fall 1 / 104 /
#: 61 / 67 / 79 into the bins below 0.15 s, to 0.35, 0.7, 1.2 and above.
DURATION_EDGES_S = (0.15, 0.35, 0.7, 1.2)


@dataclass(frozen=True)
class StepConfig:
    """How a trial is cut into steps and which features are read.

    Attributes
    ----------
    steps : str, default "auto"
        Step layout (:data:`STEP_LAYOUTS`).
    n_steps : int, default 8
        Slices of the ``slices`` layout (000 §IV.A: 8).
    period_s : float, default 0.1
        Step length of the ``period`` layout for tracker sessions, s. Measured
        on the real data's cut files (``benchmarks/RESULTS.md``, "Online
        steps"): 0.05 s gave the same accuracy.
    camera_period_s : float, default 7 / 30
        Step length of the ``period`` layout for camera tracks (002: 7 frames
        at 30 fps).
    rescale : str, default "uniform"
        Rescaling before curvature in the ``slices`` layout (``per-axis`` is
        000 eq. 1, ``--method paper``; ``uniform`` keeps the shape). It needs
        the whole trajectory's extent; the ``period`` and ``phases`` layouts
        work in metres.
    filter_half_width : int, default 4
        Centred mean filter of 9 points (000 §IV.A), ``slices`` and ``phases``.
    curvature_tolerance : float, default 0.3
        "~0" tolerance of the 3D curvature (see :func:`tasks.curvature.curvature_3d`).
    wrist_palm_axis : tuple of float, default (0, 0, 1)
        Axis of a lone wrist sensor that stands for the palm normal.
    stops : OnlineStopConfig
        The causal stop detector of the ``period`` layout.
    confirm_s : float, default 0.1
        ``phases`` layout: a phase boundary found less than this before the
        last sample seen is not yet trusted, and the phase before it is still
        the one in progress (the centred 0.05 s smoothing of the phase rules
        is cut short at the data's edge; within the 0.15 s detection lag the
        online contract allows).
    """

    steps: str = "auto"
    n_steps: int = 8
    period_s: float = 0.1
    camera_period_s: float = 7.0 / 30.0
    rescale: str = "uniform"
    filter_half_width: int = 4
    curvature_tolerance: float = 0.3
    wrist_palm_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    stops: OnlineStopConfig = OnlineStopConfig()
    confirm_s: float = 0.1

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "step_config"
                  ) -> StepConfig:
        """The configuration stored by ``dataclasses.asdict``, every field present
        and checked (``source`` and ``where``, its dotted place, name it in messages).

        Raises
        ------
        TaskError
            A field missing, of the wrong type or out of range.
        """
        fields = Fields(data, source, where, TaskError)
        axis = fields.array("wrist_palm_axis", (3,))
        if not np.linalg.norm(axis) > 0:
            fields.fail("wrist_palm_axis", "a non-zero axis", axis.tolist())
        stops = fields.sub("stops")
        stop_speed = stops.number("stop_speed_m_s", 0, low_open=True)
        return cls(
            steps=fields.text("steps", STEP_LAYOUTS),
            n_steps=fields.integer("n_steps", 1),
            period_s=fields.number("period_s", 0, low_open=True),
            camera_period_s=fields.number("camera_period_s", 0, low_open=True),
            rescale=fields.text("rescale", RESCALE_MODES),
            filter_half_width=fields.integer("filter_half_width", 0),
            curvature_tolerance=fields.number("curvature_tolerance", 0),
            wrist_palm_axis=(float(axis[0]), float(axis[1]), float(axis[2])),
            stops=OnlineStopConfig(smoothing_s=stops.number("smoothing_s", 0),
                                   stop_speed_m_s=stop_speed,
                                   go_speed_m_s=stops.number("go_speed_m_s", stop_speed)),
            confirm_s=fields.number("confirm_s", 0),
        )


@dataclass(frozen=True, eq=False)
class StepFeatures:
    """The evidence of one trial, step by step.

    Attributes
    ----------
    layout : str
        The step layout used (never ``auto``).
    names : tuple of str
        Phase name of each step (``step1``... for periods, ``slice1``... for slices).
    t_end : ndarray, shape (k,)
        End time of each step, seconds from the session start (for an absent
        phase, the time its absence became known; for the partial step, the
        last sample seen).
    counts : dict of str to ndarray, shape (k, n_f)
        Feature counts per family present in the session.
    descriptors : ndarray, shape (k, N_DESCRIPTORS)
        The state of the motion at each step's end (:data:`DESCRIPTOR_NAMES`).
    events : tuple of (str, float, ndarray)
        The events found (name, t, position).
    complete : ndarray, shape (k,), bool
        False for the step still in progress (only the last step can be partial).
    open_ended : bool
        The partial step is a phase in progress, of unknown length: its counts
        are empty and the recogniser reads only the state of the motion for it
        (``phases`` layout). A partial period has a known length and is read
        like the others.
    """

    layout: str
    names: tuple[str, ...]
    t_end: np.ndarray
    counts: dict[str, np.ndarray]
    descriptors: np.ndarray
    events: tuple[tuple[str, float, np.ndarray], ...] = field(default=())
    complete: np.ndarray | None = None
    open_ended: bool = False

    @classmethod
    def nothing_seen(cls, layout: str) -> StepFeatures:
        """No step at all: a camera track in which the hand was never seen
        (:class:`~tasks.errors.NoHandSeen`), a valid recording that holds no
        evidence; the recogniser gives it the prior, undecided."""
        return cls(layout, (), np.zeros(0), {}, np.zeros((0, N_DESCRIPTORS)), (),
                   np.zeros(0, dtype=bool))

    @property
    def n_steps(self) -> int:
        return len(self.names)

    @property
    def is_complete(self) -> np.ndarray:
        """Whether each step was complete, shape (k,), bool."""
        if self.complete is None:
            return np.ones(len(self.names), dtype=bool)
        return self.complete

    @property
    def displacement(self) -> np.ndarray:
        """Where the hand is at each step's end relative to where it started, and
        how far that is: shape (k, 4), the metres (pixels) of :data:`DESCRIPTOR_NAMES`."""
        here = self.descriptors[:, _POSITION]
        moved = here - self.descriptors[:, _START]
        return np.column_stack([moved, np.linalg.norm(moved, axis=1)])

    @property
    def sequence(self) -> np.ndarray:
        """The descriptors the sequence kernel compares step by step (:data:`SEQUENCE_COLUMNS`)."""
        return self.descriptors[:, list(SEQUENCE_COLUMNS)]

    def prefix(self, n: int) -> StepFeatures:
        """The first ``n`` steps (what an online classifier has seen)."""
        return StepFeatures(
            self.layout,
            self.names[:n],
            self.t_end[:n],
            {k: v[:n] for k, v in self.counts.items()},
            self.descriptors[:n],
            tuple(e for e in self.events if n > 0 and e[1] <= self.t_end[n - 1]),
            self.is_complete[:n],
            self.open_ended and n == self.n_steps,
        )


def hand_trajectory(session: Session) -> tuple[np.ndarray, np.ndarray]:
    """The hand's trajectory: ``(t (n,), points (n, d))``.

    Tracker sessions give 3D positions (wrist, or the mean of the
    fingertips); camera sessions the tracked centre in pixels with the image
    y axis flipped so that "up" is up (lost frames are interpolated).

    Raises
    ------
    NoHandSeen
        A camera track with fewer than 2 hand positions (no trajectory to
        interpolate; :func:`extract_steps` reads it as no step).
    TaskError
        When the session has neither a tracker nor a camera stream.
    """
    if session.tracker is not None:
        tracker = check_hand_tracker(session, "to classify")
        return tracker.t, tracker.hand_position()
    if session.camera is not None:
        cam = session.camera
        center = cam.center.astype(float).copy()
        ok = np.isfinite(center).all(axis=1)
        if ok.sum() < 2:
            raise NoHandSeen(session.name, len(center), int(ok.sum()))
        idx = np.arange(len(center))
        for k in range(2):
            center[:, k] = np.interp(idx, idx[ok], center[ok, k])
        return cam.t, np.column_stack([center[:, 0], _parts.image_height(cam) - center[:, 1]])
    raise TaskError(
        f"{session.name}: no tracker or camera stream; a hand trajectory is needed to classify"
    )


def hand_seen(session: Session) -> bool:
    """Whether :func:`hand_trajectory` has a trajectory to give: False for a
    camera track with fewer than 2 hand positions (:class:`~tasks.errors.NoHandSeen`)."""
    try:
        hand_trajectory(session)
    except NoHandSeen:
        return False
    return True


def resolve_layout(session: Session, config: StepConfig) -> str:
    """The layout ``auto`` stands for in this session: ``phases`` with tactile force
    or an object sensor, else ``period``."""
    if config.steps not in STEP_LAYOUTS:
        raise TaskError(f"steps: expected one of {', '.join(STEP_LAYOUTS)}, got {config.steps!r}")
    if config.steps != "auto":
        return config.steps
    tracker = session.tracker
    if tracker is not None and (session.tactile is not None or tracker.has("object")):
        return "phases"
    return "period"


def extract_steps(
    session: Session,
    config: StepConfig = StepConfig(),
    *,
    grasp_model: GraspTypeModel | None = None,
) -> StepFeatures:
    """Cut a session into steps and read every feature family in each.

    Parameters
    ----------
    session : Session
        Needs a tracker or a camera stream.
    config : StepConfig
    grasp_model : GraspTypeModel, optional
        Fitted glove grasp types; without it the ``grasp_type`` family is left out.

    Returns
    -------
    StepFeatures
        In the ``period`` and ``phases`` layouts the complete steps and the step
        in progress; in the ``slices`` layout the complete steps only. No step
        at all (:meth:`StepFeatures.nothing_seen`) for a camera track of at
        least :data:`MIN_SAMPLES` frames in which the hand was seen on fewer
        than 2: the video is as valid as a tracker log cut before the hand
        moved, and a user filming expects "undecided", so the rule of
        :data:`MIN_SAMPLES` counts the frames, not the hand positions.

    Raises
    ------
    TaskError
        No hand trajectory; :class:`~tasks.errors.TrajectoryTooShort` with fewer
        than :data:`MIN_SAMPLES` samples (frames), or (``slices``) too few to
        filter and slice.
    """
    try:
        t, raw = hand_trajectory(session)
    except NoHandSeen as unseen:
        if unseen.frames < MIN_SAMPLES:
            raise TrajectoryTooShort(f"{session.name}: camera track", MIN_SAMPLES,
                                     unseen.frames, "any evidence") from None
        return StepFeatures.nothing_seen(resolve_layout(session, config))
    if len(t) < MIN_SAMPLES:
        raise TrajectoryTooShort(f"{session.name}: hand trajectory", MIN_SAMPLES, len(t),
                                 "any evidence")
    layout = resolve_layout(session, config)
    if layout == "period":
        return _online_steps(session, config, grasp_model, t, raw)
    return _offline_steps(session, config, grasp_model, t, raw, layout)


#: Training prefixes of the ``phases`` layout: a session seen up to every
#: 0.25 s from its first sample (absolute times, so the fraction of the trial is
#: never given; 12-20 prefixes of a simulated 3-5 s trial).
PREFIX_EVERY_S = 0.25

#: A cut at time t keeps the samples at or before ``t + _CUT_EPS``
#: (:meth:`datasets.session.Session.until`).
_CUT_EPS = 1e-12


def extract_prefixes(
    session: Session,
    config: StepConfig = StepConfig(),
    *,
    grasp_model: GraspTypeModel | None = None,
    every_s: float = PREFIX_EVERY_S,
) -> list[StepFeatures]:
    """The steps of ``session`` as seen ``every_s``, ``2 every_s``, ... seconds after
    its first sample (before its end), for training on partial trials.

    Only the ``phases`` layout has steps in progress whose evidence must be
    learned from partial trials (a period in progress is read like a complete
    one); the other layouts give an empty list, as do prefixes too short to cut
    into steps.

    Each prefix is what :func:`extract_steps` gives for ``session.until(cut)``.
    With force or an object sensor, the per-sample evidence is read once for the
    whole session (:class:`_Reading`), a phase's curvature once the phase has
    ended; for each cut, the phase rules run on what was seen (they decide a
    boundary by evidence that may come after it) and the filtered positions,
    whose edge moves with the cut, and the motion state are read again. The
    wrist-only and camera phase rules name phases from the whole recording seen
    (a lone event is a ``contact`` until a second one is seen), so their
    prefixes are cut and read one by one.
    """
    if resolve_layout(session, config) != "phases":
        return []
    try:
        t, raw = hand_trajectory(session)
    except NoHandSeen:
        return []  # no hand seen: nothing to learn from any prefix
    cuts = [float(c) for c in np.arange(t[0] + every_s, t[-1], every_s)]
    tracker = session.tracker
    has_force = session.tactile is not None and session.tactile.samples > 0
    if tracker is None or not (has_force or tracker.has("object")):
        out = []
        for cut in cuts:
            try:
                out.append(extract_steps(session.until(cut), config, grasp_model=grasp_model))
            except TrajectoryTooShort:
                continue
        return out
    reading = _Reading(session, config, grasp_model, t, raw, "phases")
    # the phase rules read the tracker and the total force only
    tactile = session.tactile
    seen = replace(session, glove=None, tactile=None if tactile is None else replace(
        tactile, pressure_kpa=tactile.pressure_kpa[:, :0]))
    steps = []
    for cut in cuts:
        n = int(np.searchsorted(t, cut + _CUT_EPS, side="right"))
        if n >= MIN_SAMPLES:
            phases, events = _phases_and_events(seen.until(cut), "phases", t[:n],
                                                reading.points[:n])
            steps.append(reading.phase_steps(n, phases, events))
    return steps


def _per_sample_families(
    session: Session, config: StepConfig, t: np.ndarray
) -> tuple[dict[str, tuple[np.ndarray, int]], np.ndarray, np.ndarray]:
    """Per-sample classes of the families every layout reads (orientation), and
    the palm verticality and grip aperture per sample (zeros when unknown)."""
    labels: dict[str, tuple[np.ndarray, int]] = {}
    normal_z = np.zeros(len(t))
    aperture = np.zeros(len(t))
    tracker = session.tracker
    if tracker is not None:
        if all(tracker.has(r) for r in ("index", "middle", "ring")):
            normals = hand_plane_normal(
                tracker.position("index"), tracker.position("middle"), tracker.position("ring")
            )
            orient = orientation_classes(normals)
            normal_z = np.abs(normals[:, 2])
        else:
            role = tracker.hand_role()
            orient = sensor_orientation_classes(tracker.orientation(role), config.wrist_palm_axis)
        labels["orientation"] = (orient, len(ORIENTATIONS))
        if tracker.has("thumb") and tracker.has("index"):
            aperture = grip_aperture(tracker.position("thumb"), tracker.position("index"))
    return labels, normal_z, aperture


def _grasp_counts(
    types: np.ndarray, glove_t: np.ndarray, n_types: int, t: np.ndarray, b: np.ndarray,
    paired: bool,
) -> np.ndarray:
    """Glove grasp types (one per glove frame at ``glove_t``) counted per step ``b``
    of the hand samples at ``t``."""
    gb = np.searchsorted(glove_t, t[np.minimum(b, len(t) - 1)], side="left")
    if not paired and len(b):
        # the last boundary is the end of what was seen: every glove frame up to it
        gb[-1] = len(types) if b[-1] >= len(t) else gb[-1]
    return _parts.per_step(types, n_types, gb, paired)


def _event_counts(events: list, t_end: np.ndarray, k: int) -> np.ndarray:
    """[no event, events] per step: an event counts in the step it falls in."""
    out = np.zeros((k, 2), dtype=np.int64)
    for _, te, _ in events:
        i = int(np.searchsorted(t_end, te, side="left"))
        if i < k:
            out[i, 1] += 1
    out[:, 0] = (out[:, 1] == 0).astype(np.int64)
    return out


def _online_steps(
    session: Session, config: StepConfig, grasp_model: GraspTypeModel | None,
    t: np.ndarray, raw: np.ndarray,
) -> StepFeatures:
    """The ``period`` layout: causal features of fixed periods and the step in progress."""
    period = config.period_s if session.tracker is not None else config.camera_period_s
    if period <= 0:
        raise TaskError(f"period_s: expected a step length > 0 s, got {period}")
    kin = online_stops(t, raw, config.stops)
    names, b, t_end, complete = _parts.period_boundaries(t, period)
    labels, normal_z, aperture = _per_sample_families(session, config, t)
    counts = {f: _parts.per_step(v, n, b, False) for f, (v, n) in labels.items()}
    if raw.shape[1] == 2:
        # slopes (001 eq. 2-5) do not change under uniform scaling: no extent needed
        counts["curvature_2d"] = _parts.per_step(curvature_2d(kin.smoothed), len(CURVATURE_2D),
                                                 b, False)
    if grasp_model is not None and session.glove is not None:
        counts["grasp_type"] = _grasp_counts(grasp_model.predict(session.glove.raw),
                                             session.glove.t, len(grasp_model.prototypes_), t,
                                             b, False)
    if session.tracker is not None:
        events = [("stop", float(t[i]), kin.smoothed[i]) for i in kin.stops]
        stops = kin.stops
    else:
        events = _parts.camera_events(session, t, kin.smoothed)
        stops = np.searchsorted(t, [e[1] for e in events]).astype(np.int64)
    counts["events"] = _event_counts(events, t_end, len(names))
    approach = _parts.camera_approach_counts(session, t, t_end)
    if approach is not None:
        counts["approach"] = approach
    state = _parts.motion_state(session, t, kin.smoothed, kin.velocity, stops, normal_z,
                                aperture)
    ends = np.maximum(b[1:] - 1, 0)
    return StepFeatures("period", tuple(names), t_end, counts, state[ends], tuple(events),
                        complete)


def _offline_steps(
    session: Session, config: StepConfig, grasp_model: GraspTypeModel | None,
    t: np.ndarray, raw: np.ndarray, layout: str,
) -> StepFeatures:
    """The ``slices`` layout (boundaries from the whole recording's extent) and the
    ``phases`` layout (the phases found so far, the last one in progress)."""
    reading = _Reading(session, config, grasp_model, t, raw, layout)
    phases, events = _phases_and_events(session, layout, t, reading.points)
    if layout == "phases":
        return reading.phase_steps(len(t), phases, events)
    names, b, t_end = _parts.boundaries(layout, t, reading.points, phases, config.n_steps)
    t_end = np.asarray(t_end, dtype=float)
    counts = reading.counts(len(t), b, False, events, t_end)
    return StepFeatures(layout, tuple(names), t_end, counts,
                        reading.descriptors(len(t), b, False, events), tuple(events))


def _phases_and_events(
    session: Session, layout: str, t: np.ndarray, points: np.ndarray
) -> tuple[list, list]:
    """The phases and events :func:`tasks.phases.segment_phases` finds in ``session``
    (seen before any contact: the reach in progress); a camera track's grasp."""
    if session.tracker is not None:
        try:
            seg = segment_phases(session)
        except NoContact:
            # seen before the first contact: the reach is in progress
            return [Phase("reach", float(t[0]), float(t[-1]))], []
        except TaskError:
            # only the phase layout needs the phases; slices just have no events
            if layout == "phases":
                raise
            return [], []
        return list(seg.phases), [(e.name, e.t, np.asarray(e.position, dtype=float))
                                  for e in seg.events if e.position is not None]
    if session.camera is not None:
        return [], _parts.camera_events(session, t, points)
    return [], []


class _Reading:
    """What the offline layouts read from every sample of a recording, read once;
    :meth:`phase_steps` then gives the steps of the recording seen up to any of its
    samples (:func:`extract_prefixes`).

    Per-sample evidence that depends on the past only (orientation, glove grasp
    types, the object's curvature, palm verticality, grip aperture) is the same
    for a prefix as for the whole; what the smoothing's edge or the extent seen so
    far changes (positions, velocities, the hand's curvature) is read again for
    each prefix.
    """

    def __init__(self, session: Session, config: StepConfig,
                 grasp_model: GraspTypeModel | None, t: np.ndarray, raw: np.ndarray,
                 layout: str) -> None:
        if layout == "slices" and len(t) < 2 * config.filter_half_width + 3:
            # (the phases layout reads a shorter trial as the reach in progress)
            raise TrajectoryTooShort(
                f"{session.name}: hand trajectory", 2 * config.filter_half_width + 3, len(t),
                f"filtering and slicing (the slices layout; the phases and period layouts "
                f"need {MIN_SAMPLES})",
            )
        self.session, self.config, self.t, self.raw = session, config, t, raw
        self.points = mean_filter(raw, config.filter_half_width)
        self.labels, self.normal_z, self.aperture = _per_sample_families(session, config, t)
        tracker = session.tracker
        self.object_labels = (object_curvature(tracker.position("object"))
                              if tracker is not None and tracker.has("object") else None)
        self.grasp_types = (grasp_model.predict(session.glove.raw)
                            if grasp_model is not None and session.glove is not None else None)
        self.n_grasp_types = 0 if grasp_model is None else len(grasp_model.prototypes_)
        self._curvature: dict[tuple[int, int, bytes], np.ndarray] = {}

    def _points(self, n: int) -> np.ndarray:
        """The filtered positions of the first ``n`` samples (the filter's edge is at n)."""
        if n == len(self.t):
            return self.points
        return mean_filter(self.raw[:n], self.config.filter_half_width)

    def counts(self, n: int, b: np.ndarray, paired: bool, events: list, t_end: np.ndarray
               ) -> dict[str, np.ndarray]:
        """The feature counts of the steps ``b`` (ending at ``t_end``) of the first
        ``n`` samples."""
        t, points, config = self.t[:n], self._points(n), self.config
        counts = {f: _parts.per_step(v[:n], k, b, paired) for f, (v, k) in self.labels.items()}
        center = _parts.curvature_center(self.session, points, events)
        if paired and points.shape[1] == 3:
            counts["curvature"] = self._phase_curvature(points, b, center)
        elif paired:
            # slopes of the positions' own units: each label reads three neighbouring samples
            counts["curvature_2d"] = _parts.per_step(curvature_2d(points), len(CURVATURE_2D), b,
                                                     paired)
        else:
            offset, scale = rescale_transform(points, config.rescale)
            scaled = (points - offset) * scale
            if points.shape[1] == 3:
                curv = curvature_3d(scaled, (center - offset) * scale, config.curvature_tolerance)
                counts["curvature"] = _parts.per_step(curv, len(CURVATURE_3D), b, paired)
            else:
                counts["curvature_2d"] = _parts.per_step(curvature_2d(scaled), len(CURVATURE_2D),
                                                         b, paired)
        if self.object_labels is not None:
            counts["object_curvature"] = _parts.per_step(self.object_labels[: n - 1],
                                                         len(CURVATURE_3D), b, paired)
        if self.grasp_types is not None:
            glove = self.session.glove
            assert glove is not None
            # (the whole glove: only the step in progress would differ, and it is not counted)
            counts["grasp_type"] = _grasp_counts(self.grasp_types, glove.t, self.n_grasp_types,
                                                 t, b, paired)
        counts["events"] = _event_counts(events, t_end, len(t_end))
        approach = _parts.camera_approach_counts(self.session, t, t_end)
        if approach is not None:
            counts["approach"] = approach
        return counts

    def _phase_curvature(self, points: np.ndarray, b: np.ndarray, center: np.ndarray
                         ) -> np.ndarray:
        """3D curvature counts of every complete phase ``b`` (pairs), read when the
        phase ended: in the recording's units (a uniform rescale would not change
        the labels, and a per-axis one needs the whole trial's extent), the still
        test against the median step up to the phase's end. A phase's counts are
        therefore the same for every prefix it is complete in (kept, by the phase's
        samples and the centre, for the next prefix); the phase in progress has none."""
        out = np.zeros((len(b) // 2, len(CURVATURE_3D)), dtype=np.int64)
        for k, (lo, hi) in enumerate(b.reshape(-1, 2)[:-1]):
            if hi <= lo:
                continue
            key = (int(lo), int(hi), center.tobytes())
            counts = self._curvature.get(key)
            if counts is None:
                lengths = np.linalg.norm(np.diff(points[: hi + 1], axis=0), axis=1)
                labels = curvature_3d(points[lo : hi + 1], center, self.config.curvature_tolerance,
                                      reference_step=float(np.median(lengths)))
                counts = np.bincount(labels, minlength=len(CURVATURE_3D))
                if hi + self.config.filter_half_width < len(points):
                    self._curvature[key] = counts  # past the filter's edge: final
            out[k] = counts
        return out

    def descriptors(self, n: int, b: np.ndarray, paired: bool, events: list) -> np.ndarray:
        """The state of the motion at the end of each step ``b`` of the first ``n`` samples."""
        t, points = self.t[:n], self._points(n)
        stops = np.searchsorted(t, [e[1] for e in events]).astype(np.int64)
        velocity = np.gradient(points, t, axis=0)
        state = _parts.motion_state(self.session, t, points, velocity, stops,
                                    self.normal_z[:n], self.aperture[:n])
        ends = np.clip(_parts.step_ranges(b, paired)[:, 1] - 1, 0, n - 1)
        return state[ends]

    def phase_steps(self, n: int, phases: list, events: list) -> StepFeatures:
        """The ``phases`` layout of the first ``n`` samples, given the phases and
        events found in them."""
        t, config = self.t[:n], self.config
        phases, events = _confirmed(phases, events, float(t[-1]), config.confirm_s)
        names, b, t_end = _parts.boundaries("phases", t, self._points(n), phases[:-1],
                                            config.n_steps, in_progress=phases[-1])
        # the phase in progress: from its start to the last sample
        names.append(phases[-1].name)
        b = np.append(b, [np.searchsorted(t, phases[-1].start, side="left"), n])
        t_end = np.append(t_end, t[-1])
        counts = self.counts(n, b, True, events, t_end)
        ranges = _parts.step_ranges(b, True)
        durations = np.array([max(0.0, t[min(hi, n - 1)] - t[min(lo, n - 1)])
                              for lo, hi in ranges])
        present = ranges[:, 1] > ranges[:, 0]
        bins = np.where(present, 1 + np.searchsorted(DURATION_EDGES_S, durations), 0)
        counts["duration"] = np.eye(len(DURATION_EDGES_S) + 1, dtype=np.int64)[
            np.minimum(bins, len(DURATION_EDGES_S))
        ]
        for family in counts.values():
            family[-1] = 0  # the phase in progress: its length and counts are not known yet
        complete = np.arange(len(names)) < len(names) - 1
        return StepFeatures("phases", tuple(names), t_end, counts,
                            self.descriptors(n, b, True, events), tuple(events), complete,
                            open_ended=True)


def _confirmed(
    phases: list, events: list, t_last: float, confirm_s: float
) -> tuple[list, list]:
    """The phases whose start is trusted (more than ``confirm_s`` before the last
    sample; the first always is), the last one running on to ``t_last``, and the
    events found by then."""
    keep = [p for i, p in enumerate(phases) if i == 0 or p.start <= t_last - confirm_s]
    keep[-1] = Phase(keep[-1].name, keep[-1].start, t_last)
    return keep, [e for e in events if e[1] <= t_last - confirm_s]
