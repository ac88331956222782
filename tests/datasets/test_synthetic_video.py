"""Tests of the webcam simulator: readable videos whose truth matches the pixels."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets import _video_scene
from datasets._video_motion import (
    OTHER_HAND_MOVES,
    MotionConfig,
    Stage,
    VideoMotion,
    plan_motion,
    plan_other_hand,
)
from datasets.errors import DatasetError, SessionFormatError
from datasets.synthetic_video import (
    OBJECT_TEMPLATE,
    TASKS,
    VideoConfig,
    VideoTruth,
    draw_scene,
    object_template,
    render_video,
    simulate_video,
    simulate_video_dataset,
    stage,
    template_path,
    truth_path,
    video_dataset_files,
)

#: A quick movement for tests that only need files, not realistic timing.
FAST = VideoConfig(
    motion=MotionConfig(
        still_s=0.05,
        reach_s=0.3,
        load_s=0.1,
        transport_s=0.3,
        lift_s=0.2,
        hold_s=0.1,
        release_s=0.1,
        withdraw_s=0.3,
    )
)


def read_frames(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


@pytest.fixture(scope="module")
def videos(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, VideoTruth]]:
    out = tmp_path_factory.mktemp("videos")
    made = {}
    for task, grasp in (("pick-and-place", "top"), ("pick-and-lift", "side")):
        path = out / f"s01_{task}_{grasp}_t1.mp4"
        made[f"{task}/{grasp}"] = (path, simulate_video(path, task, grasp, 1, 1, seed=3))
    return made


def test_video_reads_back_with_one_truth_row_per_frame(videos):
    for path, truth in videos.values():
        frames = read_frames(path)
        assert len(frames) == truth.frames
        assert 90 <= truth.frames <= 180
        assert frames[0].shape == (480, 640, 3)
        assert 0 < truth.grasp_frame < truth.release_frame < truth.frames


def test_truth_file_round_trips(videos):
    path, truth = videos["pick-and-place/top"]
    loaded = VideoTruth.load(truth_path(path))
    assert (loaded.task, loaded.grasp, loaded.subject) == ("pick-and-place", "top", "s01")
    assert loaded.grasp_frame == truth.grasp_frame
    np.testing.assert_allclose(loaded.hand_center, truth.hand_center, atol=1e-3)
    np.testing.assert_allclose(loaded.palm_center, truth.palm_center, atol=1e-3)
    # a truth file written before the palm was: read, the palm unknown
    older = json.loads(truth_path(path).read_text())
    del older["palm_center"]
    (path.parent / "older.truth.json").write_text(json.dumps(older))
    assert np.isnan(VideoTruth.load(path.parent / "older.truth.json").palm_center).all()
    np.testing.assert_allclose(loaded.object_corners, truth.object_corners, atol=1e-3)


def test_truth_hand_centre_lies_on_skin_pixels(videos):
    path, truth = videos["pick-and-lift/side"]
    frames = read_frames(path)
    on_skin = 0
    for i in range(0, truth.frames, 5):
        x, y = np.round(truth.hand_center[i]).astype(int)
        bx, by, bw, bh = truth.hand_box[i]
        assert bx <= truth.hand_center[i, 0] <= bx + bw and by <= truth.hand_center[i, 1] <= by + bh
        hue, sat, _ = (
            cv2.cvtColor(frames[i][y - 1 : y + 2, x - 1 : x + 2], cv2.COLOR_BGR2HSV)
            .reshape(-1, 3)
            .mean(axis=0)
        )
        on_skin += int(hue < 25 and 30 < sat < 160)
    assert on_skin >= 0.9 * len(range(0, truth.frames, 5))


def test_cup_moves_with_the_hand_only_while_held(videos):
    for key, (_, truth) in videos.items():
        g, r = truth.grasp_frame, truth.release_frame
        assert np.abs(truth.object_center[:g] - truth.object_center[0]).max() <= 2.5
        hand_shift = truth.hand_center[r - 1] - truth.hand_center[g]
        cup_shift = truth.object_center[r - 1] - truth.object_center[g]
        np.testing.assert_allclose(cup_shift, hand_shift, atol=4.0, err_msg=key)
        assert np.abs(truth.object_center[r:] - truth.object_center[r]).max() <= 2.5


def test_task_moves_the_cup_sideways_or_up_and_back(videos):
    _, place = videos["pick-and-place/top"]
    shift = place.object_center[-1] - place.object_center[0]
    assert shift[0] > 80 and abs(shift[1]) < 20
    _, lift = videos["pick-and-lift/side"]
    mid = (lift.grasp_frame + lift.release_frame) // 2
    assert lift.object_center[0, 1] - lift.object_center[mid, 1] > 60
    assert np.abs(lift.object_center[-1] - lift.object_center[0]).max() < 15


def test_grasps_end_the_reach_differently(videos):
    _, top = videos["pick-and-place/top"]
    _, side = videos["pick-and-lift/side"]
    g = top.grasp_frame
    top_end = top.hand_center[g] - top.hand_center[g - 6]
    assert top_end[1] > 0  # a top grasp comes down onto the rim
    g = side.grasp_frame
    side_end = side.hand_center[g] - side.hand_center[g - 6]
    assert side_end[0] > 2 * abs(side_end[1])  # a side grasp runs in horizontally


def test_haar_cascade_finds_the_face(videos):
    path, truth = videos["pick-and-place/top"]
    if truth.face_source != "astronaut":
        pytest.skip("scikit-image absent: the drawn face is not meant for the cascade")
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    frames = read_frames(path)[::20]
    for frame in frames:
        faces = cascade.detectMultiScale(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), 1.1, 5)
        centres = [(x + w / 2, y + h / 2) for x, y, w, h in faces]
        want = truth.face_box[:2] + truth.face_box[2:] / 2
        # The hand can fire the cascade too; the face must be among the hits.
        assert min(np.hypot(*(np.array(c) - want)) for c in centres) < 8


def test_same_seed_same_video_truth(tmp_path):
    a = simulate_video(tmp_path / "a.mp4", "pick-and-lift", "top", 2, 1, seed=5, config=FAST)
    b = simulate_video(tmp_path / "b.mp4", "pick-and-lift", "top", 2, 1, seed=5, config=FAST)
    c = simulate_video(tmp_path / "c.mp4", "pick-and-lift", "top", 2, 2, seed=5, config=FAST)
    np.testing.assert_array_equal(a.hand_center, b.hand_center)
    assert a.hand_center.shape != c.hand_center.shape or not np.allclose(
        a.hand_center, c.hand_center
    )


def test_bare_hand_path_never_grasps(tmp_path):
    path = np.column_stack([np.linspace(200, 300, 12), np.linspace(420, 380, 12)])
    truth = render_video(tmp_path / "p.mp4", path, FAST)
    assert truth.grasp_frame == -1 and truth.frames == 12
    assert np.abs(truth.object_center - truth.object_center[0]).max() <= 2.5
    with pytest.raises(ValueError, match="hand_path_px"):
        render_video(tmp_path / "q.mp4", np.zeros((3, 3)), FAST)
    assert not (tmp_path / "q.mp4").exists()


def test_dataset_names_files_and_writes_the_template(tmp_path):
    paths = simulate_video_dataset(
        tmp_path / "out", subjects=1, trials=1, seed=0, variants=("skin-box",), config=FAST
    )
    names = sorted(p.name for p in paths)
    assert names[0] == "s01_pick-and-lift_side_t1_skin-box.mp4" and len(names) == 4
    assert all(truth_path(p).is_file() for p in paths)
    template = cv2.imread(str(tmp_path / "out" / OBJECT_TEMPLATE))
    assert template is not None and template.shape == (300, 260, 3)
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_bad_config_and_labels_raise(tmp_path):
    with pytest.raises(ValueError, match="variant: expected one of plain"):
        VideoConfig(variant="purple")
    with pytest.raises(ValueError, match="grasp: expected one of top, side"):
        simulate_video(tmp_path / "v.mp4", "pick-and-place", "pinch", 1, 1, 0)


def test_damaged_truth_file_names_the_field(tmp_path):
    bad = tmp_path / "v.truth.json"
    bad.write_text('{"format": "prehension.video-truth", "version": 1, "frames": 2, '
                   '"hand_center": [1]}')
    with pytest.raises(SessionFormatError, match=r"v\.truth\.json.*hand_center"):
        VideoTruth.load(bad)
    bad.write_text("not json")
    with pytest.raises(DatasetError, match="JSON"):
        VideoTruth.load(bad)


def test_the_same_seed_draws_the_same_video_without_scikit_image(tmp_path, monkeypatch):
    """The photographs ship with the package: what is installed does not change the scene."""
    first = simulate_video(tmp_path / "a.mp4", "pick-and-place", "side", 1, 1, 0, FAST)
    monkeypatch.setitem(sys.modules, "skimage", None)  # import skimage now fails
    _video_scene.load_assets.cache_clear()
    try:
        second = simulate_video(tmp_path / "b.mp4", "pick-and-place", "side", 1, 1, 0, FAST)
    finally:
        _video_scene.load_assets.cache_clear()
    assert second.face_source == "astronaut"
    np.testing.assert_array_equal(first.hand_center, second.hand_center)
    a, b = cv2.VideoCapture(str(tmp_path / "a.mp4")), cv2.VideoCapture(str(tmp_path / "b.mp4"))
    ok_a, frame_a = a.read()
    ok_b, frame_b = b.read()
    assert ok_a and ok_b
    np.testing.assert_array_equal(frame_a, frame_b)

def _skin_share(frames: list[np.ndarray], truth: VideoTruth) -> float:
    """Share of sampled frames whose truth hand centre shows skin hue."""
    hits = 0
    picks = range(0, truth.frames, 5)
    for i in picks:
        x, y = np.round(truth.hand_center[i]).astype(int)
        hue, sat, _ = cv2.cvtColor(frames[i][y - 1 : y + 2, x - 1 : x + 2],
                                   cv2.COLOR_BGR2HSV).reshape(-1, 3).mean(axis=0)
        hits += int(hue < 25 and 30 < sat < 170)
    return hits / len(picks)


@pytest.mark.parametrize("variant", ["hard", "webcam", "combined"])
def test_drawn_scenes_vary_and_their_truth_stays_on_the_hand(tmp_path, variant):
    drawn = [draw_scene(VideoConfig(variant=variant), np.random.default_rng(k))
             for k in range(12)]
    # 80-200 px cups (square root of the outline area: 279 px x the scale)
    sizes = [279 * c.object_scale for c in drawn]
    assert 80 <= min(sizes) and max(sizes) <= 200 and max(sizes) - min(sizes) > 50
    if variant in ("hard", "combined"):
        assert all(len(c.scene_distractors) >= 2 for c in drawn)
        assert {c.second_hand_place for c in drawn} == {"beside", "between", "far"}
    if variant in ("webcam", "combined"):
        assert {c.mirror for c in drawn} == {True, False}
        assert {c.entry for c in drawn} == {"bottom", "left"}
        assert {c.motion.still_s for c in drawn} >= {0.0, 1.2}
    config = replace(drawn[0], motion=replace(FAST.motion, still_s=drawn[0].motion.still_s))
    truth = render_video(tmp_path / "v.mp4", plan_motion(
        "pick-and-place", "side", 1, 1, 0, config.motion, stage(config)), config)
    assert _skin_share(read_frames(tmp_path / "v.mp4"), truth) >= 0.9


def test_a_mirrored_video_is_the_plain_one_flipped(tmp_path):
    plain = simulate_video(tmp_path / "a.mp4", "pick-and-lift", "top", 2, 1, 5, FAST)
    flipped = simulate_video(tmp_path / "b.mp4", "pick-and-lift", "top", 2, 1, 5,
                             replace(FAST, mirror=True))
    assert flipped.mirrored and not plain.mirrored
    np.testing.assert_allclose(flipped.hand_center[:, 0], 639 - plain.hand_center[:, 0])
    np.testing.assert_allclose(flipped.object_center[:, 0], 639 - plain.object_center[:, 0])
    a, b = read_frames(tmp_path / "a.mp4")[10], read_frames(tmp_path / "b.mp4")[10]
    # the same scene (noise and compression aside)
    assert np.mean(np.abs(cv2.flip(a, 1).astype(int) - b.astype(int))) < 6
    assert VideoTruth.load(truth_path(tmp_path / "b.mp4")).mirrored


def test_a_drawn_look_gives_each_video_its_own_object_subject_and_room(tmp_path):
    from perception.sift import ObjectLocator

    drawn = [draw_scene(VideoConfig(look="drawn"), np.random.default_rng(k)) for k in range(12)]
    assert {c.object_kind for c in drawn} == {"cup", "box"}
    assert len({c.room.table_bgr for c in drawn}) >= 3 and len({c.sleeve_bgr for c in drawn}) >= 3
    lightness = [c.room.skin_lightness for c in drawn]
    assert min(lightness) < 0.8 and max(lightness) > 1.0
    assert max(c.hand_size_px for c in drawn) - min(c.hand_size_px for c in drawn) > 6
    templates = [object_template(c) for c in drawn[:4]]
    assert len({t.shape for t in templates}) == 4  # another shape and aspect each
    for template in templates:  # every object is one SIFT can find
        ObjectLocator(template)
    paths = simulate_video_dataset(tmp_path / "out", 1, 1, 0, config=replace(FAST, look="drawn"))
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        video_dataset_files(1, 1, look="drawn"))
    first, second = (cv2.imread(str(template_path(p))) for p in paths[:2])
    assert first.shape != second.shape or np.abs(first.astype(int) - second).mean() > 10
    truth = VideoTruth.load(truth_path(paths[0]))
    assert _skin_share(read_frames(paths[0]), truth) >= 0.9


def _acting(grasp: str = "top", task: str = "pick-and-lift", subject: int = 1,
            object_scale: float = 0.5) -> tuple[VideoMotion, Stage]:
    scene_stage = replace(stage(VideoConfig()), object_scale=object_scale)
    return plan_motion(task, grasp, subject, 1, 3, MotionConfig(), scene_stage), scene_stage


@pytest.mark.parametrize("move", OTHER_HAND_MOVES)
def test_the_other_hand_moves_on_the_table_clear_of_the_object(move):
    for k in range(6):
        acting, scene_stage = _acting(("top", "side")[k % 2], TASKS[k // 3], k, 0.3 + 0.08 * k)
        other = plan_other_hand(move, acting, scene_stage, 175, np.random.default_rng(k))
        path = other.hand_xy
        assert path.shape == acting.hand_xy.shape and np.isfinite(path).all()
        assert (path[:, 1] > 175).all() and (path[:, 0] > 0).all() and (path[:, 0] < 640).all()
        travel = np.hypot(*(path.max(axis=0) - path.min(axis=0)))
        assert travel >= 50, (move, k, travel)
        speed = np.hypot(*np.diff(path, axis=0).T)
        assert speed.max() < 20  # a hand, not a jump
        # its palm centre never enters the object's start box
        half = np.asarray(scene_stage.object_px) * scene_stage.object_scale / 2
        gap = (np.abs(path - acting.cup_xy[0]) - half).max(axis=1)
        assert gap.min() > 0, (move, k, gap.min())


def test_the_other_hand_moves_while_the_acting_hand_pauses_at_the_object():
    for k in range(6):
        acting, scene_stage = _acting(("top", "side")[k % 2], TASKS[k // 3], k)
        other = plan_other_hand("pause", acting, scene_stage, 175, np.random.default_rng(k))
        g = acting.grasp_frame
        # over the load (the hand closing on the object, 0.25 s nominal)
        still = np.hypot(*(acting.hand_xy[g + 6] - acting.hand_xy[g]))
        moving = np.hypot(*(other.hand_xy[g + 6] - other.hand_xy[g]))
        assert still < 0.5 and moving > 20, (k, still, moving)


def test_the_other_hand_crosses_between_the_start_and_the_object():
    for k in range(6):
        acting, scene_stage = _acting(("top", "side")[k % 2], TASKS[k // 3], k)
        other = plan_other_hand("cross", acting, scene_stage, 175, np.random.default_rng(k))
        rest, cup = acting.hand_xy[0], acting.cup_xy[0]
        # it starts on one side of the start-object line's middle and ends on the other
        lo, hi = rest[0] + 0.2 * (cup[0] - rest[0]), rest[0] + 0.7 * (cup[0] - rest[0])
        xs = other.hand_xy[:, 0]
        assert min(xs[0], xs[-1]) < lo and max(xs[0], xs[-1]) > hi, (k, xs[0], xs[-1])


def test_a_moving_hand_video_shows_the_other_hand_where_it_moves(tmp_path):
    config = replace(FAST, variant="moving-hand", second_hand_move="pause")
    assert draw_scene(config, np.random.default_rng(0)).second_hand_move == "pause"
    drawn = {draw_scene(VideoConfig(variant="moving-hand"), np.random.default_rng(k)
                        ).second_hand_move for k in range(20)}
    assert drawn == set(OTHER_HAND_MOVES)
    truth = simulate_video(tmp_path / "v.mp4", "pick-and-place", "top", 1, 1, 0, config)
    assert truth.distractors == ("moving-hand",)
    motion = plan_motion("pick-and-place", "top", 1, 1, 0, config.motion, stage(config))
    other = plan_other_hand("pause", motion, stage(config), config.table_y,
                            np.random.default_rng([0, 1, 1, 0, 0, 13]))
    frames = read_frames(tmp_path / "v.mp4")
    first, last = other.hand_xy[0], other.hand_xy[truth.grasp_frame + 5]
    assert np.hypot(*(first - last)) > 30
    for i, (x, y) in ((0, first), (truth.grasp_frame + 5, last)):
        hue, sat, _ = cv2.cvtColor(frames[i][int(y) - 2 : int(y) + 3, int(x) - 2 : int(x) + 3],
                                   cv2.COLOR_BGR2HSV).reshape(-1, 3).mean(axis=0)
        assert hue < 25 and 30 < sat < 170, (i, hue, sat)
    assert _skin_share(frames, truth) >= 0.9
    with pytest.raises(ValueError, match="second_hand_move"):
        VideoConfig(second_hand_move="wave")


def test_a_clutter_scene_holds_static_skin_hued_things_and_a_hand_that_comes_in(tmp_path):
    drawn = [draw_scene(VideoConfig(variant="clutter"), np.random.default_rng(k))
             for k in range(16)]
    assert set().union(*(c.clutter for c in drawn)) == set(_video_scene.CLUTTER_PLACES)
    assert {c.motion.offscreen_s > 0 for c in drawn} == {True, False}
    config = replace(drawn[0], clutter=("wall", "door", "start"),
                     motion=replace(FAST.motion, offscreen_s=0.3, enter_s=0.3))
    truth = render_video(tmp_path / "v.mp4", plan_motion(
        "pick-and-place", "top", 1, 1, 0, config.motion, stage(config)), config)
    truth.save(truth_path(tmp_path / "v.mp4"))
    assert truth.distractors == ("clutter",)
    # out of view first: no truth centre (null in the file), then on the hand
    away = ~np.isfinite(truth.hand_center).all(axis=1)
    assert away[0] and not away[truth.grasp_frame] and away.sum() >= 9
    assert np.isnan(VideoTruth.load(truth_path(tmp_path / "v.mp4")).hand_center[0]).all()
    frames = read_frames(tmp_path / "v.mp4")
    assert _skin_share([f for f, a in zip(frames, away, strict=True) if not a],
                       replace(truth, hand_center=truth.hand_center[~away])) >= 0.9
    # the clutter is skin-hued and does not move
    hsv = cv2.cvtColor(frames[0], cv2.COLOR_BGR2HSV)
    warm = (hsv[..., 0] < 25) & (hsv[..., 1] > 40)
    door = max((warm[:, :40].mean(), slice(0, 40)), (warm[:, -40:].mean(), slice(-40, None)),
               key=lambda d: d[0])
    assert door[0] > 0.3  # the door: at least down to the table
    rows = slice(0, 170)
    moved = cv2.absdiff(frames[0][rows, door[1]], frames[-1][rows, door[1]])
    assert float(np.median(moved)) < 8
    plain = replace(config, variant="plain", clutter=(), motion=FAST.motion)
    assert np.isfinite(render_video(tmp_path / "p.mp4", plan_motion(
        "pick-and-place", "top", 1, 1, 0, plain.motion, stage(plain)), plain).hand_center).all()
    with pytest.raises(ValueError, match="clutter"):
        VideoConfig(clutter=("ceiling",))


def test_an_open_hand_spreads_its_fingers_and_its_palm_is_the_truth(tmp_path):
    """``open-hand``: the skin's centroid is far from the palm while the hand
    reaches (what a window's centre reports), and the truth is the palm."""
    drawn = [draw_scene(VideoConfig(variant="open-hand"), np.random.default_rng(k))
             for k in range(12)]
    assert all(0.12 <= c.finger_spread <= 0.32 for c in drawn)
    assert {c.scene_distractors for c in drawn} == {(), ("bare-forearm",)}
    config = replace(drawn[0], motion=FAST.motion)
    motion = plan_motion("pick-and-place", "top", 1, 1, 0, config.motion, stage(config))
    truth = render_video(tmp_path / "v.mp4", motion, config)
    plain = render_video(tmp_path / "p.mp4", motion, replace(config, finger_spread=0.0))
    reach = slice(0, truth.grasp_frame - 4)
    spread = np.hypot(*(truth.hand_center - truth.palm_center)[reach].T)
    together = np.hypot(*(plain.hand_center - plain.palm_center)[reach].T)
    assert np.median(spread) >= 12.0 and np.median(spread) > np.median(together)
    # the palm is where the hand is drawn, camera shake aside
    np.testing.assert_allclose(truth.palm_center, motion.hand_xy, atol=1.5)
    # the fingers close with the grip: at the hold the two hands are one
    held = slice(truth.grasp_frame, truth.release_frame)
    np.testing.assert_allclose(truth.hand_center[held], plain.hand_center[held], atol=0.5)


def test_a_plain_object_scene_has_few_keypoints_and_webcam_conditions_of_its_own():
    """``plain-object``: a single-colour mug, a wooden block or a skin-hued box,
    filmed as webcams film; its draws are its own, not the ``webcam`` video's."""
    from perception.sift import MIN_TEMPLATE_FEATURES, ObjectLocator

    drawn = [draw_scene(VideoConfig(variant="plain-object", look="drawn"),
                        np.random.default_rng(k)) for k in range(12)]
    assert {c.object_kind for c in drawn} == set(_video_scene.PLAIN_OBJECTS)
    assert {c.mirror for c in drawn} == {True, False} and all(c.jpeg_quality < 80 for c in drawn)
    webcam = [draw_scene(VideoConfig(variant="webcam", look="drawn"), np.random.default_rng(k))
              for k in range(12)]
    assert all(p.jpeg_quality != w.jpeg_quality or p.blur_sigma != w.blur_sigma
               for p, w in zip(drawn, webcam, strict=True))
    keypoints = []
    for config in drawn:
        try:
            keypoints.append(ObjectLocator(object_template(config)).keypoints)
        except Exception:  # noqa: BLE001 - a flat template would be refused
            keypoints.append(-1)
    assert min(keypoints) >= 0  # none is one flat colour
    assert sum(k < MIN_TEMPLATE_FEATURES for k in keypoints) >= 4, keypoints
    with pytest.raises(ValueError, match="object_kind"):
        VideoConfig(object_kind="vase")
