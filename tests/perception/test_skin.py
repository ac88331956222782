"""Skin model: faces found by the Haar cascade, hue histogram, back-projection."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from perception.errors import ImageReadError, PerceptionError
from perception.skin import NoFaceFound, SkinConfig, SkinModel, find_faces, inner_box

skimage_data = pytest.importorskip("skimage.data")


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    return cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR)


def test_finds_the_astronaut_face(astronaut: np.ndarray) -> None:
    faces = find_faces(astronaut)
    assert len(faces) == 1
    x, y, w, h = faces[0]
    # the face of skimage's astronaut photograph lies around (225, 115)
    assert abs(x + w / 2 - 225) < 20 and abs(y + h / 2 - 115) < 20


def test_histogram_from_faces_and_back_projection(astronaut: np.ndarray) -> None:
    model = SkinModel().fit_faces([astronaut, astronaut])
    hist = model.histogram_
    assert hist is not None and hist.shape == (30,)
    assert hist.sum() == pytest.approx(1.0)
    # skin hue is orange-red: OpenCV hue 0-30, the first few bins of 6 each
    assert hist[:5].sum() > 0.9
    prob = model.back_project(astronaut)
    assert prob.dtype == np.uint8 and prob.shape == astronaut.shape[:2]
    assert prob.max() == 255  # 002: scaled by 255 / max(q)
    x, y, w, h = inner_box(model.face_boxes_[0], 0.6)
    face_mean = prob[y : y + h, x : x + w].mean()
    assert face_mean > 120
    assert prob.mean() < face_mean / 3


def test_low_saturation_and_value_are_masked() -> None:
    model = SkinModel().fit_image(np.full((10, 10, 3), (120, 150, 200), np.uint8))
    grey = np.full((4, 4, 3), 128, np.uint8)
    dark = np.full((4, 4, 3), (5, 10, 20), np.uint8)
    assert model.back_project(grey).max() == 0
    assert model.back_project(dark).max() == 0
    assert model.back_project(np.full((4, 4, 3), (120, 150, 200), np.uint8)).min() == 255


def test_no_face_tells_how_to_give_skin() -> None:
    frames = [np.full((240, 320, 3), 90, np.uint8)] * 3
    with pytest.raises(NoFaceFound, match=r"clip.mp4: expected a frontal face.*--skin IMAGE"):
        SkinModel().fit_faces(frames, source="clip.mp4")


def test_fit_image_with_mask_uses_only_masked_pixels() -> None:
    image = np.zeros((20, 20, 3), np.uint8)
    image[:, :10] = (120, 150, 200)  # skin-like
    image[:, 10:] = (200, 120, 40)  # blue
    mask = np.zeros((20, 20), np.uint8)
    mask[:, :10] = 1
    model = SkinModel().fit_image(image, mask)
    prob = model.back_project(image)
    assert prob[:, :10].min() == 255 and prob[:, 10:].max() == 0


def test_save_load_round_trip(tmp_path, astronaut: np.ndarray) -> None:
    model = SkinModel(SkinConfig(min_saturation=50)).fit_faces([astronaut])
    path = tmp_path / "skin.json"
    model.save(path)
    loaded = SkinModel.load(path)
    assert loaded.config == model.config
    np.testing.assert_allclose(np.asarray(loaded.histogram_), np.asarray(model.histogram_))
    np.testing.assert_array_equal(loaded.back_project(astronaut), model.back_project(astronaut))


def test_load_errors(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PerceptionError, match=r"bad.json:1: expected a JSON skin model"):
        SkinModel.load(bad)
    short = tmp_path / "short.json"
    short.write_text(json.dumps({"format": "prehension.skin", "version": 1, "config": {},
                                 "histogram": [1, 2]}))
    with pytest.raises(PerceptionError, match=r"short.json: field 'histogram': expected 30"):
        SkinModel.load(short)
    with pytest.raises(PerceptionError, match="missing.json: cannot read skin model"):
        SkinModel.load(tmp_path / "missing.json")


def test_unfitted_and_bad_input() -> None:
    with pytest.raises(PerceptionError, match="not fitted"):
        SkinModel().back_project(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(PerceptionError, match="uint8 BGR image"):
        SkinModel().fit_image(np.zeros((4, 4), np.float32))
    with pytest.raises(PerceptionError, match="expected coloured pixels"):
        SkinModel().fit_image(np.full((4, 4, 3), 128, np.uint8))


def test_faces_the_filter_rejects_are_not_learned(astronaut: np.ndarray) -> None:
    with pytest.raises(NoFaceFound, match="expected a frontal face in the first 1 frames"):
        SkinModel().fit_faces([astronaut], accept=lambda box, size: False)
    model = SkinModel().fit_faces([astronaut], accept=lambda box, size: size == (512, 512))
    assert len(model.face_boxes_) == 1


def test_no_face_found_lives_in_errors_and_faces_are_searched_in_a_region() -> None:
    from perception import errors
    from tracking import errors as tracking_errors

    assert NoFaceFound is errors.NoFaceFound is tracking_errors.NoFaceFound
    astronaut = cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR)
    (x, y, w, h), *_ = find_faces(astronaut)
    inside = find_faces(astronaut, region=(x - 40, y - 30, w + 80, h + 60))
    assert inside and abs(inside[0][0] - x) <= 4 and abs(inside[0][1] - y) <= 4
    assert find_faces(astronaut, region=(0, 400, 512, 112)) == []


def test_skin_threshold_follows_the_model() -> None:
    rng = np.random.default_rng(1)

    def model(spread: float) -> SkinModel:
        hsv = np.stack([np.clip(rng.normal(10, spread, (60, 60)), 0, 179),
                        np.full((60, 60), 150.0), np.full((60, 60), 200.0)], axis=-1)
        bgr = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2BGR)
        return SkinModel().fit_image(bgr)

    narrow, broad = model(1.0), model(8.0)
    # the bins holding 90 % of a broad model's skin reach far less likely hues
    assert broad.threshold(0.9) < narrow.threshold(0.9)
    assert 1 <= broad.threshold(0.9) <= 255 and narrow.threshold(1.0) >= 1
    assert narrow.threshold(0.5) == 255
    with pytest.raises(ValueError, match="coverage"):
        narrow.threshold(0.0)


def test_from_file_takes_a_saved_model_or_an_image_of_skin(tmp_path) -> None:
    image = np.zeros((20, 20, 3), np.uint8)
    image[:] = (120, 150, 200)  # skin-like
    cv2.imwrite(str(tmp_path / "skin.png"), image)
    from_image = SkinModel.from_file(tmp_path / "skin.png")
    assert from_image.back_project(image).min() == 255
    from_image.save(tmp_path / "skin.json")
    np.testing.assert_allclose(np.asarray(SkinModel.from_file(tmp_path / "skin.json").histogram_),
                               np.asarray(from_image.histogram_))
    (tmp_path / "noise.png").write_bytes(b"not an image")
    with pytest.raises(ImageReadError, match=r"noise.png: expected an image of skin .*"
                                             r"undecodable"):
        SkinModel.from_file(tmp_path / "noise.png")
    with pytest.raises(ImageReadError, match=r"gone.png: expected an image of skin.*cannot read"):
        SkinModel.from_file(tmp_path / "gone.png")


def test_a_grey_false_face_does_not_hide_the_real_one(monkeypatch) -> None:
    # A Haar false positive on something grey (a white rocket on a poster,
    # found by the independent webcam check) was the largest box in every
    # frame; its inner part has no reliable hue, so every frame was skipped
    # and a video with a clear face was refused.
    frame = np.full((240, 320, 3), 128, np.uint8)
    frame[20:120, 150:250] = 200  # the grey "face"
    frame[30:90, 40:100] = (120, 150, 200)  # the skin-coloured one
    boxes = [(150, 20, 100, 100), (40, 30, 60, 60)]
    monkeypatch.setattr("perception.skin.find_faces", lambda *args, **kwargs: boxes)
    model = SkinModel().fit_faces([frame] * 3, source="clip.mp4")
    assert model.face_boxes_ and set(model.face_boxes_) == {boxes[1]}
    assert model.back_project(np.full((4, 4, 3), (120, 150, 200), np.uint8)).min() == 255
