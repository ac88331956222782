"""Tests of the SIFT object locator on real photographs pasted into textured scenes."""

from __future__ import annotations

import os

import cv2
import numpy as np
import pytest

from datasets.synthetic_video import object_template, render_video
from perception.errors import ImageReadError, PerceptionError, TooFewFeatures
from perception.sift import ObjectLocator, SiftConfig

data = pytest.importorskip("skimage.data")


@pytest.fixture(scope="module")
def cup() -> np.ndarray:
    """The coffee-cup crop of ``skimage.data.coffee``, BGR."""
    return np.ascontiguousarray(data.coffee()[10:310, 165:425, ::-1])


def textured_scene(rng: np.random.Generator, shape: tuple[int, int] = (480, 640)) -> np.ndarray:
    """A cluttered table: blotchy noise plus random strokes and discs (plenty of keypoints)."""
    h, w = shape
    coarse = cv2.resize(rng.normal(110, 30, (12, 16, 3)), (w, h), interpolation=cv2.INTER_CUBIC)
    scene = np.clip(coarse + rng.normal(0, 6, (h, w, 3)), 0, 255).astype(np.uint8)
    for _ in range(80):
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        colour = tuple(int(c) for c in rng.integers(0, 255, 3))
        cv2.line(scene, (x, y), (x + int(rng.integers(-40, 40)), y + int(rng.integers(-40, 40))),
                 colour, 2)
        cv2.circle(scene, (int(rng.integers(0, w)), int(rng.integers(0, h))),
                   int(rng.integers(2, 8)), colour, -1)
    return scene


def paste_similarity(scene: np.ndarray, template: np.ndarray, angle_deg: float, scale: float,
                     centre: tuple[float, float]) -> np.ndarray:
    """Paste ``template`` rotated and scaled about its centre onto ``centre``; return the map.

    Returns the 2 x 3 affine that takes template pixels (SIFT's pixel-centre
    convention) to scene pixels.
    """
    h, w = template.shape[:2]
    affine = cv2.getRotationMatrix2D((w / 2, h / 2), angle_deg, scale)
    affine[:, 2] += np.array(centre) - np.array([w / 2, h / 2])
    size = (scene.shape[1], scene.shape[0])
    warped = cv2.warpAffine(template, affine, size)
    mask = cv2.warpAffine(np.full((h, w), 255, np.uint8), affine, size)
    scene[mask > 0] = warped[mask > 0]
    return affine


@pytest.mark.parametrize(("angle", "scale"), [(0.0, 0.5), (30.0, 0.6), (-50.0, 0.8), (90.0, 1.0)])
def test_finds_the_cup_under_rotation_and_scale(cup, angle, scale):
    rng = np.random.default_rng(int(angle) + 100)
    scene = textured_scene(rng)
    affine = paste_similarity(scene, cup, angle, scale, (360.0, 250.0))
    _, jpeg = cv2.imencode(".jpg", scene, [cv2.IMWRITE_JPEG_QUALITY, 80])
    frame = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)
    assert frame is not None
    found = ObjectLocator(cup).locate(frame)
    assert found is not None
    h, w = cup.shape[:2]
    truth = affine @ np.array([w / 2, h / 2, 1.0])
    assert np.hypot(*(found.center - truth)) < 3.0
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    truth_corners = corners @ affine[:, :2].T + affine[:, 2]
    assert np.abs(found.corners - truth_corners).max() < 8.0
    assert found.inliers >= SiftConfig().min_inliers
    assert found.homography.shape == (3, 3)


