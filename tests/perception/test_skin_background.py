"""The skin model set against the scene's colours (issue 8 item 2)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets.synthetic_video import VideoConfig, simulate_video, template_path
from perception.skin import RATIO_THRESHOLD, SkinModel
from tracking.video import TrackConfig, track_video


def _skin_patch(h: float, s: float, v: float, size: int = 40) -> np.ndarray:
    hsv = np.zeros((size, size, 3), np.uint8)
    hsv[:] = (h, s, v)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def test_a_scene_colour_at_skin_hue_is_background() -> None:
    # skin (hue 10, saturation 52: pale, under the hue model's grey floor of
    # 60) on a table of the same hue but less saturated (20)
    skin = SkinModel().fit_image(np.vstack([_skin_patch(10, 52, 200), _skin_patch(10, 90, 180)]))
    table = _skin_patch(11, 20, 210, size=200)
    scene = table.copy()
    scene[80:120, 80:120] = _skin_patch(10, 52, 200)
    against = skin.against_background(scene, [(80, 80, 40, 40)])
    assert skin.background_hs_ is None and against.background_hs_ is not None  # a new model
    assert against.threshold() == RATIO_THRESHOLD
    prob = against.back_project(scene)
    assert prob[90:110, 90:110].min() >= RATIO_THRESHOLD  # pale skin is skin
    assert prob[:60].max() == 0  # the table is not
    # the hue model alone misses the pale skin: its saturation is under the floor
    assert skin.back_project(scene)[90:110, 90:110].max() == 0


def test_a_colour_neither_the_face_nor_the_first_frame_holds_is_not_skin() -> None:
    # a blue sleeve or a green box brought into a pale-wood scene: seen in
    # neither distribution, the ratio of two zeros must not read as skin
    skin = SkinModel().fit_image(_skin_patch(10, 120, 200))
    against = skin.against_background(_skin_patch(15, 40, 200, size=100))
    for h, s, v in ((110, 200, 150), (60, 200, 150), (150, 170, 180)):
        assert against.back_project(_skin_patch(h, s, v)).max() == 0, (h, s, v)
    assert against.back_project(_skin_patch(10, 120, 200)).min() >= RATIO_THRESHOLD


def test_a_first_frame_with_no_colour_outside_the_face_still_gives_a_model() -> None:
    skin = SkinModel().fit_image(_skin_patch(10, 120, 200))
    grey = np.full((100, 100, 3), 128, np.uint8)
    against = skin.against_background(grey)
    assert against.back_project(_skin_patch(10, 120, 200)).min() >= RATIO_THRESHOLD
    assert against.back_project(_skin_patch(110, 200, 150)).max() == 0


def test_a_model_read_from_a_file_can_be_set_against_a_scene(tmp_path) -> None:
    skin = SkinModel().fit_image(_skin_patch(10, 120, 200))
    skin.save(tmp_path / "skin.json")
    loaded = SkinModel.load(tmp_path / "skin.json")
    assert loaded.skin_hs_ is not None and loaded.skin_hs_.sum() == pytest.approx(1.0)
    scene = _skin_patch(100, 120, 120, size=100)  # a blue room
    scene[40:60, 40:60] = _skin_patch(10, 120, 200, size=20)
    prob = loaded.against_background(scene).back_project(scene)
    assert prob[45:55, 45:55].min() >= RATIO_THRESHOLD and prob[:30].max() == 0


def test_webcam_scene_of_pale_skin_is_tracked(tmp_path: Path) -> None:
    # a drawn look of bench_track's (webcam, subject 2, trial 1, seed 21):
    # skin lighter than the face photograph under exposure and white-balance
    # drift; the hue model held the hand on 0.007 of its frames
    path = tmp_path / "webcam.mp4"
    truth = simulate_video(path, "pick-and-lift", "top", 2, 1, 21,
                           VideoConfig(variant="webcam", look="drawn"))
    template = cv2.imread(str(template_path(path)))

    def precision(config: TrackConfig) -> float:
        result = track_video(path, template_bgr=template, config=config)
        error = np.hypot(*(result.camera.center - truth.palm_center).T)
        return float(np.mean(np.nan_to_num(error, nan=np.inf) <= 20.0))

    assert precision(TrackConfig()) >= 0.9
    assert precision(TrackConfig(against_background=False)) < 0.5
