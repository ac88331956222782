"""Video -> trajectory on simulated webcam videos with ground truth.

Acceptance pinned with a margin on short, fast trials (the benchmark measures
the full-length ones): precision@20 px of the hand centre, object centre error,
grasp frame, and each hard variant of the simulator.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets._video_motion import MotionConfig, OtherHand, VideoMotion, _hold_then, plan_motion
from datasets.session import Phase
from datasets.synthetic_video import (
    VideoConfig,
    VideoTruth,
    object_template,
    render_video,
    simulate_video,
    stage,
    template_path,
)
from perception.constraints import KinematicConstraints
from perception.skin import NoFaceFound
from tasks.grasp_event import grasp_frame
from tracking.annotate import write_annotated
from tracking.errors import VideoError
from tracking.video import TrackConfig, TrackResult, track_video

#: About 2 s trials (half the nominal durations): fewer frames, faster hands.
SHORT = MotionConfig(still_s=0.2, reach_s=0.7, load_s=0.15, transport_s=0.5, lift_s=0.35,
                     hold_s=0.1, release_s=0.15, withdraw_s=0.4)

CASES = [
    ("plain", "pick-and-place", "top", 0),
    ("plain", "pick-and-lift", "side", 1),
    ("plain", "pick-and-place", "side", 2),
    ("bare-forearm", "pick-and-lift", "top", 3),
    ("second-hand", "pick-and-place", "side", 4),
    ("skin-box", "pick-and-lift", "side", 5),
    ("brown-mug", "pick-and-place", "top", 6),
    ("webcam", "pick-and-place", "side", 7),
    ("webcam", "pick-and-lift", "top", 8),
    ("hard", "pick-and-lift", "side", 9),
]


def precision_at(result: TrackResult, truth: VideoTruth, px: float = 20.0) -> float:
    error = np.hypot(*(result.camera.center - truth.palm_center).T)
    return float(np.mean(np.nan_to_num(error, nan=np.inf) <= px))


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> dict[str, tuple[Path, VideoTruth]]:
    folder = tmp_path_factory.mktemp("videos")
    out = {}
    for variant, task, grasp, subject in CASES:
        config = VideoConfig(variant=variant, motion=SHORT)
        path = folder / f"{variant}_{subject}.mp4"
        out[f"{variant}_{subject}"] = (path, simulate_video(path, task, grasp, subject, 1, 5,
                                                            config))
    return out


@pytest.fixture(scope="module")
def tracked(videos) -> dict[str, tuple[TrackResult, VideoTruth]]:
    out = {}
    for key, (path, truth) in videos.items():
        # the user photographs the cup as it is (never mirrored)
        template = object_template(VideoConfig(distractors=truth.distractors))
        out[key] = (track_video(path, template_bgr=template), truth)
    return out


def test_plain_videos_meet_acceptance(tracked) -> None:
    plain = [v for k, v in tracked.items() if k.startswith("plain")]
    precision = [precision_at(r, t) for r, t in plain]
    assert np.median(precision) >= 0.9, precision
    object_error = [
        np.nanmedian(np.hypot(*(r.camera.object_center - t.object_center).T)) for r, t in plain
    ]
    assert np.median(object_error) <= 8.0, object_error
    grasp_ok = [r.grasp_frame is not None and abs(r.grasp_frame - t.grasp_frame) <= 6
                for r, t in plain]
    assert np.mean(grasp_ok) >= 0.6, [(r.grasp_frame, t.grasp_frame) for r, t in plain]


@pytest.mark.parametrize("variant", ["bare-forearm", "second-hand", "skin-box", "brown-mug"])
def test_hard_variants_keep_the_hand(tracked, variant: str) -> None:
    (result, truth), = [v for k, v in tracked.items() if k.startswith(variant)]
    # against the palm (the window's centre before it: 0.52-0.79, brown-mug
    # 0.36); brown-mug 0.59: over the mug glazed near skin hue its own skin is
    # zeroed under the hand, and the window holds the fingers only
    assert precision_at(result, truth) >= (0.55 if variant == "brown-mug" else 0.8)


@pytest.mark.parametrize("variant", ["plain", "bare-forearm"])
def test_an_open_hand_is_reported_at_its_palm(tmp_path: Path, variant: str) -> None:
    # fingers spread while the hand reaches: the window's centre, reported
    # before, lies towards the fingers (0.79 and 0.52 of the frames within
    # 20 px of the palm on 5874d67); on a bare forearm the window is the
    # distal end's
    path = tmp_path / f"{variant}.mp4"
    truth = simulate_video(path, "pick-and-lift", "side", 2, 1, 5,
                           VideoConfig(variant=variant, motion=SHORT, finger_spread=0.3))
    result = track_video(path, template_bgr=object_template())
    assert precision_at(result, truth) >= 0.95


def test_webcam_scenes_keep_the_hand_and_find_the_cup(tracked) -> None:
    # mirrored or not, the arm from the bottom or the side, exposure and white
    # balance drifting, soft, JPEG 35-70, a cup of 80-200 px (issue 8: the
    # cup was never found, the grasp always null)
    for key in ("webcam_7", "webcam_8"):
        result, truth = tracked[key]
        # webcam_8: 0.89 since the skin model is set against the scene (1.00
        # before): the last 7 of its 63 frames, a withdrawal of 60-70 px a
        # frame that outruns the window
        assert precision_at(result, truth) >= 0.85, key
        error = np.hypot(*(result.camera.object_center - truth.object_center).T)
        assert np.nanmedian(error) <= 8.0, key
        assert result.grasp_frame is not None and abs(result.grasp_frame - truth.grasp_frame) <= 6


def test_a_hard_scene_keeps_the_hand_mostly(tracked) -> None:
    # several distractors at once, a bare forearm among them (0.87 before the
    # resting skin in the window was suppressed and the palm kept; the median
    # hard scene of the benchmark is in RESULTS.md)
    result, truth = tracked["hard_9"]
    assert len(truth.distractors) >= 2
    assert precision_at(result, truth) >= 0.9


def test_json_matches_spec(tracked) -> None:
    result, _ = tracked["plain_0"]
    payload = json.loads(json.dumps(result.to_dict()))
    assert set(payload) == {"frames", "grasp_frame", "grasp_from", "fps"}
    assert payload["grasp_from"] in ("object", None)
    first = payload["frames"][0]
    assert set(first) == {"frame", "t", "hand", "predicted", "object"}
    assert set(first["hand"]) == {"x", "y", "w", "h"}
    assert set(first["object"]) == {"x", "y"}
    assert result.camera.samples == len(payload["frames"])
    assert result.camera.rate_hz == pytest.approx(30.0)


def test_kalman_predictor_also_tracks(videos) -> None:
    path, truth = videos["plain_1"]
    result = track_video(path, config=TrackConfig(predictor="kalman"),
                         constraints=KinematicConstraints.default())
    assert precision_at(result, truth) >= 0.9
    assert result.grasp_frame is None  # no object template: no object, no grasp
    assert all(f.object is None for f in result.frames)


def test_progress_is_reported(videos) -> None:
    path, _ = videos["plain_2"]
    calls: list[tuple[int, int]] = []
    result = track_video(path, progress=lambda i, n: calls.append((i, n)))
    assert [i for i, _ in calls] == list(range(len(result.frames)))
    assert calls[-1][1] == len(result.frames)


def test_unreadable_and_faceless_videos(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match=r"missing.mp4: expected an existing video file"):
        track_video(tmp_path / "missing.mp4")
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all")
    with pytest.raises(VideoError, match=r"junk.mp4: expected"):
        track_video(junk)
    blank = tmp_path / "blank.mp4"
    writer = cv2.VideoWriter(str(blank), cv2.VideoWriter.fourcc(*"mp4v"), 30, (320, 240))
    for _ in range(5):
        writer.write(np.full((240, 320, 3), (90, 110, 140), np.uint8))  # a coloured wall
    writer.release()
    with pytest.raises(NoFaceFound, match=r"blank.mp4: expected a frontal face"):
        track_video(blank)


def test_annotated_video_is_written_atomically(tracked, videos, tmp_path: Path) -> None:
    path, _ = videos["plain_0"]
    result, _ = tracked["plain_0"]
    out = tmp_path / "out" / "annotated.mp4"
    write_annotated(path, result, out, phases=[Phase("reach", 0.0, 0.5)],
                    probabilities=[(0.0, {"pick-and-place": 0.5, "pick-and-lift": 0.5})])
    capture = cv2.VideoCapture(str(out))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == len(result.frames)
    ok, first = capture.read()
    capture.release()
    assert ok and first.shape == (480, 640, 3)
    with pytest.raises(VideoError, match="expected a video OpenCV can decode"):
        write_annotated(tmp_path / "nope.mp4", result, tmp_path / "bad.mp4")
    assert sorted(p.name for p in out.parent.iterdir()) == ["annotated.mp4"]
    assert not (tmp_path / "bad.mp4").exists()


def test_annotated_video_on_a_full_disk_is_not_reported_written(
    tracked, videos, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # OpenCV's writer returns nothing when the disk is full: it just stops
    # writing frames. Stand in for that with a writer that drops all but 3.
    path, _ = videos["plain_0"]
    result, _ = tracked["plain_0"]
    real_writer = cv2.VideoWriter

    class DiskFills:
        def __init__(self, *args: object) -> None:
            self.inner = real_writer(*args)
            self.frames = 0

        def isOpened(self) -> bool:  # noqa: N802 (OpenCV's name)
            return self.inner.isOpened()

        def write(self, frame: np.ndarray) -> None:
            self.frames += 1
            if self.frames <= 3:
                self.inner.write(frame)

        def release(self) -> None:
            self.inner.release()

    import tracking.annotate as annotate

    monkeypatch.setattr(annotate, "h264_available", lambda: False)  # the OpenCV writer
    monkeypatch.setattr(cv2, "VideoWriter", DiskFills)
    monkeypatch.setattr(DiskFills, "fourcc", real_writer.fourcc, raising=False)
    out = tmp_path / "annotated.mp4"
    with pytest.raises(VideoError, match=r"annotated.mp4: expected a complete video of \d+ "
                                         r"frames .*reads back 3"):
        write_annotated(path, result, out)
    assert list(tmp_path.iterdir()) == []


def test_work_scale_must_divide_the_frame_evenly() -> None:
    assert TrackConfig(work_scale=0.25).work_step == 4
    with pytest.raises(ValueError, match="work_scale: expected 1 / n"):
        TrackConfig(work_scale=0.4)
    with pytest.raises(ValueError, match="work_scale: expected 1 / n"):
        TrackConfig(work_scale=0.0)


def test_full_resolution_also_meets_acceptance(videos) -> None:
    path, truth = videos["plain_0"]
    result = track_video(path, template_bgr=object_template(), config=TrackConfig(work_scale=1.0))
    assert precision_at(result, truth) >= 0.9
    assert result.grasp_frame is not None and abs(result.grasp_frame - truth.grasp_frame) <= 6


def test_grasp_frame_is_the_grasp_rule_over_the_track(tracked) -> None:
    result, _ = tracked["plain_1"]
    camera = result.camera
    expected = grasp_frame(camera.center, camera.box, camera.object_corners,
                           TrackConfig().grasp)
    assert result.grasp_frame == expected is not None


@pytest.mark.parametrize("move", ["reach", "drift", "cross", "pause"])
def test_the_hand_that_moves_the_object_is_the_one_tracked(tmp_path: Path, move: str) -> None:
    # The other hand moves while the acting hand rests, or with it (it reaches
    # for something else, drifts, crosses the table): "the tracked blob still
    # while another moves" cannot tell them apart, and before the object
    # rule the other hand was taken first and kept (0.000-0.013 of the frames
    # in the first three; pause 1.000 on both). The acting hand is the one
    # that moves the object; a hand paused at the object is kept.
    path = tmp_path / f"{move}.mp4"
    truth = simulate_video(path, "pick-and-place", "top", 1, 1, 5,
                           VideoConfig(variant="moving-hand", motion=SHORT,
                                       second_hand_move=move))
    result = track_video(path, template_bgr=object_template())
    assert precision_at(result, truth) >= (0.95 if move == "pause" else 0.9)
    assert result.grasp_frame is not None and abs(result.grasp_frame - truth.grasp_frame) <= 6


def _eased(n: int, keys: list[tuple[int, tuple[float, float]]]) -> np.ndarray:
    """A path through ``(frame, (x, y))`` keys, in straight minimum-jerk moves
    between them (the simulator's own), held before the first and after the last."""
    path = np.tile(np.asarray(keys[0][1], float), (n, 1))
    for (f0, a), (f1, b) in itertools.pairwise(keys):
        a_, b_ = np.asarray(a, float), np.asarray(b, float)
        _hold_then(path, f0, f1 - f0, np.array([a_, a_ + (b_ - a_) / 3, b_ - (b_ - a_) / 3, b_]))
    return path


def test_a_push_of_the_other_hand_after_the_task_does_not_rewrite_the_task(
        tmp_path: Path) -> None:
    # The acting hand places the cup and withdraws; 18 frames later the
    # other hand slides the cup 70 px back. The carried-object rule takes
    # the other hand at the push; before its backfill stopped at the task's
    # own carry, the whole track was rewritten onto it (precision 0.000,
    # the grasp at the push, 93 frames late).
    config = VideoConfig()
    motion = plan_motion("pick-and-place", "side", 1, 1, 5, config.motion, stage(config))
    n = motion.frames + 70
    hold = np.arange(n).clip(max=motion.frames - 1)
    cup = motion.cup_xy[hold] + _eased(n, [(118, (0, 0)), (140, (-70, -10))])
    touch = motion.cup_xy[-1] + (40, 105)
    other = _eased(n, [(0, (590, 430)), (100, (590, 430)), (116, tuple(touch)),
                       (118, tuple(touch)), (140, tuple(touch + (-70, -10))),
                       (142, tuple(touch + (-70, -10))), (165, (590, 430))])
    motion = replace(motion, hand_xy=motion.hand_xy[hold], hand_angle=motion.hand_angle[hold],
                     opening=motion.opening[hold], cup_xy=cup,
                     other_hand=OtherHand.along(other, stage(config), -np.pi / 2 + 0.2, 0.8,
                                                "reach"))
    path = tmp_path / "push.mp4"
    truth = render_video(path, motion, config, np.random.default_rng(1))
    result = track_video(path, template_bgr=object_template(config))
    assert result.grasp_frame is not None and abs(result.grasp_frame - truth.grasp_frame) <= 6
    # the reach, the grasp and the transport stay the acting hand's (0.913:
    # the last frames before the release, where the cup slows, are the push's)
    error = np.hypot(*(result.camera.center - truth.palm_center).T)[:motion.release_frame]
    assert np.mean(np.nan_to_num(error, nan=np.inf) <= 20) >= 0.85


def _numbered_video(path: Path, n: int) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (64, 48))
    for i in range(n):
        frame = np.zeros((48, 64, 3), np.uint8)
        frame[:, : 2 * i + 2] = (40, 120, 200)
        writer.write(frame)
    writer.release()