def test_an_object_seen_upside_down_is_refused_unless_allowed(cup):
    # a print of symmetric letters and a barcode matches its mirror image
    # turned upside down: an object on a desk is never seen so (SIFT's gate;
    # the outline pass, which finds the cup's colours here, is left out)
    scene = textured_scene(np.random.default_rng(5))
    affine = paste_similarity(scene, cup, 180.0, 0.6, (360.0, 250.0))
    assert ObjectLocator(cup, SiftConfig(mirrored=False, outline=False)).locate(scene) is None
    found = ObjectLocator(cup, SiftConfig(upright=False, mirrored=False,
                                          outline=False)).locate(scene)
    h, w = cup.shape[:2]
    assert found is not None
    assert np.hypot(*(found.center - affine @ np.array([w / 2, h / 2, 1.0]))) < 3.0


def test_roi_results_are_in_frame_pixels(cup):
    scene = textured_scene(np.random.default_rng(7))
    affine = paste_similarity(scene, cup, 10.0, 0.5, (450.0, 300.0))
    locator = ObjectLocator(cup)
    found = locator.locate(scene, roi=(300, 150, 300, 300))
    truth = affine @ np.array([cup.shape[1] / 2, cup.shape[0] / 2, 1.0])
    assert found is not None and np.hypot(*(found.center - truth)) < 3.0
    assert locator.locate(scene, roi=(0, 0, 200, 200)) is None
    assert locator.locate(scene, roi=(900, 900, 10, 10)) is None


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_returns_none_on_scenes_without_the_cup(cup, seed):
    locator = ObjectLocator(cup)
    assert locator.locate(textured_scene(np.random.default_rng(seed))) is None
    astronaut = np.ascontiguousarray(data.astronaut()[..., ::-1])
    assert locator.locate(astronaut) is None


def test_finds_the_cup_in_a_simulated_video_frame(tmp_path):
    path = np.column_stack([np.full(3, 200.0), np.full(3, 420.0)])
    truth = render_video(tmp_path / "v.mp4", path, rng=np.random.default_rng(4))
    capture = cv2.VideoCapture(str(tmp_path / "v.mp4"))
    ok, frame = capture.read()
    capture.release()
    found = ObjectLocator(object_template()).locate(frame)
    assert ok and found is not None
    assert np.hypot(*(found.center - truth.object_center[0])) < 3.0


def test_a_template_of_one_flat_colour_raises():
    flat = np.full((120, 120, 3), 128, np.uint8)
    with pytest.raises(TooFewFeatures, match="flat: expected at least 20 SIFT"):
        ObjectLocator(flat, name="flat")
    square = flat.copy()
    cv2.rectangle(square, (30, 30), (90, 90), (40, 40, 40), -1)
    with pytest.raises(TooFewFeatures, match="plain-square: expected at least 20 SIFT"):
        ObjectLocator(square, SiftConfig(outline=False), name="plain-square")
    assert not ObjectLocator(square).by_sift  # located by its outline instead


