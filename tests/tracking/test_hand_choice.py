"""Telling the acting hand from resting skin (tracking.hand_choice) on drawn frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.constraints import KinematicConstraints
from perception.skin import SkinModel
from tracking.hand_choice import HandChoiceConfig, HandChooser

SIZE = (640, 480)
FACE = (290, 20, 60, 60)
SKIN_BGR = (120, 150, 210)


def skin_model() -> SkinModel:
    rng = np.random.default_rng(0)
    patch = np.clip(np.array(SKIN_BGR) + rng.normal(0, 6, (40, 40, 3)), 0, 255)
    return SkinModel().fit_image(patch.astype(np.uint8))


def scene(hands: list[tuple[float, float]], box: tuple[int, int] | None = None,
          gain: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """A green table with skin-coloured hands (ellipses) and maybe a skin box."""
    frame = np.full((SIZE[1], SIZE[0], 3), (100, 120, 95), np.uint8)
    frame[:150] = (150, 140, 130)
    for x, y in hands:
        cv2.ellipse(frame, (int(x), int(y)), (28, 36), 0, 0, 360, SKIN_BGR, -1)
        for k in range(4):  # fingers, so that a hand does not fill its box
            cv2.line(frame, (int(x) - 18 + 12 * k, int(y) - 30),
                     (int(x) - 20 + 13 * k, int(y) - 62), SKIN_BGR, 7)
    if box is not None:
        cv2.rectangle(frame, box, (box[0] + 70, box[1] + 45), SKIN_BGR, -1)
    return cv2.transform(frame, np.diag(gain))


def chooser(hand: str = "auto") -> HandChooser:
    skin = skin_model()
    limits = KinematicConstraints.default().hand_limits(FACE, SIZE)
    return HandChooser(HandChoiceConfig(hand=hand), skin, skin.threshold(), SIZE, limits,
                       FACE, FACE[0] + FACE[2] / 2)


def test_a_resting_hand_is_left_for_the_one_that_moves() -> None:
    resting, start = (120.0, 380.0), (300.0, 400.0)
    choice = chooser()
    choice.observe(scene([resting, start]), None)
    tracked = (int(resting[0]) - 30, int(resting[1]) - 70, 60, 110)  # the wrong one
    taken = None
    for k in range(1, 15):
        moving = (start[0] + 6 * k, start[1] - 5 * k)
        choice.observe(scene([resting, moving]), tracked)
        taken = choice.choose(tracked) or taken
        if taken is not None:
            break
    assert taken is not None and k <= 6
    assert np.hypot(*(taken.moving_center - moving)) < 40


def test_nothing_is_taken_while_the_tracked_hand_moves_too() -> None:
    choice = chooser()
    choice.observe(scene([(120, 380), (300, 400)]), None)
    for k in range(1, 12):
        a, b = (120 + 5 * k, 380 - 4 * k), (300 + 6 * k, 400 - 5 * k)
        tracked = (int(a[0]) - 30, int(a[1]) - 70, 60, 110)
        choice.observe(scene([a, b]), tracked)
        assert choice.choose(tracked) is None


def test_the_tracked_hand_is_kept_while_it_pauses_at_the_object_and_the_other_moves() -> None:
    # Every grasp has a pause (load, hold); a second hand or a bare forearm moving
    # meanwhile must not take the window (a change that counted the paused hand as
    # "still" switched every 3 looked-at frames here, and lost the acting hand on
    # plain videos with a second hand passing by; the lead's review, 2026-12-15).
    other_start = (120.0, 400.0)
    choice = chooser()
    choice.observe(scene([other_start]), None)
    path = [(560.0 - 16 * k, 420.0 - 10 * k) for k in range(10)]
    for x, y in path:
        window = (int(x) - 30, int(y) - 70, 60, 110)
        choice.observe(scene([other_start, (x, y)]), window)
        choice.choose(window)
    rest = path[-1]
    window = (int(rest[0]) - 30, int(rest[1]) - 70, 60, 110)
    taken = []
    for k in range(1, 15):
        other = (other_start[0] + 14 * k, other_start[1] - 4 * k)
        choice.observe(scene([other, rest]), window)
        if (blob := choice.choose(window)) is not None:
            taken.append((k, blob.moving_center.round().tolist()))
    assert not taken, taken


def test_a_skin_box_is_not_the_first_choice_nor_the_object() -> None:
    choice = chooser()
    choice.observe(scene([(300.0, 400.0)], box=(420, 300)), None)
    first = choice.first()
    assert first is not None and abs(first.center[0] - 300) < 20
    # a skin-coloured object's box is never taken
    hand_box = (260, 330, 80, 110)
    assert choice.first(avoid=hand_box) is not None
    assert abs(choice.first(avoid=hand_box).center[0] - 455) < 20  # the box then


def test_white_balance_drift_is_no_motion() -> None:
    choice = chooser()
    hands = [(120.0, 380.0), (300.0, 400.0)]
    choice.observe(scene(hands), None)
    for gain in ((1.1, 1.0, 0.9), (0.85, 1.0, 1.12), (1.2, 1.15, 1.1)):
        choice.observe(scene(hands, gain=gain), None)
        assert choice.moving.mean() < 0.01, gain
        assert len(choice.blobs) == 2


def test_resting_skin_is_suppressed_outside_the_tracked_window() -> None:
    choice = chooser()
    hands = [(120.0, 380.0), (300.0, 400.0)]
    tracked = (270, 330, 60, 110)
    for _ in range(12):
        choice.observe(scene(hands), tracked)
    work = np.full((240, 320), 200, np.uint8)
    choice.suppress(work, 2, tracked)
    assert work[380 // 2, 120 // 2] == 0  # the resting hand
    assert work[400 // 2, 300 // 2] == 200  # the tracked one


@pytest.mark.parametrize("region", [(40, 150, 60, 60), (0, 0, 320, 240), (301, 229, 19, 11),
                                    (55, 181, 7, 3)])
def test_suppressing_in_the_search_region_only_is_the_same(region: tuple[int, ...]) -> None:
    # the map is zero outside the tracker's search region: suppressing only
    # there (a twentieth of the map) must zero exactly what the whole map would
    choice = chooser()
    hands = [(120.0, 380.0), (300.0, 400.0)]
    tracked = (270, 330, 60, 110)
    for _ in range(12):
        choice.observe(scene(hands), tracked)
    x, y, w, h = region
    work = np.zeros((240, 320), np.uint8)
    work[y : y + h, x : x + w] = np.random.default_rng(1).integers(1, 256, (h, w))
    whole, part = work.copy(), work.copy()
    choice.suppress(whole, 2, tracked)
    choice.suppress(part, 2, tracked, (x, y, w, h))
    assert (whole != work).any() or region == (301, 229, 19, 11)
    assert (part == whole).all()


def test_resting_skin_in_the_tracked_window_is_suppressed_once_the_hand_moves() -> None:
    # the acting hand starts beside a resting hand and a skin box, and the
    # tracked window (grown over them, as CAMShift's does) holds all three
    resting, start, box = (230.0, 400.0), (320.0, 400.0), (360, 300)
    tracked = (180, 280, 260, 180)
    choice = chooser()
    for _ in range(12):
        choice.observe(scene([resting, start], box=box), tracked)
    work = np.full((240, 320), 200, np.uint8)
    choice.suppress(work, 2, tracked)
    # nothing in the window moves: the hand may be resting there, all is kept
    assert work[400 // 2, 230 // 2] == 200 and work[400 // 2, 320 // 2] == 200
    for k in range(1, 4):
        choice.observe(scene([resting, (start[0] + 4 * k, start[1] - 3 * k)], box=box), tracked)
    work = np.full((240, 320), 200, np.uint8)
    choice.suppress(work, 2, tracked)
    assert work[400 // 2, 230 // 2] == 0  # the resting hand
    assert work[320 // 2, 395 // 2] == 0  # the box
    # the moving hand is kept whole, also where it still covers its old place
    assert work[(400 - 9) // 2, (320 + 12) // 2] == 200
    assert work[400 // 2, 320 // 2] == 200


@pytest.mark.parametrize("hand, x", [("right", 120.0), ("left", 500.0)])
def test_hand_option_keeps_to_one_side_of_the_face(hand: str, x: float) -> None:
    # a camera facing the subject sees the right hand left of the face
    choice = chooser(hand)
    choice.observe(scene([(120.0, 380.0), (500.0, 380.0)]), None)
    first = choice.first()
    assert first is not None and abs(first.center[0] - x) < 25
    with pytest.raises(ValueError, match="hand: expected one of auto, left, right"):
        HandChoiceConfig(hand="both")


def test_a_skin_coloured_object_zeroed_in_the_scene_map_is_not_one_blob_with_the_hand() -> None:
    # the hand reaching a skin-coloured box: one blob centred in the box,
    # which is never taken (avoid) - unless the box is zeroed first, as the
    # frame tracker does where the object still looks as it did
    box = (380, 300, 70, 45)
    frame = scene([(400.0, 350.0)], box=box[:2])

    def zero(frame: np.ndarray, prob: np.ndarray, step: int) -> None:
        x, y, w, h = box
        prob[y // step : -(-(y + h) // step), x // step : -(-(x + w) // step)] = 0

    merged = chooser()
    merged.observe(frame, None)
    assert len(merged.blobs) == 1 and merged.first(avoid=box) is None
    split = chooser()
    split.observe(frame, None, zero)
    taken = split.first(avoid=box)
    assert taken is not None and np.hypot(*(taken.center - (400.0, 360.0))) < 15