def test_read_ahead_gives_every_frame_in_order(tmp_path: Path) -> None:
    from tracking.video import _read_ahead

    path = tmp_path / "n.mp4"
    _numbered_video(path, 25)
    plain = cv2.VideoCapture(str(path))
    expected = []
    while (got := plain.read())[0]:
        expected.append(got[1])
    plain.release()
    capture = cv2.VideoCapture(str(path))
    with _read_ahead(capture, depth=2) as frames:
        seen = list(frames)
    capture.release()
    assert len(seen) == len(expected) == 25
    assert all(np.array_equal(a, b) for a, b in zip(seen, expected, strict=True))
    # in a --jobs worker (one OpenCV thread) the frames are read in the caller's thread
    capture = cv2.VideoCapture(str(path))
    with _read_ahead(capture, enabled=False) as frames:
        alone = list(frames)
    capture.release()
    assert all(np.array_equal(a, b) for a, b in zip(alone, expected, strict=True))


def test_read_ahead_stops_its_thread_when_the_loop_fails(tmp_path: Path) -> None:
    import threading

    from tracking.video import _read_ahead

    path = tmp_path / "n.mp4"
    _numbered_video(path, 25)
    capture = cv2.VideoCapture(str(path))
    with pytest.raises(RuntimeError), _read_ahead(capture, depth=2) as frames:
        next(frames)
        raise RuntimeError
    capture.release()
    assert not [t for t in threading.enumerate() if t.name == "prehension-decode"]