def test_unreadable_template_file_names_it(tmp_path):
    with pytest.raises(ImageReadError, match=r"missing\.png: expected an object template"):
        ObjectLocator.from_image_file(tmp_path / "missing.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(PerceptionError, match=r"bad\.png: .*undecodable"):
        ObjectLocator.from_image_file(bad)


def test_truncated_template_is_one_error_and_no_decoder_log(tmp_path, cup, capfd):
    # OpenCV's PNG decoder logs "PNG input buffer is incomplete" to the
    # process's stderr before failing: the user sees only our one line
    whole = tmp_path / "whole.png"
    cv2.imwrite(str(whole), cup)
    cut = tmp_path / "cut.png"
    cut.write_bytes(whole.read_bytes()[:300])
    capfd.readouterr()
    with pytest.raises(PerceptionError, match=r"cut\.png: .*undecodable"):
        ObjectLocator.from_image_file(cut)
    assert capfd.readouterr().err == ""


def test_template_file_round_trip(tmp_path, cup):
    cv2.imwrite(str(tmp_path / "cup.png"), cup)
    locator = ObjectLocator.from_image_file(tmp_path / "cup.png")
    assert locator.name.endswith("cup.png") and len(locator.template_points) >= 20


def test_bad_config_raises():
    with pytest.raises(ValueError, match="ratio"):
        SiftConfig(ratio=1.5)
    with pytest.raises(ValueError, match="min_inliers"):
        SiftConfig(min_inliers=3)


@pytest.mark.parametrize(("angle", "scale"), [(0.0, 0.6), (-30.0, 0.8), (20.0, 1.0)])
def test_coarse_pass_boxes_the_cup_and_the_refined_fit_matches(cup, angle, scale):
    rng = np.random.default_rng(int(angle) + 300)
    scene = textured_scene(rng)
    affine = paste_similarity(scene, cup, angle, scale, (380.0, 260.0))
    locator = ObjectLocator(cup)
    coarse_features = locator._frame_features(cv2.cvtColor(scene, cv2.COLOR_BGR2GRAY), None,
                                              locator.config.coarse_scale)
    box = locator._coarse_box(coarse_features, locator.template_points,
                              locator.template_descriptors)
    assert box is not None
    x, y, w, h = box
    h_cup, w_cup = cup.shape[:2]
    corners = np.array([[0, 0], [w_cup, 0], [w_cup, h_cup], [0, h_cup]], float)
    truth_corners = corners @ affine[:, :2].T + affine[:, 2]
    assert (truth_corners >= (x, y)).all() and (truth_corners <= (x + w, y + h)).all()
    span = truth_corners.max(axis=0) - truth_corners.min(axis=0)
    assert w * h < 4.0 * span[0] * span[1]  # the cup's box and its margin, not the frame
    coarse = locator.locate(scene)
    full = ObjectLocator(cup, SiftConfig(coarse_scale=0.0)).locate(scene)
    assert coarse is not None and full is not None
    assert np.hypot(*(coarse.center - full.center)) < 1.0


def test_without_a_coarse_box_the_whole_frame_is_searched(tmp_path):
    # when the coarse pass finds no box (here: it may not propose any), the
    # full-resolution search of the whole frame still finds the cup
    path = np.column_stack([np.full(3, 200.0), np.full(3, 420.0)])
    truth = render_video(tmp_path / "v.mp4", path, rng=np.random.default_rng(4))
    capture = cv2.VideoCapture(str(tmp_path / "v.mp4"))
    ok, frame = capture.read()
    capture.release()
    locator = ObjectLocator(object_template(), SiftConfig(coarse_min_inliers=10**6))
    coarse_features = locator._frame_features(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), None,
                                              locator.config.coarse_scale)
    assert ok and locator._coarse_box(coarse_features, locator.template_points,
                                      locator.template_descriptors) is None
    found = locator.locate(frame)
    assert found is not None and np.hypot(*(found.center - truth.object_center[0])) < 3.0


def test_coarse_matches_are_one_to_one() -> None:
    from perception.sift import _one_to_one

    matches = [cv2.DMatch(0, 5, 3.0), cv2.DMatch(1, 5, 1.0), cv2.DMatch(2, 6, 2.0)]
    kept = sorted((m.queryIdx, m.trainIdx) for m in _one_to_one(matches))
    assert kept == [(1, 5), (2, 6)]


def test_a_large_template_is_reduced_and_mapped_back(cup):
    # a 600 px photograph of an object seen at 150 px: keypoints are found on
    # the template reduced to 200 px, and results are in the photograph's pixels
    big = cv2.resize(cup, None, fx=2.0, fy=2.0, interpolation=cv2.INTER_CUBIC)
    locator = ObjectLocator(big)
    h, w = big.shape[:2]
    points = locator.template_points
    assert points.min() >= -0.5 and (points.max(axis=0) <= (w - 0.5, h - 0.5)).all()
    assert points[:, 0].max() - points[:, 0].min() > 0.6 * w
    scene = textured_scene(np.random.default_rng(11))
    affine = paste_similarity(scene, big, 20.0, 0.25, (300.0, 260.0))
    found = locator.locate(scene)
    truth = affine @ np.array([w / 2, h / 2, 1.0])
    assert found is not None and np.hypot(*(found.center - truth)) < 3.0
    whole = ObjectLocator(big, SiftConfig(template_sides_px=(10_000,)))
    assert len(whole.template_points) > len(points)


