"""Action phases of a manipulation from tracker, tactile and object data (docs/design.md#methods).

The rules of 003 §4.1 after Johansson & Flanagan's grasp-lift task:

* ``reach`` - the hand moves to the object; no force, object static;
* ``load`` - contact: grip force rises above its baseline, object static;
* ``lift`` - the object rises more than ``LIFT_OFF_M`` above its
  resting height, until the vertical rise ends (horizontal carry starts, or
  the object stops rising);
* ``hold`` - the object is static in the air while held (pick-and-lift);
* ``transport`` - the held object moves after the lift or hold, until it
  touches the table again;
* ``release`` - from the table touch until the grip force is back within
  ``RELEASE_FORCE_N`` of its baseline;
* ``withdraw`` - the rest of the recording, the hand moving away.

Events: ``grasp`` at contact and ``release`` at the end of the release phase,
with the grip point (mean of the thumb and index tips, or the hand station)
then. A session without force or an object sensor goes to the wrist-only
rules of :mod:`tasks.kinematic_phases`.

Seen online (a session cut while it is going on), the last phase returned is
the one in progress: a boundary is placed only where the rule's evidence has
been seen (the force back at baseline, the rise over), never at the end of
the data for want of it, so every phase but the last has ended for good.
"""

from __future__ import annotations

import numpy as np

from datasets.phase_thresholds import LIFT_OFF_M, RELEASE_FORCE_N
from datasets.session import Event, Phase, Session, TrackerStream
from tasks import _signal
from tasks._checks import check_hand_tracker
from tasks.errors import MissingStream, NoContact, TaskError
from tasks.grasp_event import camera_phases
from tasks.kinematic_phases import Segmentation, segment_kinematic

__all__ = [
    "MissingStream",
    "NoContact",
    "Segmentation",
    "check_hand_tracker",
    "segment_phases",
]

_UP = np.array([0.0, 0.0, 1.0])  # the session frame is z up (docs/formats.md#units-and-frames)


# The thresholds of the multimodal phase rules (docs/design.md#methods or as
# stated); lift-off and the release band are datasets.phase_thresholds'
# LIFT_OFF_M (3 mm) and RELEASE_FORCE_N (5 g ~ 0.05 N), which the simulator's
# ground truth uses too; the release band is also the level a force onset is
# traced back to.
#: The hand moves above this speed, m/s (docs/design.md#methods: 5 mm/s); used
#: to place contact and release when there is no force signal.
HAND_SPEED_M_S = 0.005
#: Without a force signal the hand has arrived (and, after the touch down, left)
#: when its speed is below (above) this fraction of its peak speed so far: a
#: tracker's smoothed speed at rest is 0.05-0.1 m/s on 240 Hz logs, far over
#: 5 mm/s, and the hand's stop before the lift was then wherever the noise was
#: least (0.01 s into the reach in 2 of 8 simulated sessions without their
#: Tekscan, 0.1-0.6 s late in the others; no release ever found). With it the
#: load starts 0.19-0.30 s before the force onset and the release is found in
#: 8 of 8 (``benchmarks/RESULTS.md``).
SLOW_FRACTION = 0.1
#: A contact is declared when the force exceeds the baseline by this much, N
#: (four times the release band, well above Tekscan noise of a few hundredths
#: of a newton, far below a grip of 1-10 N); its onset is then traced back to
#: the last sample within ``RELEASE_FORCE_N`` of the baseline.
CONTACT_FORCE_N = 0.2
#: The object is moving above this speed, m/s (a smoothed 240 Hz track of a
#: static object stays below it; a carry is far faster).
OBJECT_SPEED_M_S = 0.02
#: Initial span, s, during which the hand reaches and nothing touches the
#: object: force baseline and resting height are its medians.
BASELINE_S = 0.2
#: Moving-average window on positions before speeds, s.
POSITION_SMOOTHING_S = 0.05
#: Moving-average window on the total force, s.
FORCE_SMOOTHING_S = 0.03
#: A static spell in the air shorter than this, s, is a pause inside the
#: transport, not a hold.
MIN_HOLD_S = 0.1


