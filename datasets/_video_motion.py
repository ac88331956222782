"""Planning the hand and cup movement of a simulated webcam trial.

The movement is a chain of segments - still, reach, load, task (transport, or
lift / hold / lower), release, withdraw, still - each a cubic Bezier curve in
the image traversed with the minimum-jerk profile
``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (Flash & Hogan), so speed is bell shaped.
Where the curves bend is what a 2D curvature classifier on 7-frame periods
(001 eq. 2-5) can learn: a top grasp comes from above the cup and ends going
down onto its rim; a side grasp ends with a horizontal approach at the cup's
height; pick-and-place moves the cup sideways, pick-and-lift up and back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The geometry and spread of the simulated movement; pixels assume a 640 x 480 frame.
#: Subjects' durations are scaled by a factor in ``1 +/- SPEED_SPREAD``.
SPEED_SPREAD = 0.2
#: Per-trial relative jitter of every duration.
TIMING_JITTER = 0.06
#: How far pick-and-place moves the cup to the right, px.
PLACE_SHIFT_PX = 110.0
#: How far pick-and-lift raises the cup in the image, px.
LIFT_PX = 85.0
#: Bulge of the transport path above the straight line, px.
TRANSPORT_ARC_PX = 25.0
#: A top grasp's path passes this far above the rim before coming down, px.
TOP_APPROACH_PX = 70.0
#: A side grasp's final horizontal run-in, px.
SIDE_APPROACH_PX = 70.0
#: Largest subject-specific sideways bulge of reach and withdraw, px.
CURVE_PX = 35.0
#: Per-trial standard deviation of positions, px.
JITTER_PX = 6.0
#: How far a side grasp turns the hand towards horizontal, rad.
SIDE_ROTATION_RAD = 0.9
#: Finger opening while holding the cup, 0 closed - 1 open.
GRIP_OPENING = 0.5


@dataclass(frozen=True)
class MotionConfig:
    """Timing and geometry of a simulated trial; pixels assume a 640 x 480 frame.

    Attributes
    ----------
    still_s, reach_s, load_s, transport_s, lift_s, hold_s, release_s, withdraw_s : float
        Nominal phase durations, s (0.3, 1.1, 0.25, 0.9, 0.6, 0.25, 0.25, 0.9);
        ``lift_s`` is each of the way up and the way down.
    offscreen_s, enter_s : float
        A hand that enters from off-frame: it is out of view for ``offscreen_s``,
        then comes in along its forearm to where it rests over ``enter_s``
        (0, 0: in view from the first frame). Both before ``still_s``.
    """

    still_s: float = 0.3
    reach_s: float = 1.1
    load_s: float = 0.25
    transport_s: float = 0.9
    lift_s: float = 0.6
    hold_s: float = 0.25
    release_s: float = 0.25
    withdraw_s: float = 0.9
    offscreen_s: float = 0.0
    enter_s: float = 0.0


@dataclass(frozen=True)
class Stage:
    """What the movement depends on of the video: frame, rate, sizes, where the arm enters.

    Attributes
    ----------
    width, height : int, px
    fps : float, Hz
    hand_size_px : float
        Half length of the palm, px.
    object_scale : float
        Scale of the object's picture in the frame.
    object_px : (width, height)
        Size of the object's picture (the SIFT template), px before
        ``object_scale`` ((260, 300): the cup photograph).
    entry : str
        ``"bottom"``: the forearm comes in from the bottom edge; ``"left"``:
        from the left edge, the hand resting near it.
    """

    width: int = 640
    height: int = 480
    fps: float = 30.0
    hand_size_px: float = 36.0
    object_scale: float = 0.5
    object_px: tuple[int, int] = (260, 300)
    entry: str = "bottom"


@dataclass(frozen=True, eq=False)
class VideoMotion:
    """What moves in a simulated video, one row per frame.

    Attributes
    ----------
    hand_xy : ndarray, shape (n, 2), px
        Palm centre.
    hand_angle : ndarray, shape (n,), rad
        Direction the fingers point (image coordinates, y down).
    opening : ndarray, shape (n,)
        Finger opening, 0 closed - 1 open.
    cup_xy : ndarray, shape (n, 2), px
        Centre of the cup template in the frame.
    elbow_xy : ndarray, shape (2,), px
        Fixed end of the forearm (below the frame).
    grasp_frame, release_frame : int
        First frame in contact with the cup, first frame after letting go
        (-1 when there is no grasp).
    task, grasp, subject : str
    trial : int
    other_hand : OtherHand or None
        The subject's other hand when it moves in view (:func:`plan_other_hand`).
    """

    hand_xy: np.ndarray
    hand_angle: np.ndarray
    opening: np.ndarray
    cup_xy: np.ndarray
    elbow_xy: np.ndarray
    grasp_frame: int
    release_frame: int
    task: str = ""
    grasp: str = ""
    subject: str = ""
    trial: int = 0
    other_hand: OtherHand | None = None

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.hand_xy.shape[0])

    @classmethod
    def from_hand_path(cls, hand_xy: np.ndarray, stage: Stage) -> VideoMotion:
        """A bare palm path: the cup stays at its home position and is never grasped.

        Raises
        ------
        ValueError
            ``hand_xy`` is not an ``(n, 2)`` array of finite pixels with n >= 1.
        """
        if hand_xy.ndim != 2 or hand_xy.shape[1] != 2 or len(hand_xy) < 1 \
                or not np.isfinite(hand_xy).all():
            raise ValueError(f"hand_path_px: expected a finite (n, 2) array, got shape "
                             f"{hand_xy.shape}")
        n = len(hand_xy)
        elbow = _elbow(hand_xy[0], stage)
        return cls(hand_xy=hand_xy, hand_angle=_arm_angle(hand_xy, elbow),
                   opening=np.ones(n), cup_xy=np.tile(_cup_home(stage), (n, 1)),
                   elbow_xy=elbow, grasp_frame=-1, release_frame=-1)


def _cup_home(stage: Stage) -> np.ndarray:
    """Default cup centre: right of centre, on the near half of the table (px)."""
    return np.array([0.64 * stage.width, 0.62 * stage.height])


def _elbow(rest: np.ndarray, stage: Stage) -> np.ndarray:
    """The forearm's fixed end, outside the frame: below and a little left of the
    rest position, or beyond the left edge at its height (``stage.entry``)."""
    if stage.entry == "left":
        return np.array([-0.3 * stage.width, rest[1] + 0.12 * stage.height])
    return np.array([rest[0] - 0.06 * stage.width, stage.height * 1.35])


def _off_frame(rest: np.ndarray, elbow: np.ndarray, stage: Stage) -> np.ndarray:
    """Where a hand entering from off-frame is before it comes in: on the way
    from its rest position to its elbow, far enough out that neither the palm
    nor the fingers (which point into the frame) show."""
    way = (elbow - rest) / max(float(np.hypot(*(elbow - rest))), 1.0)
    margin = 3.5 * stage.hand_size_px
    # how far along the way each edge is crossed by the margin
    reach = [(-margin - rest[0]) / way[0] if way[0] < 0 else np.inf,
             (stage.width + margin - rest[0]) / way[0] if way[0] > 0 else np.inf,
             (-margin - rest[1]) / way[1] if way[1] < 0 else np.inf,
             (stage.height + margin - rest[1]) / way[1] if way[1] > 0 else np.inf]
    return rest + way * float(min(reach))


def _rest(person: np.random.Generator, stage: Stage) -> np.ndarray:
    """Where a subject's hand rests: near the bottom edge, or near the left edge."""
    w, h = stage.width, stage.height
    if stage.entry == "left":
        return np.array([w * (0.12 + person.uniform(-0.03, 0.03)),
                         h * (0.72 + person.uniform(-0.05, 0.05))])
    return np.array([w * (0.36 + person.uniform(-0.05, 0.05)),
                     h * (0.88 + person.uniform(-0.02, 0.02))])


