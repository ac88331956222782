"""The reported palm centre on real hand photographs (issue 8).

The project's simulator and the independent checks draw their hands; this
benchmark moves *photographed* hands through short clips and scores the
tracker's reported hand position against a palm centre taken from landmark
truth.

Data (``tests/data/real_hands/``, see its README): 15 real hands cut from
the test data of ``tensorflow/tfjs-models`` (Apache-2.0): 13 frames of
``asl_hand.25fps.mp4`` (fist and finger-spelling poses on a long bare
forearm) and the two spread hands of ``hands.jpg``, each with the 21
MediaPipe Hands landmarks that repository tests against (a model's output,
checked there to 12-22 px, not a hand annotation). The palm centre is the
midpoint of the wrist (landmark 0) and the mean of the four finger bases
(5, 9, 13, 17): the middle of the palm between the wrist crease and the
knuckles, where the simulator and the independent checks put their
``palm`` truth (the centre of the drawn palm). The mean of the five points
(0, 5, 9, 13, 17), which lies 0.3 palm lengths towards the knuckles, is
printed beside it.

Each hand is scaled so its length (2.2 times wrist to middle knuckle) is
60, 90 or 120 px and moved through a 40-frame 640 x 480 clip (a rest, a
reach, a hold; turned up to 35 degrees and swaying), composited onto a
plain grey table: on a **sleeve** (the skin cut a quarter palm length below
the wrist, a dark sleeve to the frame edge), on its **bare** forearm as
photographed (about one hand length of skin, ending like a short sleeve),
or at the **edge** (the bare forearm leaving the frame at its side or
bottom, the hand within 0.75 of its length of that edge). The skin model is
fitted on the hand's own pixels (``track --skin``); the priors are the
defaults with the prior face as wide as 1/1.3 of the hand's length (a
person's face at the hand's distance; ``--prior default`` keeps the 76 px
face, whose 106 px mean hand is larger than most of these hands). The clips
are rendered in memory and tracked with :class:`tracking.frame_tracker.FrameTracker`
(the code ``prehension track`` runs), frame by frame, and the confirmed
tracks scored.

Printed per group: precision@20 px of the reported position (median and
worst clip), the share of frames whose window centre is within 30 px (the
track is on the hand), the median error of the reported position and of
the window's centre (px and hand lengths), and how often the palm follower
read the palm (:attr:`tracking.palm.PalmFollower.read`).

Run: ``.venv/bin/python -m benchmarks.bench_palm [--prior face|default]``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.constraints import KinematicConstraints
from perception.skin import SkinModel
from tracking.frame_tracker import FrameTracker, TrackConfig

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "real_hands"
WIDTH, HEIGHT = 640, 480
#: Hand lengths (px): 2.2 x wrist -> middle knuckle, about wrist to middle fingertip.
LENGTHS = (60, 90, 120)
ARMS = ("sleeve", "bare", "edge")
#: Frames: at rest, reaching, holding.
REST, REACH, HOLD = 6, 24, 10
FINGER_BASES = [5, 9, 13, 17]


@dataclass(frozen=True)
class RealHand:
    """One photographed hand: BGR crop, 0/255 mask, 21 landmarks (px in the crop)."""

    name: str
    image: np.ndarray
    mask: np.ndarray
    landmarks: np.ndarray


def palm_centre(landmarks: np.ndarray) -> np.ndarray:
    """Midpoint of the wrist and the mean of the four finger bases, px."""
    return 0.5 * (landmarks[0] + landmarks[FINGER_BASES].mean(axis=0))


def palm_mean5(landmarks: np.ndarray) -> np.ndarray:
    """Mean of the wrist and the four finger bases, px."""
    return landmarks[[0, *FINGER_BASES]].mean(axis=0)


def load_hands(folder: Path = DATA) -> list[RealHand]:
    """The shipped real hands, in name order."""
    marks = json.loads((folder / "landmarks.json").read_text())
    hands = []
    for name in sorted(marks):
        image = cv2.imread(str(folder / f"{name}.jpg"))
        mask = cv2.imread(str(folder / f"{name}.mask.png"), cv2.IMREAD_GRAYSCALE)
        hands.append(RealHand(name, image, mask, np.array(marks[name], float)))
    return hands


def _min_jerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + (b - a) * (10 * t**3 - 15 * t**4 + 6 * t**5)


def _table(rng: np.random.Generator) -> np.ndarray:
    base = np.array([[120, 125, 130], [95, 110, 120], [140, 135, 125], [70, 80, 95]][
        int(rng.integers(4))], float)
    rows = np.linspace(0.85, 1.15, HEIGHT)[:, None, None]
    image = base[None, None] * rows + rng.normal(0, 6, (HEIGHT, WIDTH, 3))
    image[int(rng.integers(150, 250)):] *= 0.8  # the table's edge
    return cv2.GaussianBlur(np.clip(image, 0, 255).astype(np.uint8), (3, 3), 0)


Clip = tuple[list[np.ndarray], list[np.ndarray | None], list[np.ndarray | None], np.ndarray]


def render(hand: RealHand, length: float, arm: str, rng: np.random.Generator) -> Clip:
    """A clip of ``hand``: frames, palm truth per frame (None off-frame), the
    five-point mean per frame, and the hand's skin pixels of frame 0 (the
    ``--skin`` sample, BGR with black elsewhere)."""
    lm = hand.landmarks
    axis = float(np.linalg.norm(lm[9] - lm[0]))
    scale = length / (2.2 * axis)
    image = cv2.resize(hand.image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    mask = cv2.resize(hand.mask, (image.shape[1], image.shape[0]), interpolation=cv2.INTER_AREA)
    lm = lm * scale
    axis *= scale
    up = (lm[9] - lm[0]) / axis  # wrist -> middle knuckle
    if arm == "sleeve":
        ys, xs = np.mgrid[0 : mask.shape[0], 0 : mask.shape[1]]
        along = (xs - lm[0][0]) * up[0] + (ys - lm[0][1]) * up[1]
        mask = (mask * (along >= -0.25 * axis)).astype(np.uint8)
    palm = palm_centre(lm)
    side = ("bottom", "left", "right")[int(rng.integers(3))] if arm == "edge" else "bottom"
    tilt = float(rng.uniform(-35, 35))
    # turn the hand so its fingers point away from the side its arm comes from
    heading = {"bottom": -90.0, "left": 0.0, "right": 180.0}[side] + tilt
    turn = heading - float(np.degrees(np.arctan2(up[1], up[0])))
    if arm == "edge":
        margin = 0.75 * length
        sign = 1 if rng.random() < 0.5 else -1
        if side == "bottom":
            a = np.array([rng.uniform(150, 490), HEIGHT - margin])
            b = np.array([np.clip(a[0] + sign * rng.uniform(130, 200), 60, WIDTH - 60), a[1]])
        else:
            x = margin if side == "left" else WIDTH - margin
            a = np.array([x, rng.uniform(140, 340)])
            b = np.array([x, np.clip(a[1] + sign * rng.uniform(110, 150), 60, HEIGHT - 60)])
    else:
        a = np.array([rng.uniform(200, 440), HEIGHT - length - 20])
        b = np.array([rng.uniform(180, 460), rng.uniform(150, 260)])
    path = np.concatenate([np.repeat(a[None], REST, 0), _min_jerk(a, b, REACH),
                           np.repeat(b[None], HOLD, 0)])
    table = _table(rng)
    sleeve = np.array([[60, 40, 30], [35, 35, 35], [90, 90, 90], [30, 60, 30]][
        int(rng.integers(4))], np.float32)
    frames: list[np.ndarray] = []
    truth: list[np.ndarray | None] = []
    mean5: list[np.ndarray | None] = []
    sample = None
    for k, where in enumerate(path):
        angle = turn + 4.0 * np.sin(k / 9.0)
        m = cv2.getRotationMatrix2D((float(palm[0]), float(palm[1])), -angle, 1.0)
        m[:, 2] += where - palm
        skin = cv2.warpAffine(image, m, (WIDTH, HEIGHT), flags=cv2.INTER_LINEAR)
        alpha = cv2.warpAffine(mask, m, (WIDTH, HEIGHT), flags=cv2.INTER_LINEAR)
        alpha = alpha.astype(np.float32)[..., None] / 255.0
        frame = table.astype(np.float32)
        if arm == "sleeve":
            w = (m[:, :2] @ lm.T).T + m[:, 2]
            d = (w[9] - w[0]) / np.linalg.norm(w[9] - w[0])
            n = np.array([-d[1], d[0]])
            half = 0.55 * float(np.linalg.norm(w[5] - w[17])) + 2
            c0 = w[0] - d * 0.2 * np.linalg.norm(w[9] - w[0])
            c1 = c0 - d * 900
            poly = np.array([c0 + n * half, c0 - n * half,
                             c1 - n * half * 1.3, c1 + n * half * 1.3])
            cloth = np.zeros((HEIGHT, WIDTH), np.uint8)
            cv2.fillConvexPoly(cloth, poly.astype(np.int32), 255)
            frame[cloth > 0] = sleeve
        frame = frame * (1 - alpha) + skin.astype(np.float32) * alpha
        frame += rng.normal(0, 2.5, frame.shape).astype(np.float32)
        frame = np.clip(frame, 0, 255).astype(np.uint8)
        frames.append(frame)
        p = m[:, :2] @ palm + m[:, 2]
        q = m[:, :2] @ palm_mean5(lm) + m[:, 2]
        inside = 0 <= p[0] < WIDTH and 0 <= p[1] < HEIGHT
        truth.append(p if inside else None)
        mean5.append(q if inside else None)
        if sample is None:
            own = cv2.erode((alpha[..., 0] > 0.8).astype(np.uint8), np.ones((3, 3), np.uint8))
            sample = frame * own[..., None]
    assert sample is not None
    return frames, truth, mean5, sample


@dataclass
class ClipScore:
    name: str
    family: str
    arm: str
    length: float
    errors: np.ndarray  # reported position to the palm, px (inf: no hand reported)
    window_errors: np.ndarray  # window centre to the palm, px
    mean5_errors: np.ndarray  # reported position to the five-point mean, px
    read: float  # share of tracked frames whose palm was read from the map


def track_clip(frames: list[np.ndarray], sample: np.ndarray, length: float,
               prior: str) -> tuple[list, list[bool]]:
    """The confirmed tracks of a clip, and per frame whether the palm was read."""
    skin = SkinModel().fit_image(sample, (sample.max(axis=2) > 0).astype(np.uint8))
    constraints = KinematicConstraints.default()
    if prior == "face":
        constraints.face_width_mean_ = length / 1.3 / WIDTH
    loop = FrameTracker(TrackConfig(), skin, constraints, None, (WIDTH, HEIGHT), 30.0,
                        "clip", None, background=frames[0])
    read = []
    for index, frame in enumerate(frames):
        loop.track(index, frame)
        read.append(bool(loop.palm.read))
    return loop.finish(), read


def score_clip(hand: RealHand, length: float, arm: str, rng: np.random.Generator,
               prior: str) -> ClipScore:
    frames, truth, mean5, sample = render(hand, length, arm, rng)
    tracks, read = track_clip(frames, sample, length, prior)
    errors, window, five, reads = [], [], [], []
    for track, t, q, r in zip(tracks, truth, mean5, read, strict=True):
        if t is None or q is None:
            continue
        if track.hand is None or track.hand_center is None:
            errors.append(np.inf)
            window.append(np.inf)
            five.append(np.inf)
            continue
        x, y, w, h = track.hand
        errors.append(float(np.hypot(*(np.array(track.hand_center) - t))))
        five.append(float(np.hypot(*(np.array(track.hand_center) - q))))
        window.append(float(np.hypot(x + w / 2 - t[0], y + h / 2 - t[1])))
        reads.append(r)
    family = "open" if hand.name.startswith("hands") else "fist/ASL"
    return ClipScore(hand.name, family, arm, length, np.array(errors), np.array(window),
                     np.array(five), float(np.mean(reads)) if reads else 0.0)


def _row(label: str, clips: list[ClipScore]) -> str:
    p20 = np.array([float((c.errors <= 20).mean()) for c in clips])
    on = np.array([float((c.window_errors <= 30).mean()) for c in clips])
    med = np.array([float(np.median(c.errors)) for c in clips])
    rel = np.array([float(np.median(c.errors)) / c.length for c in clips])
    wmed = np.array([float(np.median(c.window_errors)) for c in clips])
    five = np.array([float(np.median(c.mean5_errors)) for c in clips])
    read = np.array([c.read for c in clips])
    return (f"| {label} | {len(clips)} | {np.median(p20):.3f} / {p20.min():.3f} | "
            f"{np.mean(p20):.3f} | {np.median(on):.3f} | {np.median(med):.1f} px "
            f"({np.median(rel):.2f}) | {np.median(wmed):.1f} px | {np.median(five):.1f} px | "
            f"{np.mean(read):.2f} |")


def accuracy(prior: str = "face") -> list[ClipScore]:
    """Track every hand at every length and arm; print the table."""
    rng = np.random.default_rng(8)
    clips = [score_clip(hand, length, arm, rng, prior)
             for hand in load_hands() for length in LENGTHS for arm in ARMS]
    print(f"Real hands (tests/data/real_hands, {len(load_hands())} hands x {len(LENGTHS)} "
          f"lengths x {len(ARMS)} arms, {REST + REACH + HOLD} frames each; priors: {prior})\n")
    print("| clips | n | p@20 median / worst | p@20 mean | window within 30 px, median | "
          "median error (hand lengths) | window centre's median error | "
          "error to the 5-point mean | palm read |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print(_row("all", clips))
    for family in ("fist/ASL", "open"):
        print(_row(family, [c for c in clips if c.family == family]))
    for arm in ARMS:
        print(_row(arm, [c for c in clips if c.arm == arm]))
    for length in LENGTHS:
        print(_row(f"length {length} px", [c for c in clips if c.length == length]))
    worst = sorted(clips, key=lambda c: float((c.errors <= 20).mean()))[:8]
    print("\nworst clips (p@20, median error px, window centre's): " + ", ".join(
        f"{c.name} {c.length:.0f} {c.arm} {float((c.errors <= 20).mean()):.2f} "
        f"{float(np.median(c.errors)):.1f} {float(np.median(c.window_errors)):.1f}"
        for c in worst))
    return clips


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    prior = args[args.index("--prior") + 1] if "--prior" in args else "face"
    if prior not in ("face", "default"):
        raise SystemExit("--prior: expected face or default")
    accuracy(prior)


if __name__ == "__main__":
    main()