def segment_phases(session: Session) -> Segmentation:
    """Segment a session into action phases and contact events.

    Parameters
    ----------
    session : Session
        Needs a tracker stream, or a camera stream (then the phases are
        :func:`tasks.grasp_event.camera_phases`). With tactile force and/or an ``object``
        station the multimodal rules apply; otherwise the hand station
        alone (:func:`tasks.kinematic_phases.segment_kinematic`, z up in the
        session frame, no height test in a file's own frame).

    Returns
    -------
    Segmentation
        Phases contiguous from the first to the last tracker sample, in
        seconds from the session start; positions in the tracker's frame.

    Raises
    ------
    MissingStream
        When the session has no tracker stream, or no tracker station for the
        hand (the wrist or a finger).
    TaskError
        When the streams are too short or malformed, or no contact is found
        in a multimodal session.
    """
    if session.tracker is None and session.camera is not None:
        # a camera session (``track -o``): reach until the grasp, then manipulation
        phases, events = camera_phases(session.camera)
        if not phases:
            raise TaskError(f"{session.name}: the camera track holds no frames")
        return Segmentation(phases, events, "camera")
    tracker = check_hand_tracker(session, "action phases")
    has_force = session.tactile is not None and session.tactile.samples > 0
    if not has_force and not tracker.has("object"):
        up = _UP if tracker.frame == "session" else None
        try:
            return segment_kinematic(tracker.t, tracker.hand_position(), up=up)
        except TaskError as error:
            raise TaskError(f"{session.name}: {error}") from None  # name the input
    return _segment_multimodal(session, tracker)


def _segment_multimodal(session: Session, tracker: TrackerStream) -> Segmentation:
    """The 003 §4.1 rules on the tracker's time base."""
    t = np.asarray(tracker.t, dtype=float)
    if t.shape[0] < 3 or np.any(np.diff(t) <= 0):
        raise TaskError(f"{session.name}: tracker t: expected at least 3 increasing times")
    rate = 1.0 / float(np.median(np.diff(t)))
    half = _signal.window_samples(POSITION_SMOOTHING_S, rate) // 2
    grip = _signal.moving_average(_grip_point(tracker), half, half)
    hand_speed = _signal.speed(t, grip)
    at_rest = t <= t[0] + BASELINE_S

    excess = None
    if session.tactile is not None and session.tactile.samples > 0:
        tactile = session.tactile
        force = np.interp(t, tactile.t, np.asarray(tactile.total_force_n, dtype=float))
        force_half = _signal.window_samples(FORCE_SMOOTHING_S, rate) // 2
        force = _signal.moving_average(force, force_half, force_half)
        excess = force - float(np.median(force[at_rest]))

    if tracker.has("object"):
        body = _signal.moving_average(tracker.position("object"), half, half)
    else:
        body = grip  # a held object moves with the grip point

    contact = _contact_index(excess, hand_speed, body, at_rest)
    if contact is None:
        raise NoContact(f"{session.name}: no contact found (force or object never changes)")
    height = body @ _UP
    # Resting height just before contact: slow tracker drift since the start
    # must not eat into the 3 mm lift threshold.
    before = slice(int(np.searchsorted(t, t[contact] - BASELINE_S)), contact + 1)
    rest = float(np.median(height[before]))
    raised = height - rest > LIFT_OFF_M

    lift_off = _signal.first_true(raised, contact)
    if lift_off is None:
        # Touched but never lifted: load until release, no lift or transport.
        release_end = _release_end(excess, hand_speed, contact)
        if release_end is None:
            # the grip goes on: the load is in progress
            return _build(t, grip, [("reach", 0), ("load", contact)], contact, None)
        boundaries = [("reach", 0), ("load", contact), ("release", release_end)]
        return _build(t, grip, boundaries, contact, release_end)

    # Speeds are averaged once more: differencing brings the tracker noise back.
    body_velocity = _signal.moving_average(np.gradient(body, t, axis=0), half, half)
    horizontal = _signal.moving_average(
        np.linalg.norm(body_velocity[:, :2], axis=1), half, half)
    vertical = body_velocity[:, 2]
    moving = np.linalg.norm(body_velocity, axis=1) > OBJECT_SPEED_M_S
    # The vertical rise ends when the path turns sideways (the carry starts) or
    # when the object stops rising (the lift height is reached).
    sideways = horizontal > np.maximum(OBJECT_SPEED_M_S, np.abs(vertical))
    end_of_rise = sideways | (vertical < OBJECT_SPEED_M_S)
    lift_end = _signal.first_true(end_of_rise, lift_off + 1)
    if lift_end is None:
        # still rising where the data end: the lift is in progress
        return _build(t, grip, [("reach", 0), ("load", contact), ("lift", lift_off)], contact,
                      None)

    down = _signal.first_true(~raised, lift_end)
    touch = len(t) - 1 if down is None else down
    # Touch is where the object stops descending, at or after the 3 mm crossing.
    settled = _signal.first_true(vertical > -OBJECT_SPEED_M_S, touch)
    touch = touch if settled is None else settled

    boundaries = [("reach", 0), ("load", contact), ("lift", lift_off)]
    # The rise tapers off, so the object may still creep over the speed
    # threshold for a few samples after the lift end; the hold starts there.
    still = _signal.first_true(~moving, lift_end)
    restart = None if still is None else _signal.first_true(moving, still)
    if (
        still is not None
        and restart is not None
        and t[still] - t[lift_end] < MIN_HOLD_S
        and t[restart] - t[still] >= MIN_HOLD_S
        and restart < touch
    ):
        boundaries += [("hold", lift_end), ("transport", restart)]
    else:
        boundaries += [("transport", lift_end)]
    release_end = _release_end(excess, hand_speed, touch)
    boundaries += [("release", touch)]
    return _build(t, grip, boundaries, contact, release_end)