def _webcam_view(cup: np.ndarray, rng: np.random.Generator, scale: float,
                 mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """The cup on a textured table as a soft, compressed (and maybe mirrored) webcam shows it."""
    scene = textured_scene(rng)
    affine = paste_similarity(scene, cup, 0.0, scale, (330.0, 260.0))
    h, w = cup.shape[:2]
    center = affine @ np.array([w / 2, h / 2, 1.0])
    frame = cv2.GaussianBlur(scene, (0, 0), 1.3)
    _, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, 40])
    frame = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)
    if mirror:
        frame = cv2.flip(frame, 1)
        center = np.array([frame.shape[1] - 1 - center[0], center[1]])
    return frame, center


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("scale", [0.35, 0.6])
def test_a_soft_compressed_small_or_mirrored_cup_is_found(cup, scale, mirror):
    # a selfie view mirrors the cup; webcam softness and JPEG 40 cost keypoints;
    # a cup of about 90 px holds few (issue 8: never found before)
    frame, center = _webcam_view(cup, np.random.default_rng(7), scale, mirror)
    found = ObjectLocator(cup, SiftConfig(outline=False)).locate(frame)
    assert found is not None and np.hypot(*(found.center - center)) < 6.0
    if mirror:
        # SIFT alone: the outline pass finds the cup's colours here too
        assert ObjectLocator(cup, SiftConfig(mirrored=False, outline=False)).locate(frame) is None


def test_fewer_inliers_are_needed_for_a_smaller_object():
    config = SiftConfig()
    assert config.inliers_needed(300.0) == config.min_inliers
    assert config.inliers_needed(84.0) == 6 == config.inliers_needed(20.0)
    assert config.inliers_needed(120.0) < config.min_inliers


def test_an_unchanged_template_file_is_read_once(tmp_path, cup):
    # track checks the template before the run and uses it in the run
    path = tmp_path / "cup.png"
    cv2.imwrite(str(path), cup)
    first = ObjectLocator.from_image_file(path)
    assert ObjectLocator.from_image_file(path) is first
    cv2.imwrite(str(path), cv2.flip(cup, 1))  # another picture in the same file
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    second = ObjectLocator.from_image_file(path)
    assert second is not first
    assert ObjectLocator.from_image_file(path, SiftConfig(ratio=0.7)) is not second


@pytest.mark.parametrize("seed", [0, 1])
def test_a_small_soft_squashed_cup_is_found_by_the_enlarged_search(tmp_path, seed):
    # a cup 78 px tall, squashed to 0.85 of its template's aspect, blurred and
    # JPEG-compressed as a webcam shows it: too few keypoints at the frame's
    # resolution; the small-object pass (its place proposed by the template's
    # look, then SIFT on the box enlarged 2x) finds it
    from datasets.synthetic_video import VideoConfig

    config = VideoConfig(object_scale=0.24, object_aspect=0.85, blur_sigma=1.2, jpeg_quality=45)
    path = np.column_stack([np.full(3, 560.0), np.full(3, 440.0)])
    truth = render_video(tmp_path / "v.mp4", path, config, rng=np.random.default_rng(seed))
    capture = cv2.VideoCapture(str(tmp_path / "v.mp4"))
    ok, frame = capture.read()
    capture.release()
    template = object_template(config)
    assert ok and ObjectLocator(template, SiftConfig(upscale=1.0, outline=False)).locate(
        frame) is None
    found = ObjectLocator(template, SiftConfig(outline=False)).locate(frame)
    assert found is not None and np.hypot(*(found.center - truth.object_center[0])) < 3.0