def test_read_ahead_raises_a_decoding_error_in_the_caller(tmp_path: Path) -> None:
    from tracking.video import _read_ahead

    class Failing:
        """A capture that gives two frames, then fails as a broken decoder might."""

        def __init__(self) -> None:
            self.calls = 0

        def read(self) -> tuple[bool, np.ndarray]:
            self.calls += 1
            if self.calls > 2:
                raise cv2.error("decoder failed")
            return True, np.zeros((4, 4, 3), np.uint8)

    seen = []
    with pytest.raises(cv2.error, match="decoder failed"), \
            _read_ahead(Failing(), depth=2) as frames:  # type: ignore[arg-type]
        seen.extend(frames)
    assert len(seen) == 2


def test_a_cup_found_again_while_held_keeps_the_hand_in_the_skin_map(tmp_path: Path) -> None:
    # A skin-coloured mug (brown-mug, zeroed in the skin map where it still
    # looks as at its detection), lifted and held past the template's hold:
    # it is found again while the hand is on it. A look retaken then holds
    # the hand, which is zeroed wherever it stays: at the release the window
    # fell 31-40 px off the hand for 9 of the 13 frames (main 9892a45).
    path = tmp_path / "mug.mp4"
    truth = simulate_video(path, "pick-and-lift", "top", 0, 1, 33,
                           VideoConfig(variant="brown-mug", look="drawn"))
    result = track_video(path, template_bgr=cv2.imread(str(template_path(path))))
    release = slice(truth.release_frame, truth.release_frame + 13)
    error = np.hypot(*(result.camera.center[release] - truth.palm_center[release]).T)
    assert float(np.mean(np.nan_to_num(error, nan=np.inf) <= 20.0)) >= 0.6