def _grip_point(tracker: TrackerStream) -> np.ndarray:
    """Mean of the thumb and index tips when both are tracked, else the hand station."""
    if tracker.has("thumb") and tracker.has("index"):
        return np.asarray((tracker.position("thumb") + tracker.position("index")) / 2.0)
    return np.asarray(tracker.hand_position())


def _contact_index(
    excess: np.ndarray | None,
    hand_speed: np.ndarray,
    body: np.ndarray,
    at_rest: np.ndarray,
) -> int | None:
    """First contact: the force onset, or without force the hand's stop before the lift."""
    if excess is not None:
        crossing = _signal.first_true(excess > CONTACT_FORCE_N)
        if crossing is None:
            return None
        # Trace the onset back to where the force last sat at its baseline.
        quiet = _signal.last_true(excess <= RELEASE_FORCE_N, crossing)
        return 0 if quiet is None else quiet + 1
    rest = np.median(body[at_rest], axis=0)
    displaced = np.linalg.norm(body - rest, axis=1) > LIFT_OFF_M
    moved = _signal.first_true(displaced)
    if moved is None:
        return None
    # the reach's peak, then the first sample slower than a tenth of it: the
    # hand has arrived (the tracker's noise keeps it over 5 mm/s at rest)
    peak = int(np.argmax(hand_speed[: moved + 1]))
    slow = max(HAND_SPEED_M_S, SLOW_FRACTION * float(hand_speed[peak]))
    stop = _signal.first_true(hand_speed[: moved + 1] < slow, peak)
    return moved if stop is None else stop


def _release_end(excess: np.ndarray | None, hand_speed: np.ndarray, touch: int) -> int | None:
    """Where the force is back within ``RELEASE_FORCE_N`` of baseline (else the hand
    leaves); None when that has not happened by the end of the data."""
    if excess is not None:
        return _signal.first_true(np.abs(excess) <= RELEASE_FORCE_N, touch)
    fast = max(HAND_SPEED_M_S, SLOW_FRACTION * float(np.max(hand_speed[: touch + 1])))
    return _signal.first_true(hand_speed > fast, touch)


def _build(
    t: np.ndarray,
    grip: np.ndarray,
    boundaries: list[tuple[str, int]],
    contact: int,
    release_end: int | None,
) -> Segmentation:
    """Contiguous phases from ``(name, start index)`` pairs, then ``withdraw`` from
    the release end; without a release end the last pair's phase runs on to the
    end of the data (it is in progress) and there is no release event."""
    last = len(t) - 1
    if release_end is None:
        starts = list(np.maximum.accumulate([start for _, start in boundaries] + [last]))
        open_phases = tuple(
            Phase(name, float(t[a]), float(t[b]))
            for (name, _), a, b in zip(boundaries, starts[:-1], starts[1:], strict=True)
            if b > a
        )
        return Segmentation(open_phases, (Event("grasp", float(t[contact]),
                                                _point(grip[contact])),), "multimodal")
    release_end = min(max(release_end, boundaries[-1][1]), last)
    starts = [start for _, start in boundaries] + [release_end, last]
    # Noise can invert two boundaries; phases stay ordered (a zero-length one is dropped).
    starts = list(np.maximum.accumulate(starts))
    names = [name for name, _ in boundaries] + ["withdraw"]
    phases = tuple(
        Phase(name, float(t[a]), float(t[b]))
        for name, a, b in zip(names, starts[:-1], starts[1:], strict=True)
        if b > a
    )
    events = (
        Event("grasp", float(t[contact]), _point(grip[contact])),
        Event("release", float(t[release_end]), _point(grip[release_end])),
    )
    return Segmentation(phases, events, "multimodal")


def _point(p: np.ndarray) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))
