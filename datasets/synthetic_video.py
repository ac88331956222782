"""Webcam-like videos of a reach-grasp-manipulate trial, with per-frame truth.

A webcam on the desk sees the subject's face at the top of the frame, a
textured table, a cup on it (the ``skimage.data.coffee`` photograph), and the
right hand, on a long-sleeved arm entering from the bottom edge. The hand
reaches the cup (minimum-jerk speed profile along a subject-specific curve),
grasps it from above (``top``: the palm covers the rim, approached from
above in the image) or from the side (``side``: approached horizontally at
the cup's height), then either moves it sideways and releases it
(``pick-and-place``) or lifts it up in the image and puts it back
(``pick-and-lift``), and withdraws to rest. Lighting drift, sensor noise,
JPEG compression and camera shake are applied to every frame (002, the
camera path this feeds).

Variants stress the skin tracker: ``bare-forearm`` (a skin forearm joins the
hand blob), ``second-hand`` (the left hand rests in view), ``skin-box`` (a
skin-coloured box on the table), ``brown-mug`` (the cup glaze has skin hue).
Two more draw a scene per video (:func:`draw_scene`) so that no test or
benchmark can be tuned to one layout: ``hard`` combines two to four of those
distractors, the resting hand beside the start, between the start and the cup
or far away, the box near the start, any cup size from 80 to 200 px;
``webcam`` films the plain scene as webcams do: mirrored (a selfie view), the
arm entering from the bottom or from the side, the hand moving from frame 0 or
resting first, auto-exposure and white-balance drift, softness, stronger
noise and JPEG compression. ``combined`` draws both at once: a ``hard``
scene filmed under ``webcam`` conditions. ``moving-hand``: the subject's
other hand, drawn like the resting one, moves during the trial as idle hands
do (:data:`datasets._video_motion.OTHER_HAND_MOVES`: it reaches for something
else, drifts, moves while the acting hand pauses at the object, or crosses
between the start and the object), with any cup size from 80 to 200 px.
``clutter``: static skin-hued things - wood grain (a door, a wooden wall, a
board), cardboard, a warm poster - on the wall, at the frame's edge, beside
the start or the object, or under the resting hand
(:data:`datasets._video_scene.CLUTTER_PLACES`), and half the time a hand that
enters from off-frame (its truth has no centre while it is out of view).
``open-hand``: the fingers fanned out (0.12-0.32 rad between neighbours)
while the hand reaches, together again as it closes on the object, half of
the time on a bare forearm, with any cup size from 80 to 200 px: the centre
of the skin is then away from the palm's, towards the fingers.

``look="drawn"`` (:func:`draw_look`) gives every video a look of its own, in
any variant: its own object (the cup recoloured and stretched, or a printed
box; its template written beside the video), the subject's skin tone and
hand size, clothes, table, wall and light. The default ``fixed`` look is the
one shipped photograph set, so that tests see the same pixels.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from datasets import _video_scene as scene
from datasets._video_motion import (
    GRIP_OPENING,
    OTHER_HAND_MOVES,
    MotionConfig,
    Stage,
    VideoMotion,
    plan_motion,
    plan_other_hand,
)
from datasets.errors import DatasetError, SessionFormatError
from datasets.ffmpeg_names import ffmpeg_name
from datasets.json_file import read_json, write_json
from datasets.output import atomic_path, atomic_write

#: Things in the scene that are skin-coloured but not the acting hand.
DISTRACTORS = ("bare-forearm", "second-hand", "skin-box", "brown-mug")
#: The subject's other hand moving in view (its own variant; not drawn by ``hard``,
#: so that the scenes drawn before it stay the same).
MOVING_HAND = "moving-hand"
#: Static skin-hued clutter (wood, cardboard, warm posters) in the scene, and a
#: hand that may enter from off-frame (its own variant, after the others, so
#: that the scenes drawn before it stay the same).
CLUTTER = "clutter"
#: An open hand: fingers stretched and spread during the reach (closing at the
#: grasp), on a sleeved or a bare forearm (its own variant, so that the scenes
#: drawn before it stay the same).
OPEN_HAND = "open-hand"
#: A plain object with too few keypoints for SIFT - a single-colour mug, a
#: wooden block, a skin-hued box - filmed under ``webcam`` conditions (its own
#: variant, drawn from its own seeds, so that the scenes drawn before it stay the same).
PLAIN_OBJECT = "plain-object"
VARIANTS = ("plain", *DISTRACTORS, "hard", "webcam", "combined", MOVING_HAND, CLUTTER, OPEN_HAND,
            PLAIN_OBJECT)
#: Where the resting second hand lies: beside the start, on the way to the cup, far.
SECOND_HAND_PLACES = ("beside", "between", "far")
#: Where the acting arm enters the frame.
ENTRIES = ("bottom", "left")
#: How the room, the subject and the object look: the shipped ``fixed`` look,
#: or one ``drawn`` per video (:func:`draw_look`).
LOOKS = ("fixed", "drawn")
#: The object on the table: the cup photograph, a printed box, or a plain
#: object (:data:`datasets._video_scene.PLAIN_OBJECTS`).
OBJECT_KINDS = ("cup", "box", *scene.PLAIN_OBJECTS)
TASKS = ("pick-and-place", "pick-and-lift")
GRASPS = ("top", "side")
#: File name of the SIFT template written beside a video dataset.
OBJECT_TEMPLATE = "object.png"
#: Amplitude of the slow global gain change of every video, fraction of brightness.
LIGHTING_DRIFT = 0.08
#: Period of that drift, s.
LIGHTING_PERIOD_S = 4.0
#: Camera shake: each frame is translated by up to this many px in x and y.
SHAKE_PX = 1.0
#: Fraction of the forearm that is bare skin in ``bare-forearm``.
BARE_FRACTION = 0.7
_TRUTH_FORMAT = "prehension.video-truth"
_TRUTH_VERSION = 1


@dataclass(frozen=True)
class VideoConfig:
    """How a simulated webcam video looks.

    Attributes
    ----------
    width, height : int
        Frame size, px (640 x 480, a VGA webcam).
    fps : float
        Frame rate, Hz (30).
    variant : str
        One of :data:`VARIANTS` (``"plain"``).
    noise_sigma : float
        Standard deviation of additive Gaussian sensor noise, grey levels (2.5).
    jpeg_quality : int
        Quality of the JPEG encode/decode applied to every frame, 1-100 (80).
    codec : str
        FourCC of the written video (``"mp4v"``).
    object_scale : float
        Scale of the cup photograph (260 x 300 px) in the frame (0.5).
    head_scale : float
        Scale of the head photograph in the frame; the face is then ~59 px (0.62).
    table_y : int
        Image row of the table's far edge, px (175).
    hand_size_px : float
        Half length of the palm, px (36).
    arm_width_px : int
        Width of the forearm, px (44).
    sleeve_bgr : tuple of int
        Sleeve colour, BGR - a blue far from skin hue ((130, 70, 40)).
    motion : MotionConfig
        Timing and geometry of the movement.
    distractors : tuple of str or None
        Subset of :data:`DISTRACTORS` in the scene; None takes the variant's
        own (none for ``plain``, ``webcam``; drawn by :func:`draw_scene` for ``hard``).
    second_hand_place : str
        One of :data:`SECOND_HAND_PLACES` (``"beside"``).
    clutter : tuple of str
        Where static skin-hued clutter stands in the :data:`CLUTTER` variant
        (some of :data:`datasets._video_scene.CLUTTER_PLACES`; drawn by
        :func:`draw_scene` when empty).
    clutter_seed : int
        Draws the clutter's sizes, colours and exact places (0).
    second_hand_move : str
        How the other hand moves when :data:`MOVING_HAND` is in the scene: one
        of :data:`datasets._video_motion.OTHER_HAND_MOVES`, or ``""``: drawn by
        :func:`draw_scene` (``"reach"`` when not drawn).
    entry : str
        One of :data:`ENTRIES` (``"bottom"``).
    mirror : bool
        The frame is flipped left-right, as a selfie view shows it (False).
    white_balance_drift : float
        Amplitude of slow, independent gain changes of the three colour
        channels, fraction (0: none).
    exposure_change : float
        Auto-exposure: the overall gain moves by this fraction over the
        reach, as a webcam reacts to the arm coming in (0: none).
    blur_sigma : float
        Webcam softness, Gaussian sigma in px (0: none).
    finger_spread : float
        The angle between neighbouring fingers of the open hand, rad (0: side
        by side); it closes to 0 with the grip (drawn for ``open-hand``).
    look : str
        One of :data:`LOOKS` (``"fixed"``); ``"drawn"`` makes :func:`draw_scene`
        draw the fields below per video (:func:`draw_look`).
    object_kind : str
        One of :data:`OBJECT_KINDS` (``"cup"``).
    object_turn_deg : float
        The cup's colours turned by this round the grey axis (Lab), degrees (0).
    object_aspect : float
        The object's width / height against the cup photograph's, at the same
        area (1.0; a box's own width / height).
    object_seed : int
        Draws a box's print (0).
    room : datasets._video_scene.Look
        Wall, table, shirt and the subject's skin tone.
    light_bgr : (b, g, r)
        Static gain of each channel: the room's brightness and light colour
        ((1.0, 1.0, 1.0)).
    """

    width: int = 640
    height: int = 480
    fps: float = 30.0
    variant: str = "plain"
    noise_sigma: float = 2.5
    jpeg_quality: int = 80
    codec: str = "mp4v"
    object_scale: float = 0.5
    head_scale: float = 0.62
    table_y: int = 175
    hand_size_px: float = 36.0
    arm_width_px: int = 44
    sleeve_bgr: tuple[int, int, int] = (130, 70, 40)
    motion: MotionConfig = field(default_factory=MotionConfig)
    distractors: tuple[str, ...] | None = None
    second_hand_place: str = "beside"
    second_hand_move: str = ""
    clutter: tuple[str, ...] = ()
    clutter_seed: int = 0
    entry: str = "bottom"
    mirror: bool = False
    white_balance_drift: float = 0.0
    exposure_change: float = 0.0
    blur_sigma: float = 0.0
    finger_spread: float = 0.0
    look: str = "fixed"
    object_kind: str = "cup"
    object_turn_deg: float = 0.0
    object_aspect: float = 1.0
    object_seed: int = 0
    room: scene.Look = field(default_factory=scene.Look)
    light_bgr: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(
                f"variant: expected one of {', '.join(VARIANTS)}, got {self.variant!r}"
            )
        unknown = set(self.distractors or ()) - {*DISTRACTORS, MOVING_HAND, CLUTTER}
        if unknown:
            raise ValueError(f"distractors: expected some of {', '.join(DISTRACTORS)}, "
                             f"{MOVING_HAND}, got {sorted(unknown)}")
        if set(self.clutter) - set(scene.CLUTTER_PLACES):
            raise ValueError(f"clutter: expected some of {', '.join(scene.CLUTTER_PLACES)}, "
                             f"got {self.clutter!r}")
        if self.second_hand_move not in ("", *OTHER_HAND_MOVES):
            raise ValueError(f"second_hand_move: expected one of "
                             f"{', '.join(OTHER_HAND_MOVES)}, got {self.second_hand_move!r}")
        if self.second_hand_place not in SECOND_HAND_PLACES or self.entry not in ENTRIES:
            raise ValueError(f"second_hand_place, entry: expected one of "
                             f"{SECOND_HAND_PLACES} and of {ENTRIES}, got "
                             f"{self.second_hand_place!r}, {self.entry!r}")
        if self.width < 320 or self.height < 240:
            raise ValueError(f"width, height: expected at least 320 x 240, got "
                             f"{self.width} x {self.height}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality: expected 1-100, got {self.jpeg_quality}")
        if self.look not in LOOKS or self.object_kind not in OBJECT_KINDS:
            raise ValueError(f"look, object_kind: expected one of {LOOKS} and of "
                             f"{OBJECT_KINDS}, got {self.look!r}, {self.object_kind!r}")
        if self.fps <= 0 or len(self.codec) != 4:
            raise ValueError(f"fps, codec: expected fps > 0 and a 4-letter FourCC, got "
                             f"{self.fps}, {self.codec!r}")

    @property
    def scene_distractors(self) -> tuple[str, ...]:
        """The distractors drawn in the scene (the variant's when not set)."""
        if self.distractors is not None:
            return self.distractors
        return (self.variant,) if self.variant in (*DISTRACTORS, MOVING_HAND, CLUTTER) else ()


#: Sleeves and shirts a subject may wear (BGR; none near skin hue).
_CLOTHES = ((130, 70, 40), (60, 60, 60), (40, 90, 40), (150, 150, 150), (30, 30, 30),
            (120, 40, 80))
#: Table tops: green-grey, grey, white, dark, blue, pale wood (low saturation).
_TABLES = ((105, 118, 96), (120, 120, 120), (190, 195, 200), (60, 55, 50), (140, 110, 80),
           (150, 170, 185))


def draw_look(config: VideoConfig, rng: np.random.Generator) -> VideoConfig:
    """One video's look: the object, the subject and the room (``look="drawn"``).

    The object is the cup photograph turned to another colour (+-60 degrees
    round the grey axis from its blue-green, staying away from skin hue) and
    stretched (width / height 0.8-1.25), or a printed box (0.6-1.6) - either
    half the time; skin lighter or darker (Lab lightness x 0.55-1.1) and
    warmer or cooler; the palm 30-42 px (the arm in proportion); one of six
    sleeves and six table tops; the wall 120-200 grey levels; the room's light
    0.75-1.2 as bright with a colour cast of +-8 % per channel. Ranges are
    what desks and people look like to a webcam, not tuned to the tracker.
    """
    if config.look != "drawn":
        return config
    box = bool(rng.random() < 0.5)
    hand = float(rng.uniform(30.0, 42.0))
    wall = float(rng.uniform(120.0, 200.0))
    light = float(rng.uniform(0.75, 1.2)) * (1.0 + rng.uniform(-0.08, 0.08, 3))
    tint = rng.uniform(0.85, 1.0, 3)
    room = scene.Look(
        wall_level=wall, wall_tint=(float(tint[0]), float(tint[1]), float(tint[2])),
        table_bgr=_TABLES[int(rng.integers(len(_TABLES)))],
        shirt_bgr=_CLOTHES[int(rng.integers(len(_CLOTHES)))],
        skin_lightness=float(rng.uniform(0.55, 1.1)), skin_warmth=float(rng.uniform(-6, 10)))
    return replace(
        config, object_kind="box" if box else "cup",
        object_turn_deg=0.0 if box else float(rng.uniform(-60.0, 60.0)),
        object_aspect=float(rng.uniform(0.6, 1.6) if box else rng.uniform(0.8, 1.25)),
        object_seed=int(rng.integers(2**31)), room=room,
        light_bgr=(float(light[0]), float(light[1]), float(light[2])),
        hand_size_px=hand, arm_width_px=int(round(44 * hand / 36)),
        sleeve_bgr=_CLOTHES[int(rng.integers(len(_CLOTHES)))])


def draw_scene(config: VideoConfig, rng: np.random.Generator) -> VideoConfig:
    """One video's scene for the ``hard``, ``webcam`` and ``combined`` variants
    (others unchanged); ``combined`` draws the ``webcam`` conditions, then the
    ``hard`` distractors and cup size.

    ``hard``: two to four distractors, the second hand at any of
    :data:`SECOND_HAND_PLACES`, a cup of 80-200 px. ``moving-hand``: a cup of
    80-200 px and how the other hand moves (unless ``second_hand_move`` is
    set). ``open-hand``: a cup of 80-200 px, the fingers' spread (0.12-0.32
    rad) and, half of the time, a bare forearm. ``webcam``: mirrored or not,
    the arm from the bottom or the left, the hand resting 0-1.2 s before it
    moves, exposure and white-balance drift, blur, noise, JPEG
    quality 35-70 and a cup of 80-200 px. The ranges are what a 640 x 480
    webcam on a desk shows, not tuned to the tracker. With ``look="drawn"``
    every variant also draws its look (:func:`draw_look`).
    """
    if config.variant == PLAIN_OBJECT:
        return _draw_plain_object(config, rng)
    if config.look == "drawn":
        config = draw_look(config, np.random.default_rng(rng.integers(2**63)))
    if config.variant == "combined":
        filmed = draw_scene(replace(config, variant="webcam"), rng)
        staged = draw_scene(replace(config, variant="hard"), rng)
        return replace(filmed, variant="combined", distractors=staged.distractors,
                       object_scale=staged.object_scale,
                       second_hand_place=staged.second_hand_place)
    if config.variant == CLUTTER:
        return _draw_clutter(config, rng)
    if config.variant not in ("hard", "webcam", MOVING_HAND, OPEN_HAND):
        return config
    # the cup photograph's outline is 279 px (square root of its area): 0.29-0.72
    # makes it 80-200 px in the frame
    object_scale = float(rng.uniform(0.29, 0.72))
    if config.variant == OPEN_HAND:
        bare = bool(rng.random() < 0.5)
        return replace(config, object_scale=object_scale,
                       finger_spread=float(rng.uniform(0.12, 0.32)),
                       distractors=("bare-forearm",) if bare else ())
    if config.variant == MOVING_HAND:
        move = config.second_hand_move or str(rng.choice(OTHER_HAND_MOVES))
        return replace(config, object_scale=object_scale, second_hand_move=move)
    if config.variant == "hard":
        count = int(rng.integers(2, len(DISTRACTORS) + 1))
        chosen = rng.choice(len(DISTRACTORS), count, replace=False)
        distractors = tuple(DISTRACTORS[i] for i in sorted(chosen))
        if "second-hand" not in distractors and rng.random() < 0.5:
            distractors = tuple(sorted((*distractors, "second-hand"), key=DISTRACTORS.index))
        return replace(config, distractors=distractors, object_scale=object_scale,
                       second_hand_place=str(rng.choice(SECOND_HAND_PLACES)))
    still = float(rng.choice([0.0, 0.3, 1.2]))
    return replace(
        config, object_scale=object_scale, mirror=bool(rng.random() < 0.5),
        entry=str(rng.choice(ENTRIES)), white_balance_drift=float(rng.uniform(0.04, 0.1)),
        exposure_change=float(rng.uniform(-0.2, 0.2)), blur_sigma=float(rng.uniform(0.7, 1.6)),
        noise_sigma=float(rng.uniform(3.0, 5.0)), jpeg_quality=int(rng.integers(35, 71)),
        motion=replace(config.motion, still_s=still))


def _draw_plain_object(config: VideoConfig, rng: np.random.Generator) -> VideoConfig:
    """A :data:`PLAIN_OBJECT` scene: the ``webcam`` conditions, drawn from a
    generator of its own (not the ``webcam`` video's of the same trial), and
    one of :data:`datasets._video_scene.PLAIN_OBJECTS` (a third of the time
    each), a block's or a box's width / height 0.6-1.6, a mug's 0.8-1.25."""
    own = np.random.default_rng([int(rng.integers(2**31)), 23])
    filmed = draw_scene(replace(config, variant="webcam"), own)
    kind = scene.PLAIN_OBJECTS[int(own.integers(len(scene.PLAIN_OBJECTS)))]
    aspect = float(own.uniform(0.8, 1.25) if kind == "mug" else own.uniform(0.6, 1.6))
    return replace(filmed, variant=PLAIN_OBJECT, object_kind=kind, object_turn_deg=0.0,
                   object_aspect=aspect, object_seed=int(own.integers(2**31)))


def _draw_clutter(config: VideoConfig, rng: np.random.Generator) -> VideoConfig:
    """A :data:`CLUTTER` scene: one to three static skin-hued things (wood,
    cardboard, warm prints) at any of :data:`datasets._video_scene.CLUTTER_PLACES`
    (unless ``config.clutter`` is set), a cup of 80-200 px, the arm from the
    bottom or the left, mirrored or not; half the time the hand is out of view
    for 0.5-2 s and comes in over 0.4-0.8 s, then it rests 0.3-1.2 s before it
    reaches. The ranges are what a desk filmed by a webcam shows, not tuned to
    the tracker."""
    places = config.clutter
    if not places:
        count = int(rng.integers(1, 4))
        chosen = rng.choice(len(scene.CLUTTER_PLACES), count, replace=False)
        places = tuple(scene.CLUTTER_PLACES[i] for i in sorted(chosen))
    object_scale = float(rng.uniform(0.29, 0.72))
    entering = bool(rng.random() < 0.5)
    motion = replace(config.motion, still_s=float(rng.uniform(0.3, 1.2)),
                     offscreen_s=float(rng.uniform(0.5, 2.0)) if entering else 0.0,
                     enter_s=float(rng.uniform(0.4, 0.8)) if entering else 0.0)
    return replace(config, clutter=places, clutter_seed=int(rng.integers(2**31)),
                   object_scale=object_scale, mirror=bool(rng.random() < 0.5),
                   entry=str(rng.choice(ENTRIES)), motion=motion)


def _rows(values: np.ndarray) -> list[object]:
    """Rows rounded to 3 decimals, a frame without the hand in view as null."""
    return [None if not np.isfinite(row).all() else row for row in np.round(values, 3).tolist()]


@dataclass(frozen=True, eq=False)
class VideoTruth:
    """Ground truth of a simulated video, one row per frame.

    Attributes
    ----------
    hand_center : ndarray, shape (n, 2), px
        Centroid of the visible (rendered) hand pixels - palm, fingers, thumb;
        NaN (null in the file) while the hand is out of view.
    palm_center : ndarray, shape (n, 2), px
        Centre of the palm (the pose the hand is drawn at): where a person
        points at "the hand", and what ``track`` reports. On an open hand it
        lies 10-25 px from ``hand_center``, towards the wrist.
    hand_box : ndarray, shape (n, 4), px
        x, y, w, h of the visible hand pixels (NaN likewise).
    object_corners : ndarray, shape (n, 4, 2), px
        The SIFT template's corners (top-left, top-right, bottom-right,
        bottom-left) as they lie in the frame.
    object_center : ndarray, shape (n, 2), px
        The template's centre in the frame.
    grasp_frame : int
        First frame where the hand touches the cup (end of the reach).
    release_frame : int
        First frame after the hand has let go of the cup.
    face_box : ndarray, shape (4,), px
        x, y, w, h of the face (without camera shake).
    task, grasp, subject : str
        Labels; ``subject`` like ``"s03"``.
    trial : int
    fps : float
    variant : str
    face_source : str
        ``"astronaut"``: the shipped photograph, Haar-detectable.
    distractors : tuple of str
        What skin-coloured things besides the acting hand the scene holds.
    mirrored : bool
        Whether the video was flipped left-right (a selfie view).
    object_kind : str
        One of :data:`OBJECT_KINDS`.
    skin_lightness : float
        The subject's skin lightness against the shipped face's (1.0).
    """

    hand_center: np.ndarray
    hand_box: np.ndarray
    object_corners: np.ndarray
    object_center: np.ndarray
    palm_center: np.ndarray
    grasp_frame: int
    release_frame: int
    face_box: np.ndarray
    task: str
    grasp: str
    subject: str
    trial: int = 0
    fps: float = 30.0
    variant: str = "plain"
    face_source: str = "astronaut"
    distractors: tuple[str, ...] = ()
    mirrored: bool = False
    object_kind: str = "cup"
    skin_lightness: float = 1.0

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.hand_center.shape[0])

    def to_dict(self) -> dict[str, object]:
        """Plain JSON-ready dict (arrays become nested lists)."""
        return {
            "format": _TRUTH_FORMAT, "version": _TRUTH_VERSION,
            "task": self.task, "grasp": self.grasp, "subject": self.subject,
            "trial": self.trial, "fps": self.fps, "variant": self.variant,
            "face_source": self.face_source, "frames": self.frames,
            "distractors": list(self.distractors), "mirrored": self.mirrored,
            "object_kind": self.object_kind, "skin_lightness": self.skin_lightness,
            "grasp_frame": self.grasp_frame, "release_frame": self.release_frame,
            "face_box": self.face_box.tolist(),
            "hand_center": _rows(self.hand_center),
            "hand_box": _rows(self.hand_box),
            "palm_center": _rows(self.palm_center),
            "object_corners": np.round(self.object_corners, 3).tolist(),
            "object_center": np.round(self.object_center, 3).tolist(),
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the truth as JSON, atomically (see :func:`truth_path`)."""
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> VideoTruth:
        """Read a truth file written by :meth:`save`.

        Raises
        ------
        DatasetError
            The file is not a JSON video truth (:func:`datasets.json_file.read_json`);
            :class:`SessionFormatError` when a field is missing or has the wrong shape.
        """
        raw = read_json(path, what="video truth file", file_format=_TRUTH_FORMAT,
                        version=_TRUTH_VERSION, error=DatasetError)
        n = raw.get("frames")
        if not isinstance(n, int) or n < 1:
            raise SessionFormatError(path, "frames", "a positive integer")

        def array(name: str, shape: tuple[int, ...]) -> np.ndarray:
            try:
                rows = raw[name]
                if isinstance(rows, list) and len(shape) == 2:
                    # a frame without the hand in view
                    rows = [[np.nan] * shape[1] if row is None else row for row in rows]
                value = np.asarray(rows, dtype=np.float64)
            except (KeyError, TypeError, ValueError) as exc:
                raise SessionFormatError(path, name, f"an array of shape {shape}") from exc
            if value.shape != shape:
                raise SessionFormatError(path, name, f"an array of shape {shape}")
            return value

        try:
            return cls(
                hand_center=array("hand_center", (n, 2)),
                hand_box=array("hand_box", (n, 4)),
                object_corners=array("object_corners", (n, 4, 2)),
                object_center=array("object_center", (n, 2)),
                # absent from truth files written before it: unknown
                palm_center=array("palm_center", (n, 2)) if "palm_center" in raw
                else np.full((n, 2), np.nan),
                grasp_frame=int(raw["grasp_frame"]),
                release_frame=int(raw["release_frame"]),
                face_box=array("face_box", (4,)),
                task=str(raw["task"]), grasp=str(raw["grasp"]), subject=str(raw["subject"]),
                trial=int(raw["trial"]), fps=float(raw["fps"]), variant=str(raw["variant"]),
                face_source=str(raw["face_source"]),
                distractors=tuple(str(d) for d in raw["distractors"]),
                mirrored=bool(raw["mirrored"]),
                object_kind=str(raw["object_kind"]),
                skin_lightness=float(raw["skin_lightness"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise SessionFormatError(path, str(exc).strip("'"), "a label or frame index") from exc


def stage(config: VideoConfig) -> Stage:
    """What the movement planner needs of a video's look."""
    bgr, _ = _object(config)
    return Stage(width=config.width, height=config.height, fps=config.fps,
                 hand_size_px=config.hand_size_px, object_scale=config.object_scale,
                 object_px=(bgr.shape[1], bgr.shape[0]), entry=config.entry)


def _object(config: VideoConfig) -> tuple[np.ndarray, np.ndarray]:
    """The object's picture (BGR, alpha) at full resolution, as ``config`` says."""
    assets = scene.load_assets()
    palette = None
    if config.room.skin_lightness != 1.0 or config.room.skin_warmth != 0.0:
        palette = scene.tone_skin(assets.skin_palette, config.room.skin_lightness,
                                  config.room.skin_warmth)
    return scene.object_picture(config.object_kind, config.object_turn_deg,
                                config.object_aspect, config.object_seed,
                                "brown-mug" in config.scene_distractors, assets, palette)


def truth_path(video_path: str | os.PathLike[str]) -> Path:
    """Where a video's truth lives: ``s03_pick-and-lift_side_t1.truth.json``."""
    return Path(video_path).with_suffix(".truth.json")


def object_template(config: VideoConfig = VideoConfig()) -> np.ndarray:
    """The object's image SIFT must find, BGR uint8 (the ``--object`` template).

    It is the object's picture at full resolution (the cup photograph crop or
    a box's print), coloured and shaped as ``config`` says (after
    :func:`draw_scene`: a drawn look's own object).
    """
    return _object(config)[0].copy()


def template_path(video_path: str | os.PathLike[str]) -> Path:
    """Where a video of a drawn look keeps its own object's template:
    ``s03_pick-and-lift_side_t1.object.png``."""
    return Path(video_path).with_suffix(".object.png")


def render_video(path: str | os.PathLike[str], motion: VideoMotion | np.ndarray,
                 config: VideoConfig = VideoConfig(),
                 rng: np.random.Generator | None = None) -> VideoTruth:
    """Render ``motion`` to a video file and return its ground truth.

    Parameters
    ----------
    path : path-like
        The video to write (``.mp4`` for ``mp4v``); written atomically.
    motion : VideoMotion or ndarray, shape (n, 2), px
        The movement (see :func:`datasets._video_motion.plan_motion`), or a
        bare palm-centre path - then the cup stays put and is never grasped.
        Its ``other_hand``, when planned, is drawn too (under the acting arm).
    config : VideoConfig
    rng : numpy Generator, optional
        Source of texture, noise and shake (seeded 0 when omitted).

    Returns
    -------
    VideoTruth
        The truth (not yet saved; see :meth:`VideoTruth.save`).

    Raises
    ------
    OSError
        OpenCV could not write the video, or the written file does not read back.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    if not isinstance(motion, VideoMotion):
        motion = VideoMotion.from_hand_path(np.asarray(motion, np.float64), stage(config))
    distractors = config.scene_distractors
    assets = scene.load_assets()
    room = config.room
    palette = scene.tone_skin(assets.skin_palette, room.skin_lightness, room.skin_warmth)
    texture = scene.skin_texture(palette, 128, rng)
    props = scene.Props(
        width=config.width, height=config.height, table_y=config.table_y,
        head_scale=config.head_scale, hand_size_px=config.hand_size_px,
        arm_width_px=config.arm_width_px, sleeve_bgr=config.sleeve_bgr,
        distractors=distractors, second_hand_place=config.second_hand_place,
        rest_xy=(float(motion.hand_xy[0, 0]), float(motion.hand_xy[0, 1])),
        cup_xy=(float(motion.cup_xy[0, 0]), float(motion.cup_xy[0, 1])))
    if config.clutter:
        # where the hand rests: the first frame in view that it holds still
        # (a hand entering from off-frame starts outside)
        xy = motion.hand_xy
        inside = np.all((xy >= 0) & (xy < (config.width, config.height)), axis=1)
        rests = np.flatnonzero(inside[:-1] & np.all(xy[1:] == xy[:-1], axis=1))
        rest = xy[rests[0]] if len(rests) else xy[0]
        half = np.array(_object(config)[0].shape[1::-1], float) * config.object_scale / 2
        props = replace(props, clutter=config.clutter, clutter_seed=config.clutter_seed,
                        rest_xy=(float(rest[0]), float(rest[1])),
                        cup_half_px=(float(half[0]), float(half[1])))
    still, face_box = scene.static_layer(props, rng, assets, texture, room)
    picture, picture_alpha = _object(config)
    cup = cv2.resize(picture, None, fx=config.object_scale, fy=config.object_scale,
                     interpolation=cv2.INTER_AREA)
    cup_alpha = cv2.resize(picture_alpha, (cup.shape[1], cup.shape[0]))
    template_h, template_w = picture.shape[:2]
    unit = np.array([[0, 0], [template_w, 0], [template_w, template_h], [0, template_h]], float)
    # Template corners in the frame, in the pixel-centre convention SIFT uses:
    # template coordinate X lands on patch pixel (X + 0.5) * scale - 0.5.
    corners_local = (unit + 0.5) * config.object_scale - 0.5
    half_patch = np.array([cup.shape[1], cup.shape[0]]) / 2.0
    n, h, w = motion.frames, config.height, config.width
    noise = np.round(rng.normal(0.0, config.noise_sigma, (4, h + 16, w + 16, 3))).astype(np.int16)
    shake = rng.uniform(-SHAKE_PX, SHAKE_PX, (n, 2))
    t = np.arange(n) / config.fps
    gain = 1.0 + LIGHTING_DRIFT * np.sin(2 * np.pi * t / LIGHTING_PERIOD_S
                                         + rng.uniform(0, 2 * np.pi))
    if config.exposure_change and motion.grasp_frame > 0:
        # auto-exposure follows the arm coming in: a smooth step over the reach
        u = np.clip(np.arange(n) / max(motion.grasp_frame, 1), 0.0, 1.0)
        gain = gain * (1.0 + config.exposure_change * u * u * (3 - 2 * u))
    # white balance: each channel's gain wanders on its own slow period
    periods = rng.uniform(3.0, 7.0, 3)
    phases = rng.uniform(0, 2 * np.pi, 3)
    balance = 1.0 + config.white_balance_drift * np.sin(
        2 * np.pi * t[:, None] / periods + phases)
    hand_center = np.zeros((n, 2))
    palm_center = motion.hand_xy + shake
    hand_box = np.zeros((n, 4))
    corners = np.zeros((n, 4, 2))
    jpeg = [cv2.IMWRITE_JPEG_QUALITY, int(config.jpeg_quality)]
    light = np.asarray(config.light_bgr, np.float64)
    bare = texture if "bare-forearm" in distractors else None
    other = motion.other_hand
    target = Path(path)
    with atomic_path(target) as tmp:
        tmp_name = ffmpeg_name(tmp)
        writer = cv2.VideoWriter(tmp_name, cv2.VideoWriter.fourcc(*config.codec), config.fps,
                                 (w, h))
        if not writer.isOpened():
            raise OSError(f"{target}: OpenCV cannot write {config.codec!r} video")
        for i in range(n):
            frame = still.copy()
            top_left = np.round(motion.cup_xy[i] - half_patch).astype(int)
            scene.blend(frame, cup, cup_alpha, int(top_left[0]), int(top_left[1]))
            if other is not None:
                scene.draw_hand(frame, scene.HandPose(
                    x=float(other.hand_xy[i, 0]), y=float(other.hand_xy[i, 1]),
                    angle=float(other.hand_angle[i]), opening=other.opening),
                    other.elbow_xy, config.hand_size_px, config.arm_width_px,
                    config.sleeve_bgr, texture)
            # the fingers come together as the hand closes on the object
            closing = (float(motion.opening[i]) - GRIP_OPENING) / (1.0 - GRIP_OPENING)
            pose = scene.HandPose(x=float(motion.hand_xy[i, 0]), y=float(motion.hand_xy[i, 1]),
                                  angle=float(motion.hand_angle[i]),
                                  opening=float(motion.opening[i]),
                                  spread=config.finger_spread * max(0.0, closing))
            along = np.array([np.cos(pose.angle), np.sin(pose.angle)])
            wrist = motion.hand_xy[i] - along * config.hand_size_px * 0.9
            scene.draw_arm(frame, wrist, motion.elbow_xy, config.arm_width_px, config.sleeve_bgr,
                           bare, BARE_FRACTION)
            mask = scene.hand_mask((h, w), pose, config.hand_size_px)
            scene.paint_skin(frame, mask, texture, config.hand_size_px * 0.4)
            dx, dy = shake[i]
            moments = cv2.moments(mask, binaryImage=True)
            if moments["m00"] > 0:
                hand_center[i] = (moments["m10"] / moments["m00"] + dx,
                                  moments["m01"] / moments["m00"] + dy)
                bx, by, bw, bh = cv2.boundingRect(mask)
                hand_box[i] = (bx + dx, by + dy, bw, bh)
            else:
                hand_center[i] = hand_box[i] = palm_center[i] = np.nan
            corners[i] = corners_local + top_left + shake[i]
            frame = cv2.warpAffine(frame, np.array([[1, 0, dx], [0, 1, dy]], np.float64), (w, h),
                                   borderMode=cv2.BORDER_REFLECT)
            if config.blur_sigma > 0:
                frame = cv2.GaussianBlur(frame, (0, 0), config.blur_sigma)
            ox, oy = rng.integers(0, 16, 2)
            frame = cv2.transform(frame, np.diag(gain[i] * balance[i] * light))
            frame = cv2.add(frame, noise[i % 4, oy:oy + h, ox:ox + w], dtype=cv2.CV_8U)
            if config.mirror:
                frame = cv2.flip(frame, 1)
            _, encoded = cv2.imencode(".jpg", frame, jpeg)
            writer.write(cv2.imdecode(encoded, cv2.IMREAD_COLOR))  # type: ignore[arg-type]
        writer.release()
        capture = cv2.VideoCapture(tmp_name)
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        capture.release()
        if count != n:
            raise OSError(f"{target}: wrote {n} frames but OpenCV reads back {count}")
    if config.mirror:
        # pixel x lands on w - 1 - x; the template's corners swap left for right
        hand_center[:, 0] = w - 1 - hand_center[:, 0]
        palm_center[:, 0] = w - 1 - palm_center[:, 0]
        hand_box[:, 0] = w - hand_box[:, 0] - hand_box[:, 2]
        corners[..., 0] = w - 1 - corners[..., 0]
        corners = corners[:, [1, 0, 3, 2]]
        face_box = np.array([w - face_box[0] - face_box[2], *face_box[1:]])
    return VideoTruth(
        hand_center=hand_center, hand_box=hand_box, object_corners=corners,
        object_center=corners.mean(axis=1), palm_center=palm_center,
        grasp_frame=motion.grasp_frame,
        release_frame=motion.release_frame, face_box=face_box, task=motion.task,
        grasp=motion.grasp, subject=motion.subject, trial=motion.trial, fps=config.fps,
        variant=config.variant,
        face_source="astronaut",
        distractors=distractors, mirrored=config.mirror,
        object_kind=config.object_kind, skin_lightness=room.skin_lightness,
    )


def simulate_video(path: str | os.PathLike[str], task: str, grasp: str, subject_index: int,
                   trial: int, seed: int, config: VideoConfig = VideoConfig()) -> VideoTruth:
    """Plan one trial's movement, render it to ``path`` and save its truth beside it.

    The subject's style (speed, rest position, curve) depends on
    ``(seed, subject_index)`` only; ``trial`` adds jitter.

    Raises
    ------
    ValueError
        ``task`` or ``grasp`` is not a known label.
    """
    if task not in TASKS:
        raise ValueError(f"task: expected one of {', '.join(TASKS)}, got {task!r}")
    if grasp not in GRASPS:
        raise ValueError(f"grasp: expected one of {', '.join(GRASPS)}, got {grasp!r}")
    rng = np.random.default_rng([seed, subject_index, trial, TASKS.index(task),
                                 GRASPS.index(grasp), 7])
    config = draw_scene(config, np.random.default_rng([seed, subject_index, trial,
                                                       TASKS.index(task), GRASPS.index(grasp), 11]))
    motion = plan_motion(task, grasp, subject_index, trial, seed, config.motion, stage(config))
    if MOVING_HAND in config.scene_distractors:
        other = plan_other_hand(config.second_hand_move or OTHER_HAND_MOVES[0], motion,
                                stage(config), config.table_y,
                                np.random.default_rng([seed, subject_index, trial,
                                                       TASKS.index(task), GRASPS.index(grasp),
                                                       13]))
        motion = replace(motion, other_hand=other)
    truth = render_video(path, motion, config, rng)
    truth.save(truth_path(path))
    if config.look == "drawn":
        write_object_template(template_path(path), config)
    return truth


def write_object_template(path: str | os.PathLike[str],
                          config: VideoConfig = VideoConfig()) -> Path:
    """Write :func:`object_template` as a PNG, atomically; returns the path."""
    _, encoded = cv2.imencode(".png", object_template(config))
    with atomic_write(path, "wb") as handle:
        handle.write(encoded.tobytes())
    return Path(path)


def simulate_video_dataset(out_dir: str | os.PathLike[str], subjects: int, trials: int,
                           seed: int, variants: tuple[str, ...] = ("plain",),
                           config: VideoConfig = VideoConfig()) -> list[Path]:
    """Every task x grasp x trial for each subject and variant, plus ``object.png``.

    Videos are named ``s03_pick-and-lift_side_t1.mp4`` (variants other than
    ``plain`` add ``_<variant>``); each has a ``.truth.json`` beside it. With
    ``config.look == "drawn"`` every video has its own object, whose template
    is ``<video stem>.object.png`` (:func:`template_path`), and there is no
    ``object.png``.

    Returns
    -------
    list of Path
        The video files, in generation order (the template is not listed).
    """
    out = Path(out_dir)
    if config.look == "fixed":
        write_object_template(out / OBJECT_TEMPLATE, config)
    paths = []
    for variant, s, task, grasp, trial in _video_trials(subjects, trials, variants):
        variant_config = VideoConfig(**{**config.__dict__, "variant": variant})
        path = out / _video_name(variant, s, task, grasp, trial)
        simulate_video(path, task, grasp, s, trial, seed, variant_config)
        paths.append(path)
    return paths


def video_dataset_files(subjects: int, trials: int,
                        variants: tuple[str, ...] = ("plain",), look: str = "fixed") -> list[str]:
    """The names of every file :func:`simulate_video_dataset` writes into its folder:
    ``object.png``, then each video followed by its ``.truth.json`` (and, for
    a drawn look, its ``.object.png`` instead of the shared one)."""
    names = [OBJECT_TEMPLATE] if look == "fixed" else []
    for trial_key in _video_trials(subjects, trials, variants):
        video = _video_name(*trial_key)
        names += [video, truth_path(video).name]
        if look == "drawn":
            names.append(template_path(video).name)
    return names


def _video_trials(subjects: int, trials: int,
                  variants: tuple[str, ...]) -> list[tuple[str, int, str, str, int]]:
    return [(variant, s, task, grasp, trial) for variant in variants
            for s in range(1, subjects + 1) for task in TASKS for grasp in GRASPS
            for trial in range(1, trials + 1)]


def _video_name(variant: str, subject: int, task: str, grasp: str, trial: int) -> str:
    suffix = "" if variant == "plain" else f"_{variant}"
    return f"s{subject:02d}_{task}_{grasp}_t{trial}{suffix}.mp4"
