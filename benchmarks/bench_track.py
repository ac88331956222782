"""Camera path speed and accuracy on simulated webcam videos (002).

Renders labelled 640 x 480, 30 fps trials with :mod:`datasets.synthetic_video`
(every variant), then in the same run:

* speed: :func:`tracking.video.track_video` (skin from the face, SIFT object,
  CAMShift + Holt) against decoding the same file with ``cv2.VideoCapture``
  alone, the two alternated, best of 5 each; the ratio of wall times should
  stay <= 3.0 (the CPU-time ratio, all threads, is shown beside it);
* accuracy against the videos' truth, per variant (plain, each distractor
  alone, ``hard``, ``webcam`` and ``combined`` scenes drawn per video by
  :func:`datasets.synthetic_video.draw_scene`; and ``moving-hand``, the
  other hand moving in view: reaching for something else, drifting, moving
  while the acting hand pauses at the object, crossing between the start and
  the object, three videos each; ``clutter``, static skin-hued wood,
  cardboard and warm posters at drawn places, half the time with the hand
  entering from off-frame: a frame without the hand in view is right when
  the track reports none; and ``open-hand``, fingers spread, half of them on
  a bare forearm, 12 videos; ``plain-object``, a single-colour mug, a wooden
  block or a skin-hued box with few SIFT keypoints, under webcam conditions,
  12 videos), every video with a look of
  its own (``look="drawn"``: its own cup or box, whose template the locator
  gets, skin tone, hand size, clothes, table, wall and light; the 56 videos
  before ``moving-hand`` also tabled by object and skin tone): precision@20 px of the hand
  centre on the median and on the worst video (against the palm's centre, the
  pose the hand is drawn at; in the last column against the centroid of the
  hand's skin, palm and fingers), the object centre's median
  error, the share of videos whose grasp frame is within +-6 frames, and how
  many found no grasp;
* Holt against Kalman one-step prediction on the truth hand tracks: each
  predictor's parameters fitted by minimum one-step MSE on half the videos and
  scored (RMS error, px) on the other half; cost per predict+update step, us.

* the user's command: ``prehension track VIDEO --object IMAGE --json`` as a
  whole process (start-up included) against a whole-process OpenCV decode of
  the same 16 s video, which should stay <= 3.0 (wall; the CPU-time ratio beside it);

Run as ``.venv/bin/python -m benchmarks.bench_track [process|speed|accuracy|predictors]
[--look fixed] [--seed N]`` (default all four, drawn looks, seed 21); prints
markdown tables.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import cv2
import numpy as np

from datasets._video_motion import OTHER_HAND_MOVES, MotionConfig
from datasets.synthetic_video import (
    CLUTTER,
    MOVING_HAND,
    OPEN_HAND,
    PLAIN_OBJECT,
    VideoConfig,
    VideoTruth,
    object_template,
    simulate_video,
    template_path,
)
from tracking.holt import HoltPredictor, fit_holt, one_step_predictions
from tracking.kalman import KalmanPredictor, fit_kalman
from tracking.video import TrackResult, track_video

SEED = 21
REPEATS = 3
SPEED_REPEATS = 5
PLAIN = [(s, task, grasp) for s in range(2) for task in ("pick-and-place", "pick-and-lift")
         for grasp in ("top", "side")]
SINGLE = [(variant, s, task, grasp) for variant in ("bare-forearm", "second-hand", "skin-box",
                                                  "brown-mug")
          for s, (task, grasp) in ((0, ("pick-and-lift", "top")), (1, ("pick-and-place", "side")))]
#: Scenes drawn per video: every task x grasp for three subjects, two trials
#: (``hard`` and ``combined`` one trial each).
DRAWN = [(variant, s, task, grasp, trial) for variant in ("hard", "webcam", "combined")
         for s in range(3) for task in ("pick-and-place", "pick-and-lift")
         for grasp in ("top", "side") for trial in (1, 2)
         if (s + trial) % 2 == 0 or variant == "webcam" and s == 2]
#: The other hand moving (after the 56 videos above, which it leaves as they
#: were): every task x grasp for three subjects, each move three times.
MOVING = [(s, task, grasp, OTHER_HAND_MOVES[(s + k) % len(OTHER_HAND_MOVES)])
          for s in range(3)
          for k, (task, grasp) in enumerate((t, g) for t in ("pick-and-place", "pick-and-lift")
                                            for g in ("top", "side"))]
#: Static skin-hued clutter and a hand that may enter from off-frame (after the
#: moving hand, which it leaves as it was): every task x grasp for three subjects.
CLUTTERED = [(s, task, grasp) for s in range(3) for task in ("pick-and-place", "pick-and-lift")
             for grasp in ("top", "side")]
#: An open hand, fingers spread (after the moving hand, which it leaves as it
#: was): every task x grasp for three subjects.
OPEN = [(s, task, grasp) for s in range(3) for task in ("pick-and-place", "pick-and-lift")
        for grasp in ("top", "side")]
#: A plain object (a single-colour mug, a wooden block, a skin-hued box: few
#: SIFT keypoints) under webcam conditions (after the open hand, which it
#: leaves as it was): every task x grasp for three subjects.
PLAIN_OBJECTS = [(s, task, grasp) for s in range(3) for task in ("pick-and-place", "pick-and-lift")
                 for grasp in ("top", "side")]


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    """Shortest wall time of ``repeats`` calls, s."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def alternated(
    first: Callable[[], object], second: Callable[[], object], repeats: int = SPEED_REPEATS
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Best wall and CPU time (s, all threads) of each, the two run in turn.

    Alternating keeps a change of machine load from favouring one side; CPU
    time shows the cost where a thread (decoding ahead) hides it from the wall.
    """
    best = [[float("inf")] * 2 for _ in range(2)]
    for _ in range(repeats):
        for side, fn in enumerate((first, second)):
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            best[side][0] = min(best[side][0], time.perf_counter() - wall)
            best[side][1] = min(best[side][1], time.process_time() - cpu)
    return (best[0][0], best[0][1]), (best[1][0], best[1][1])


def decode_only(path: Path) -> int:
    """Read every frame with OpenCV and nothing else; the frame count."""
    capture = cv2.VideoCapture(str(path))
    count = 0
    while capture.read()[0]:
        count += 1
    capture.release()
    return count


def precision_at(center: np.ndarray, truth: np.ndarray, px: float = 20.0) -> float:
    """The share of frames whose reported centre is within ``px`` of the truth.

    A frame without the hand in view (it has not come in yet) is right when
    the track reports no hand there, and wrong when it reports one.
    """
    error = np.hypot(*(center - truth).T)
    away = ~np.isfinite(truth).all(axis=1)
    none = ~np.isfinite(center).all(axis=1)
    return float(np.mean(np.where(away, none, np.nan_to_num(error, nan=np.inf) <= px)))


def scores(result: TrackResult, truth: VideoTruth) -> tuple[float, float, int | None, float]:
    """precision@20 px against the palm's centre, median object error px
    (inf: never found), grasp frame error, precision@20 px against the
    centroid of the hand's skin (the truth before the palm was)."""
    precision = precision_at(result.camera.center, truth.palm_center)
    obj = np.hypot(*(result.camera.object_center - truth.object_center).T)
    error = float(np.nanmedian(obj)) if np.isfinite(obj).any() else float("inf")
    grasp = None if result.grasp_frame is None else result.grasp_frame - truth.grasp_frame
    return precision, error, grasp, precision_at(result.camera.center, truth.hand_center)