def _clutter_video(tmp_path: Path, places: tuple[str, ...], seed: int, offscreen_s: float,
                   still_s: float) -> tuple[Path, VideoTruth, VideoConfig]:
    """A short trial of the simulator's clutter scene (static skin-hued wood,
    cardboard, a warm poster at ``places``), the hand out of view for
    ``offscreen_s`` first."""
    config = replace(VideoConfig(variant="clutter", look="drawn"), clutter=places,
                     clutter_seed=seed)
    from datasets.synthetic_video import draw_look

    config = draw_look(config, np.random.default_rng(seed))
    config = replace(config, motion=replace(SHORT, still_s=still_s, offscreen_s=offscreen_s,
                                            enter_s=0.5 if offscreen_s else 0.0))
    path = tmp_path / f"clutter_{seed}.mp4"
    motion = plan_motion("pick-and-place", "side", 1, 1, seed, config.motion, stage(config))
    return path, render_video(path, motion, config), config


@pytest.mark.parametrize("seed", [1, 2])
def test_no_hand_is_reported_on_static_clutter_before_the_hand_comes_in(
        tmp_path: Path, seed: int) -> None:
    path, truth, config = _clutter_video(tmp_path, ("wall", "door", "object"), seed, 1.0, 0.3)
    result = track_video(path, template_bgr=object_template(config))
    away = ~np.isfinite(truth.hand_center).all(axis=1)
    reported = np.isfinite(result.camera.center).all(axis=1)
    assert away[:25].all()
    # a door, a poster and a board are skin-hued, but none of them ever moved
    assert reported[away].mean() <= 0.1, reported[away].mean()
    first_seen = int(np.argmin(away))
    assert result.grasp_frame is not None and result.grasp_frame > first_seen
    assert abs(result.grasp_frame - truth.grasp_frame) <= 6
    error = np.hypot(*(result.camera.center - truth.palm_center).T)[~away]
    assert float(np.mean(np.nan_to_num(error, nan=np.inf) <= 20.0)) >= 0.8