def _arm_angle(hand_xy: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """Pointing angle of a hand that continues the forearm from the elbow (rad)."""
    d = hand_xy - elbow
    return np.arctan2(d[:, 1], d[:, 0])


def _min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1]."""
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _bezier(points: np.ndarray, frames: int) -> np.ndarray:
    """``frames`` samples of a cubic Bezier (4 control points), min-jerk timed, end excluded."""
    s = _min_jerk(np.arange(frames) / frames)[:, None]
    p0, p1, p2, p3 = points
    return ((1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s**2 * p2
            + s**3 * p3)


def plan_motion(task: str, grasp: str, subject_index: int, trial: int, seed: int,
                motion: MotionConfig, stage: Stage) -> VideoMotion:
    """The hand and cup movement of one trial.

    The subject's speed, rest position, cup position and curve depend on
    ``(seed, subject_index)``; ``trial`` (with the labels) adds jitter.

    Parameters
    ----------
    task : {"pick-and-place", "pick-and-lift"}
    grasp : {"top", "side"}
    subject_index, trial, seed : int
    motion : MotionConfig
    stage : Stage

    Returns
    -------
    VideoMotion
    """
    m = motion
    person = np.random.default_rng([seed, subject_index, 101])
    rng = np.random.default_rng([seed, subject_index, trial, int(task == "pick-and-lift"),
                                 int(grasp == "side"), 202])
    w, h, size = stage.width, stage.height, stage.hand_size_px
    speed = 1.0 + person.uniform(-SPEED_SPREAD, SPEED_SPREAD)
    curve = person.uniform(0.3, 1.0) * CURVE_PX * person.choice([-1.0, 1.0])
    rest = _rest(person, stage) + rng.normal(0, JITTER_PX, 2)
    cup = _cup_home(stage) + person.uniform(-0.03, 0.03, 2) * (w, h) \
        + rng.normal(0, JITTER_PX, 2)
    scale = stage.object_scale
    # the grasp targets in the object's picture, as fractions of its size (the
    # cup photograph: its rim at (125, 100), its body's left edge at x = 20 of 260 x 300)
    width_px, height_px = (float(v) for v in stage.object_px)

    def frames(seconds: float) -> int:
        jitter = 1.0 + rng.uniform(-TIMING_JITTER, TIMING_JITTER)
        return max(2, int(round(seconds * speed * jitter * stage.fps)))

    def bulge(a: np.ndarray, b: np.ndarray, amount: float) -> np.ndarray:
        chord = b - a
        return np.array([-chord[1], chord[0]]) / max(float(np.hypot(*chord)), 1.0) * amount

    if grasp == "top":
        # Palm on the rim (or the top of a box)
        target = cup + np.array([-5.0 / 260 * width_px, -50.0 / 300 * height_px]) * scale
        c1 = rest + 0.2 * (target - rest) + np.array([0.0, -0.4 * abs(target[1] - rest[1])])
        c2 = target + np.array([0.0, -TOP_APPROACH_PX])
        leave = target + np.array([0.0, -1.5 * TOP_APPROACH_PX])
    else:
        # Palm against the left of the cup body (or box), at its height.
        target = cup + np.array([-110.0 / 260 * width_px * scale - 0.6 * size,
                                 10.0 / 300 * height_px * scale])
        c1 = rest + np.array([-0.5 * SIDE_APPROACH_PX, -0.6 * abs(target[1] - rest[1])])
        c2 = target + np.array([-SIDE_APPROACH_PX, 0.0])
        leave = target + np.array([-1.5 * SIDE_APPROACH_PX, 0.0])
    c1 = c1 + bulge(rest, target, curve) + rng.normal(0, JITTER_PX, 2)
    segments = [np.tile(rest, (frames(m.still_s), 1)),
                _bezier(np.array([rest, c1, c2, target]), frames(m.reach_s))]
    grasp_frame = sum(len(s) for s in segments)
    segments.append(np.tile(target, (frames(m.load_s), 1)))
    if task == "pick-and-place":
        shift = PLACE_SHIFT_PX * (1.0 + rng.uniform(-0.1, 0.1))
        end = target + np.array([shift, rng.normal(0, JITTER_PX)])
        arc = np.array([0.0, -TRANSPORT_ARC_PX])
        segments.append(_bezier(np.array([target, target + (end - target) / 3 + arc,
                                          end - (end - target) / 3 + arc, end]),
                                frames(m.transport_s)))
    else:
        sway = rng.normal(0, JITTER_PX, 2) * (1.0, 0.3)
        top = target + np.array([sway[0], -LIFT_PX + sway[1]])
        up = np.array([0.0, LIFT_PX / 3])
        segments.append(_bezier(np.array([target, target - up, top + up, top]),
                                frames(m.lift_s)))
        segments.append(np.tile(top, (frames(m.hold_s), 1)))
        end = target + np.array([rng.normal(0, JITTER_PX / 2), 0.0])
        segments.append(_bezier(np.array([top, top + up, end - up, end]), frames(m.lift_s)))
        leave = leave + (end - target)
    segments.append(np.tile(end, (frames(m.release_s), 1)))
    release_frame = sum(len(s) for s in segments)
    home = rest + rng.normal(0, JITTER_PX, 2)
    if task == "pick-and-place":
        leave = leave + (end - target)
    c2_back = home + np.array([0.0, -0.3 * abs(end[1] - home[1])]) + bulge(end, home, -curve)
    segments.append(_bezier(np.array([end, leave, c2_back, home]), frames(m.withdraw_s)))
    segments.append(np.tile(home, (frames(m.still_s), 1)))
    hand_xy = np.concatenate(segments)
    n = len(hand_xy)

    elbow = _elbow(rest, stage)
    # How much of the grasp posture (hand turned, fingers closed) is on: ramps
    # in over the second half of the reach, out over the first half of the withdraw.
    posture = np.zeros(n)
    reach_len = len(segments[1])
    ramp_in = np.clip((np.arange(reach_len) / reach_len - 0.5) * 2.0, 0.0, 1.0)
    posture[grasp_frame - reach_len:grasp_frame] = _min_jerk(ramp_in)
    posture[grasp_frame:release_frame] = 1.0
    back_len = len(segments[-2])
    ramp_out = np.clip(1.0 - np.arange(back_len) / back_len * 2.0, 0.0, 1.0)
    posture[release_frame:release_frame + back_len] = _min_jerk(ramp_out)
    turn = SIDE_ROTATION_RAD if grasp == "side" else 0.0
    angle = _arm_angle(hand_xy, elbow) + turn * posture
    opening = 1.0 - (1.0 - GRIP_OPENING) * posture

    cup_xy = np.tile(cup, (n, 1))
    held = slice(grasp_frame, release_frame)
    cup_xy[held] = cup + hand_xy[held] - hand_xy[grasp_frame]
    cup_xy[release_frame:] = cup_xy[release_frame - 1]
    if m.offscreen_s > 0 or m.enter_s > 0:
        # drawn after everything else, so that a trial in view from frame 0 is
        # the same trial it always was
        outside = _off_frame(rest, elbow, stage)
        lead = np.concatenate([np.tile(outside, (frames(m.offscreen_s), 1)),
                               _bezier(np.array([outside, outside + (rest - outside) / 3,
                                                 rest - (rest - outside) / 3, rest]),
                                       frames(m.enter_s))])
        hand_xy = np.concatenate([lead, hand_xy])
        posture = np.concatenate([np.zeros(len(lead)), posture])
        angle = _arm_angle(hand_xy, elbow) + turn * posture
        opening = 1.0 - (1.0 - GRIP_OPENING) * posture
        cup_xy = np.concatenate([np.tile(cup, (len(lead), 1)), cup_xy])
        grasp_frame, release_frame = grasp_frame + len(lead), release_frame + len(lead)
    return VideoMotion(hand_xy=hand_xy, hand_angle=angle, opening=opening, cup_xy=cup_xy,
                       elbow_xy=elbow, grasp_frame=grasp_frame, release_frame=release_frame,
                       task=task, grasp=grasp, subject=f"s{subject_index:02d}", trial=trial)


#: How the subject's other hand moves in the ``moving-hand`` variant: it
#: reaches for something else and comes back, drifts (fidgets) all along,
#: moves while the acting hand pauses at the object (at the grasp and at the
#: release), or crosses the table between the acting hand's start and the object.
OTHER_HAND_MOVES = ("reach", "drift", "pause", "cross")


@dataclass(frozen=True, eq=False)
class OtherHand:
    """The subject's other hand moving on its own, one row per frame.

    Attributes
    ----------
    hand_xy : ndarray, shape (n, 2), px
        Palm centre.
    hand_angle : ndarray, shape (n,), rad
        Direction the fingers point (the forearm's, from ``elbow_xy``).
    opening : float
        Finger opening, 0 closed - 1 open.
    elbow_xy : ndarray, shape (2,), px
        Fixed end of its forearm (below the frame).
    move : str
        One of :data:`OTHER_HAND_MOVES`.
    """

    hand_xy: np.ndarray
    hand_angle: np.ndarray
    opening: float
    elbow_xy: np.ndarray
    move: str

    @classmethod
    def along(cls, path: np.ndarray, stage: Stage, angle: float, opening: float,
              move: str) -> OtherHand:
        """The other hand with its palm on ``path`` (px, one row per frame), its
        forearm from below the frame, pointing at ``angle`` (rad) at the start."""
        elbow = path[0] - np.array([np.cos(angle), np.sin(angle)]) * (
            stage.hand_size_px + 1.2 * stage.height)
        return cls(hand_xy=path, hand_angle=_arm_angle(path, elbow), opening=opening,
                   elbow_xy=elbow, move=move)


def _hold_then(path: np.ndarray, start: int, frames: int, points: np.ndarray) -> None:
    """From frame ``start``, move along a cubic Bezier ``points`` (min-jerk) over
    ``frames`` frames, then hold its end: in place."""
    n = len(path)
    start = min(max(start, 0), n - 1)
    run = _bezier(points, frames)[: n - start]
    path[start : start + len(run)] = run
    path[start + len(run) :] = points[-1]


def plan_other_hand(move: str, acting: VideoMotion, stage: Stage, table_y: float,
                    rng: np.random.Generator) -> OtherHand:
    """The other hand's movement during one trial of ``acting`` (``moving-hand``).

    It starts at rest where a second hand lies (far on the table's right, or
    beside the acting hand's start), and moves as people's idle hands do:

    * ``reach``: to something else on the table 100-200 px away (not the
      object), a pause there, and back, at any time of the trial;
    * ``drift``: 60-140 px over the whole trial, with a sway of 5-15 px;
    * ``pause``: 100-180 px and back, fastest while the acting hand pauses
      at the object (closing on it, and letting it go);
    * ``cross``: across the table between the acting hand's start and the
      object, at any time of the trial.

    Moves go at 4-8 px a frame on average (min-jerk: 7.5-15 at their peak). The palm
    stays on the table; where it stops it keeps two palms from the object's
    start box, and one on the way (as far as the table allows).

    Raises
    ------
    ValueError
        ``move`` is not one of :data:`OTHER_HAND_MOVES`.
    """
    if move not in OTHER_HAND_MOVES:
        raise ValueError(f"move: expected one of {', '.join(OTHER_HAND_MOVES)}, got {move!r}")
    w, h, size, fps = stage.width, stage.height, stage.hand_size_px, stage.fps
    n = acting.frames
    rest, cup = acting.hand_xy[0], acting.cup_xy[0]
    half = np.asarray(stage.object_px, float) * stage.object_scale / 2.0
    low = np.array([1.5 * size, table_y + 1.5 * size])
    high = np.array([w - 1.5 * size, h - 1.5 * size])

    def gap(p: np.ndarray) -> float:
        """How far the palm is outside the object's start box, px (negative inside)."""
        return float((np.abs(p - cup) - half).max())

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        """``b`` on the table two palms clear of the object's box, the way from
        ``a`` one palm clear of it."""
        way = a + np.linspace(0.0, 1.0, 12)[:, None] * (b - a)
        return bool((b >= low).all() and (b <= high).all() and gap(b) > 2.0 * size
                    and min(gap(p) for p in way) > size)

    def place(near: np.ndarray, lo: float, hi: float) -> np.ndarray:
        """A clear point ``lo``-``hi`` px from ``near`` on the table, any direction
        (the one farthest from the object of 40 tries when none is clear)."""
        best, best_gap = near, -np.inf
        for _ in range(40):
            a = rng.uniform(0, 2 * np.pi)
            p = np.clip(near + rng.uniform(lo, hi) * np.array([np.cos(a), np.sin(a)]), low, high)
            if clear(near, p) and np.hypot(*(p - near)) >= lo:
                return p
            if gap(p) > best_gap:
                best, best_gap = p, gap(p)
        return best

    def frames(a: np.ndarray, b: np.ndarray) -> int:
        """Frames of a move from ``a`` to ``b`` at a mean speed of 4-8 px a frame."""
        return max(6, int(round(float(np.hypot(*(b - a))) / rng.uniform(4.0, 8.0))))

    def bent(a: np.ndarray, b: np.ndarray, bow: float = 0.2) -> np.ndarray:
        """Bezier control points from ``a`` to ``b`` with a small sideways bulge."""
        chord = b - a
        normal = np.array([-chord[1], chord[0]]) * rng.uniform(-bow, bow)
        return np.array([a, a + chord / 3 + normal, b - chord / 3 + normal, b])

    side = -1.0 if rest[0] > 0.3 * w else 1.0
    places = [np.array([rng.uniform(0.8, 0.9) * w, rng.uniform(0.78, 0.88) * h]),
              rest + np.array([side * rng.uniform(3.2, 4.5) * size,
                               rng.uniform(-0.3, 0.3) * size])]
    if rng.random() < 0.5:
        places.reverse()
    places = [np.clip(p, low, high) for p in places]
    start = next((p for p in places if clear(p, p)), max(places, key=gap))
    path = np.tile(start, (n, 1))
    if move == "reach":
        there = place(start, 100.0, 200.0)
        home = np.clip(start + rng.normal(0, 6.0, 2), low, high)
        go, back = frames(start, there), frames(there, home)
        stay = int(round(rng.uniform(0.2, 0.6) * fps))
        t0 = int(rng.integers(0, max(n - go - stay - back, 1)))
        _hold_then(path, t0, go, bent(start, there))
        _hold_then(path, t0 + go + stay, back, bent(there, home))
    elif move == "drift":
        there = place(start, 60.0, 140.0)
        _hold_then(path, 0, n, bent(start, there))
        period, amp = rng.uniform(1.0, 3.0) * fps, rng.uniform(5.0, 15.0)
        phase = rng.uniform(0, 2 * np.pi)
        sway = amp * np.sin(2 * np.pi * np.arange(n) / period + phase)
        path = np.clip(path + sway[:, None] * rng.uniform(-1, 1, 2), low, high)
    elif move == "pause":
        # fastest in the middle of the load and of the release (0.25 s each, nominal)
        there = place(start, 100.0, 180.0)
        home = np.clip(start + rng.normal(0, 6.0, 2), low, high)
        go, back = frames(start, there), frames(there, home)
        t0 = acting.grasp_frame + 4 - go // 2 + int(rng.integers(-3, 4))
        _hold_then(path, t0, go, bent(start, there))
        t1 = max(acting.release_frame + 4 - back // 2 + int(rng.integers(-3, 4)), t0 + go)
        _hold_then(path, t1, back, bent(there, home))
    else:
        # through a point between the start and the object, below their line
        # (where a resting hand lies "between"), from one side to the other
        middle = rest + rng.uniform(0.3, 0.6) * (cup - rest) + np.array([0.0, 0.12 * h])
        while gap(middle) <= size and middle[1] < high[1]:
            middle = middle + np.array([0.0, 0.25 * size])
        ends, best = (middle, middle), -np.inf
        for _ in range(20):
            span = rng.uniform(2.5, 4.0) * size
            slope = rng.uniform(-0.4, 0.4)
            way = np.array([1.0, slope]) / np.hypot(1.0, slope) * rng.choice([-1.0, 1.0])
            a, b = np.clip(middle - way * span, low, high), np.clip(middle + way * span, low, high)
            if clear(middle, a) and clear(middle, b):
                ends = (a, b)
                break
            if min(gap(a), gap(b)) > best:
                ends, best = (a, b), min(gap(a), gap(b))
        first, last = ends
        path[:] = first
        go = frames(first, last)
        _hold_then(path, int(rng.integers(0, max(n - go, 1))), go, bent(first, last, 0.05))
    angle = -np.pi / 2 + rng.uniform(-0.5, 0.5)
    return OtherHand.along(path, stage, angle, float(rng.uniform(0.5, 1.0)), move)