def template_for(path: Path, truth: VideoTruth) -> np.ndarray:
    """The ``--object`` picture a user would take of this video's object (never
    mirrored): its own, written beside a video of a drawn look."""
    own = template_path(path)
    if own.is_file():
        return cv2.imread(str(own))
    return object_template(VideoConfig(distractors=truth.distractors))


def render_accuracy_videos(folder: Path, look: str = "drawn",
                           seed: int = SEED) -> list[tuple[str, Path, VideoTruth]]:
    """Every video the accuracy table scores, rendered into ``folder`` (``seed``
    draws the scenes and looks: another seed is another 56 videos of the same
    layouts)."""
    videos: list[tuple[str, Path, VideoTruth]] = []
    for subject, task, grasp in PLAIN:
        path = folder / f"plain_{subject}_{task}_{grasp}.mp4"
        videos.append(("plain", path, simulate_video(path, task, grasp, subject, 1, seed,
                                                     VideoConfig(look=look))))
    for variant, subject, task, grasp in SINGLE:
        path = folder / f"{variant}_{subject}.mp4"
        truth = simulate_video(path, task, grasp, subject, 1, seed,
                               VideoConfig(variant=variant, look=look))
        videos.append((variant, path, truth))
    for variant, subject, task, grasp, trial in DRAWN:
        path = folder / f"{variant}_{subject}_{task}_{grasp}_{trial}.mp4"
        truth = simulate_video(path, task, grasp, subject, trial, seed,
                               VideoConfig(variant=variant, look=look))
        videos.append((variant, path, truth))
    for subject, task, grasp, move in MOVING:
        path = folder / f"{MOVING_HAND}_{subject}_{task}_{grasp}_{move}.mp4"
        truth = simulate_video(path, task, grasp, subject, 1, seed,
                               VideoConfig(variant=MOVING_HAND, look=look,
                                           second_hand_move=move))
        videos.append((MOVING_HAND, path, truth))
    for subject, task, grasp in CLUTTERED:
        path = folder / f"{CLUTTER}_{subject}_{task}_{grasp}.mp4"
        truth = simulate_video(path, task, grasp, subject, 1, seed,
                               VideoConfig(variant=CLUTTER, look=look))
        videos.append((CLUTTER, path, truth))
    for subject, task, grasp in OPEN:
        path = folder / f"{OPEN_HAND}_{subject}_{task}_{grasp}.mp4"
        truth = simulate_video(path, task, grasp, subject, 1, seed,
                               VideoConfig(variant=OPEN_HAND, look=look))
        videos.append((OPEN_HAND, path, truth))
    for subject, task, grasp in PLAIN_OBJECTS:
        path = folder / f"{PLAIN_OBJECT}_{subject}_{task}_{grasp}.mp4"
        truth = simulate_video(path, task, grasp, subject, 1, seed,
                               VideoConfig(variant=PLAIN_OBJECT, look=look))
        videos.append((PLAIN_OBJECT, path, truth))
    return videos