@pytest.mark.parametrize(("variant", "places", "seed"),
                         [("clutter", ("wall", "door"), 0), ("webcam", (), 4)])
def test_no_hand_is_reported_in_a_video_the_hand_never_enters(
        tmp_path: Path, variant: str, places: tuple[str, ...], seed: int) -> None:
    # the reviewer's scenes: a wooden panel on the wall was the hand on 90 of
    # 90 frames, the table's far edge on 20 - found by the CAMShift tracker's
    # own search, which the provisional rule did not cover (main e424c28)
    from datasets.synthetic_video import draw_look, draw_scene

    config = draw_look(VideoConfig(variant=variant, look="drawn"),
                       np.random.default_rng(100 + seed))
    config = draw_scene(config, np.random.default_rng(200 + seed))
    if places:
        config = replace(config, clutter=places, clutter_seed=300 + seed)
    motion = VideoMotion.from_hand_path(np.tile([-400.0, 1100.0], (90, 1)), stage(config))
    path = tmp_path / "nohand.mp4"
    render_video(path, motion, config)
    result = track_video(path, template_bgr=object_template(config))
    assert not np.isfinite(result.camera.center).any()
    assert result.grasp_frame is None


def test_the_window_leaves_a_board_of_skin_colour_the_hand_rested_on(tmp_path: Path) -> None:
    # bench_track's seed-21 clutter scene of subject 2, pick-and-lift top: the
    # hand rests on cardboard of its own colour (the "under" place); the window
    # took hand and board at frame 0 and, when the hand left, kept the board,
    # which the sleeve had covered at the start and so differs from the
    # background for ever (0.000 of the frames from the grasp to the release
    # before provisional tracks counted as still while their window stays put)
    path = tmp_path / "under.mp4"
    truth = simulate_video(path, "pick-and-lift", "top", 2, 1, 21,
                           VideoConfig(variant="clutter", look="drawn"))
    assert "under" in draw_scene_places(2)
    result = track_video(path, template_bgr=cv2.imread(str(template_path(path))))
    error = np.hypot(*(result.camera.center - truth.palm_center).T)
    held = np.nan_to_num(error, nan=np.inf)[truth.grasp_frame : truth.release_frame] <= 20.0
    assert held.mean() >= 0.25, held.mean()


def draw_scene_places(subject: int) -> tuple[str, ...]:
    """Where the clutter of bench_track's seed-21 pick-and-lift top trial of
    ``subject`` stands (as :func:`datasets.synthetic_video.simulate_video` draws it)."""
    from datasets.synthetic_video import GRASPS, TASKS, draw_scene

    rng = np.random.default_rng([21, subject, 1, TASKS.index("pick-and-lift"),
                                 GRASPS.index("top"), 11])
    return draw_scene(VideoConfig(variant="clutter", look="drawn"), rng).clutter