def look_group(truth: VideoTruth) -> tuple[str, str]:
    """The video's object and skin tone, for the table by look."""
    return (f"object {truth.object_kind}",
            "skin darker (x0.55-0.8)" if truth.skin_lightness < 0.8 else "skin lighter (x0.8-1.1)")


def accuracy(videos: list[tuple[str, Path, VideoTruth]]) -> None:
    """The per-variant accuracy table (markdown) of the camera path on ``videos``."""
    print("| variant | videos | precision@20 median | precision@20 worst "
          "| object error px (median) | objects never found | grasp within +-6 "
          "| grasp null | grasp errors | against the skin's centroid: median / worst |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    by_variant: dict[str, list[tuple[float, float, int | None, float]]] = {}
    by_look: dict[str, list[tuple[float, float, int | None, float]]] = {}
    for variant, path, truth in videos:
        result = track_video(path, template_bgr=template_for(path, truth))
        score = scores(result, truth)
        by_variant.setdefault(variant, []).append(score)
        if variant in (MOVING_HAND, CLUTTER, OPEN_HAND, PLAIN_OBJECT):
            continue  # the table by look stays that of the 56 videos before them
        for group in look_group(truth):
            by_look.setdefault(group, []).append(score)
    rows_of = list(by_variant.items()) + [("", [])] + sorted(by_look.items())
    for variant, rows in rows_of:
        if not rows:
            print("| **every variant, by look** | | | | | | | | | |")
            continue
        precision = [r[0] for r in rows]
        found = [r[1] for r in rows if np.isfinite(r[1])]
        obj = f"{np.median(found):.2f}" if found else "-"
        grasps = [r[2] for r in rows]
        within = np.mean([g is not None and abs(g) <= 6 for g in grasps])
        nulls = sum(g is None for g in grasps)
        centroid = [r[3] for r in rows]
        print(f"| {variant} | {len(rows)} | {np.median(precision):.3f} | {min(precision):.3f} "
              f"| {obj} | {len(rows) - len(found)} | {within:.2f} | {nulls} "
              f"| {grasps} | {np.median(centroid):.3f} / {min(centroid):.3f} |", flush=True)


def per_step_us(make: Callable[[], HoltPredictor | KalmanPredictor], track: np.ndarray) -> float:
    """Cost of one predict() + update(z), microseconds (best of 3)."""
    def run() -> None:
        predictor = make()
        predictor.update(track[0])
        for z in track[1:]:
            predictor.predict()
            predictor.update(z)
    return best_of(run) / max(len(track) - 1, 1) * 1e6


def rms(series: np.ndarray, predictions: np.ndarray) -> float:
    ok = np.isfinite(predictions).all(axis=1)
    return float(np.sqrt(np.mean(np.sum((series[ok] - predictions[ok]) ** 2, axis=1))))


def speed(folder: Path, plain: Path) -> None:
    """``track_video`` against decoding the same file, in-process."""
    # a nominal trial (~3.5 s) and a slow one (3x the durations, ~10 s), since
    # face search and the first whole-frame SIFT are paid once per video
    slow = MotionConfig(**{k: 3 * v for k, v in vars(MotionConfig()).items()
                           if k.endswith("_s")})
    long_path = folder / "plain_long.mp4"
    simulate_video(long_path, "pick-and-lift", "top", 0, 1, SEED, VideoConfig(motion=slow))
    template = object_template()
    print("| video (640x480) | frames | decode fps | track fps | ratio (<= 3.0) "
          "| CPU ratio | load (1 min) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for path in (plain, long_path):
        frames = decode_only(path)
        decode, track = alternated(partial(decode_only, path),
                                   partial(track_video, path, template_bgr=template))
        # the machine may be shared: the wall ratio depends on free cores
        # (decoding ahead overlaps tracking), the CPU ratio much less
        print(f"| {path.name} | {frames} | {frames / decode[0]:.0f} | "
              f"{frames / track[0]:.0f} | {track[0] / decode[0]:.2f} "
              f"| {track[1] / decode[1]:.2f} | {os.getloadavg()[0]:.2f} |")


def whole_process(folder: Path) -> None:
    """``prehension track`` as a whole process against a whole-process OpenCV decode.

    A 16 s pick-and-place (every phase 4x its nominal duration), 640 x 480 at
    30 fps: the user's command, start-up included, against ``python -c`` that
    imports cv2 and reads every frame of the same file; best of 5 each,
    alternated; wall and CPU time (user + system of the child process).
    """
    slow = MotionConfig(**{k: 4 * v for k, v in vars(MotionConfig()).items()
                           if k.endswith("_s")})
    video = folder / "plain_16s.mp4"
    truth = simulate_video(video, "pick-and-place", "top", 0, 1, SEED, VideoConfig(motion=slow))
    template = folder / "cup.png"
    cv2.imwrite(str(template), object_template())
    script = Path(sys.executable).with_name("prehension")
    track = [str(script), "track", str(video), "--object", str(template), "--json"]
    decode = [sys.executable, "-c", "import cv2, sys\ncap = cv2.VideoCapture(sys.argv[1])\n"
              "while cap.read()[0]:\n    pass", str(video)]

    # both as an installed program runs: with its modules' bytecode cached
    # (here outside the tree; PYTHONDONTWRITEBYTECODE would recompile the
    # project's modules on every run, 0.1 s that no user pays twice)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(folder / "pycache")

    def run(command: list[str]) -> tuple[float, float]:
        """Wall and CPU time (user + system, the child process), s."""
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=env)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)

    run(decode), run(track)  # the bytecode written once
    best = {name: [float("inf"), float("inf")] for name in ("track", "decode")}
    for _ in range(5):
        for name, command in (("decode", decode), ("track", track)):
            wall, cpu = run(command)
            best[name] = [min(best[name][0], wall), min(best[name][1], cpu)]
    # on a shared machine the CPU ratio (what each process itself spent) is
    # less disturbed by other jobs than the wall ratio
    print("| video | frames | decode process s | track process s | ratio (<= 3.0) "
          "| CPU ratio | load (1 min) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print(f"| {video.name} | {truth.frames} | {best['decode'][0]:.2f} | {best['track'][0]:.2f} "
          f"| {best['track'][0] / best['decode'][0]:.2f} "
          f"| {best['track'][1] / best['decode'][1]:.2f} | {os.getloadavg()[0]:.2f} |")


def predictors(videos: list[tuple[str, Path, VideoTruth]]) -> None:
    """Holt against Kalman on the truth tracks: fit on even videos, score on odd ones."""
    tracks = [t.hand_center for _, _, t in videos]
    train, test = tracks[0::2], tracks[1::2]
    alpha, beta, _ = fit_holt(train)
    q, r, _ = fit_kalman(train)
    holt_rms = np.mean([rms(s, one_step_predictions(s, HoltPredictor(alpha, beta))) for s in test])
    kalman_rms = np.mean([rms(s, one_step_predictions(s, KalmanPredictor(q, r))) for s in test])
    holt_us = np.mean([per_step_us(lambda: HoltPredictor(alpha, beta), s) for s in test])
    kalman_us = np.mean([per_step_us(lambda: KalmanPredictor(q, r), s) for s in test])
    print("| predictor | fitted parameters | one-step RMS error px | us/step |")
    print("| --- | --- | --- | --- |")
    print(f"| Holt | alpha={alpha:.2f} beta={beta:.2f} | {holt_rms:.2f} | {holt_us:.1f} |")
    print(f"| Kalman CV | q={q:.3g} r={r:.3g} | {kalman_rms:.2f} | {kalman_us:.1f} |")


def main(parts: tuple[str, ...] = ("process", "speed", "accuracy", "predictors"),
         look: str = "drawn", seed: int = SEED) -> None:
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        if "process" in parts:
            whole_process(folder)
            print()
        if not set(parts) - {"process"}:
            return
        videos = render_accuracy_videos(folder, look, seed)
        if "speed" in parts:
            speed(folder, videos[0][1])
            print()
        if "accuracy" in parts:
            accuracy(videos)
            print()
        if "predictors" in parts:
            predictors([v for v in videos
                        if v[0] not in ("hard", "webcam", MOVING_HAND, CLUTTER, OPEN_HAND,
                                        PLAIN_OBJECT)])


if __name__ == "__main__":
    args = sys.argv[1:]
    def option(name: str) -> str | None:
        if name not in args:
            return None
        at = args.index(name)
        if at + 1 >= len(args):
            sys.exit(f"bench_track: {name} needs a value")
        value = args[at + 1]
        del args[at : at + 2]
        return value

    chosen = option("--look") or "drawn"
    given = option("--seed")
    if given is not None and not given.isdigit():
        sys.exit(f"bench_track: --seed expects a whole number, got {given!r}")
    seed = SEED if given is None else int(given)
    main(tuple(args) or ("process", "speed", "accuracy", "predictors"), chosen, seed)
