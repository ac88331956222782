"""The grasp event of a camera track: the hand arrives at the object's outline."""

from __future__ import annotations

import numpy as np
import pytest

from tasks.grasp_event import GraspConfig, box_gap, grasp_frame, hand_stop_frame, outline_size

HAND = 60.0  # hand window side, px


def _square(center: np.ndarray, side: float) -> np.ndarray:
    """Corners (n, 4, 2) of squares of ``side`` around centres (n, 2)."""
    half = side / 2
    offsets = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return center[:, None, :] + offsets[None]


def _approach(object_side: float, direction: str, held: int = 10, moved: int = 0):
    """A min-jerk reach onto an object of ``object_side`` px from above or the side;
    the hand then holds still for ``held`` frames and moves with the object for
    ``moved`` frames. Returns centre, box, corners and the contact frame."""
    obj = np.array([320.0, 300.0])
    touch = obj - ((0, object_side / 2 + HAND / 2 - 10) if direction == "top"
                   else (object_side / 2 + HAND / 2 - 10, 0))
    start = touch - ((0, 200) if direction == "top" else (200, 0))
    u = np.linspace(0, 1, 40)
    s = u**3 * (10 - 15 * u + 6 * u**2)
    reach = start + s[:, None] * (touch - start)
    hold = np.repeat(touch[None], held, axis=0)
    carry = touch + np.arange(1, moved + 1)[:, None] * (4.0, 0.0)
    center = np.vstack([reach, hold, carry])
    n = len(center)
    box = np.column_stack([center - HAND / 2, np.full((n, 2), HAND)])
    obj_center = np.tile(obj, (n, 1))
    obj_center[len(reach) + held:] = obj + np.arange(1, moved + 1)[:, None] * (4.0, 0.0)
    contact = int(np.argmax(np.hypot(*(center - touch).T) < 1.0))
    return center, box, _square(obj_center, object_side), contact


@pytest.mark.parametrize("direction", ["top", "side"])
@pytest.mark.parametrize("object_side", [80.0, 140.0, 200.0])
def test_the_grasp_is_where_the_hand_arrives_for_any_size_and_approach(
        direction: str, object_side: float) -> None:
    center, box, corners, contact = _approach(object_side, direction)
    found = grasp_frame(center, box, corners)
    assert found is not None and abs(found - contact) <= 6


def test_a_hand_that_never_slows_grasps_when_the_object_starts_to_move() -> None:
    center, box, corners, contact = _approach(120.0, "side", held=0, moved=15)
    # no still frame: the hand carries the object off at once
    strict = GraspConfig(max_speed_hand_sizes=1e-6)
    found = grasp_frame(center, box, corners, strict)
    assert found is not None and abs(found - contact) <= 6


def test_passing_the_object_without_stopping_is_no_grasp() -> None:
    n = 60
    center = np.column_stack([np.linspace(100, 540, n), np.full(n, 180.0)])
    box = np.column_stack([center - HAND / 2, np.full((n, 2), HAND)])
    corners = _square(np.tile([320.0, 240.0], (n, 1)), 100.0)
    assert grasp_frame(center, box, corners) is None


def test_a_hand_resting_beside_the_object_has_not_grasped_it() -> None:
    # a small object near the start: the resting hand's window touches its box
    # and is still, but the grasp is where the hand arrives after the reach
    side = 80.0
    obj = np.array([320.0, 300.0])
    rest = obj + (-side / 2 - HAND / 2 + 5, side / 2 + HAND / 2 - 5)  # below left, touching
    touch = obj - (0, side / 2 + HAND / 2 - 10)  # on top
    way = obj + (-220, -120)
    u = np.linspace(0, 1, 30)[:, None]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    center = np.vstack([np.repeat(rest[None], 20, axis=0), rest + s * (way - rest),
                        way + s * (touch - way), np.repeat(touch[None], 10, axis=0)])
    n = len(center)
    box = np.column_stack([center - HAND / 2, np.full((n, 2), HAND)])
    corners = _square(np.tile(obj, (n, 1)), side)
    contact = 20 + 30 + int(np.argmax(np.hypot(*(center[50:] - touch).T) < 1.0))
    assert box_gap(box[:1], corners[:1])[0] == 0.0  # touching while it rests
    found = grasp_frame(center, box, corners)
    assert found is not None and abs(found - contact) <= 6, (found, contact)


@pytest.mark.parametrize("direction", ["top", "side"])
def test_without_the_object_the_grasp_is_where_the_hand_stops_on_its_reach(
        direction: str) -> None:
    # the object never located (a plain one): the hand alone says it, for a
    # hand that rests first, stops at the object, carries it off and returns
    center, box, corners, contact = _approach(120.0, direction, held=12, moved=20)
    rest = np.repeat(center[:1], 15, axis=0)
    back = center[-1] + np.linspace(0, 1, 30)[:, None] * (center[0] - center[-1])
    center = np.vstack([rest, center, back, np.repeat(center[:1], 10, axis=0)])
    box = np.column_stack([center - HAND / 2, np.full((len(center), 2), HAND)])
    missing = np.full((len(center), 4, 2), np.nan)
    found = grasp_frame(center, box, missing)
    assert found is not None and abs(found - (contact + 15)) <= 6, (found, contact + 15)
    assert hand_stop_frame(center, box) == found


def test_a_rest_after_entering_the_frame_is_not_the_grasp_without_the_object() -> None:
    # the hand comes in from the bottom edge, rests a second near it, then
    # reaches up to the object and holds it
    def ramp(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
        u = np.linspace(0, 1, n)[:, None]
        return a + u**3 * (10 - 15 * u + 6 * u**2) * (b - a)

    edge, rest, touch = np.array([320.0, 470.0]), np.array([320.0, 420.0]), np.array([320., 200.])
    center = np.vstack([ramp(edge, rest, 20), np.repeat(rest[None], 30, axis=0),
                        ramp(rest, touch, 40), np.repeat(touch[None], 15, axis=0)])
    box = np.column_stack([center - HAND / 2, np.full((len(center), 2), HAND)])
    found = hand_stop_frame(center, box)
    assert found is not None and abs(found - (20 + 30 + 40)) <= 6, found


def test_lost_frames_and_missing_object_give_no_grasp() -> None:
    center, box, corners, _ = _approach(120.0, "top")
    still = np.repeat(center[:1], 40, axis=0)  # a hand that never moves
    assert grasp_frame(still, np.column_stack([still - HAND / 2, np.full((40, 2), HAND)]),
                       np.full((40, 4, 2), np.nan)) is None
    center[30:], box[30:] = np.nan, np.nan
    assert grasp_frame(center, box, corners) is None
    assert grasp_frame(center[:0], box[:0], corners[:0]) is None


def test_gap_between_window_and_outline() -> None:
    corners = _square(np.array([[100.0, 100.0]]), 20.0)  # 90..110
    boxes = np.array([[120.0, 95.0, 10, 10], [100.0, 100.0, 5, 5], [113.0, 114.0, 5, 5]])
    np.testing.assert_allclose(box_gap(boxes, np.repeat(corners, 3, axis=0)), [10.0, 0.0, 5.0])


def test_outline_size_is_the_root_of_the_area() -> None:
    square = np.array([[[0, 0], [10, 0], [10, 10], [0, 10]]], dtype=float)
    assert outline_size(square)[0] == 10.0



def _from_the_right(object_side: float, held: int, moved: int = 0):
    """A reach from the right to above an object (a top grasp seen from the
    front); the palm then holds still and carries the object right. A large
    object's box meets the hand window while the palm is still far out."""
    obj = np.array([320.0, 300.0])
    touch = obj - (0, object_side / 2)
    start = touch + (260.0, 60.0)
    u = np.linspace(0, 1, 40)[:, None]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    carry = touch + np.arange(1, moved + 1)[:, None] * (4.0, 0.0)
    center = np.vstack([start + s * (touch - start), np.repeat(touch[None], held, axis=0), carry])
    obj_center = np.tile(obj, (len(center), 1))
    obj_center[40 + held:] = obj + np.arange(1, moved + 1)[:, None] * (4.0, 0.0)
    contact = int(np.argmax(np.hypot(*(center - touch).T) < 1.0))
    return center, _square(obj_center, object_side), contact


def test_a_reach_that_stalls_for_one_step_far_out_has_not_arrived() -> None:
    # the tracked window jumps ahead onto the rim and lags back: one still step
    # of four frames while the palm is 60 px out and its window already
    # overlaps the object's box; the grasp is where it arrives and stays
    center, corners, contact = _from_the_right(200.0, held=15)
    stall = int(np.argmax(np.hypot(*(center - center[contact]).T) < 60.0))
    center[stall + 1 : stall + 5] = center[stall]
    box = np.column_stack([center - HAND / 2, np.full((len(center), 2), HAND)])
    assert box_gap(box[stall:stall + 1], corners[stall:stall + 1])[0] == 0.0
    found = grasp_frame(center, box, corners)
    assert found is not None and abs(found - contact) <= 6, (found, contact)


def test_a_short_reach_to_a_cup_near_the_start_is_a_grasp() -> None:
    # the hand rests, then reaches less than a hand size (0.85) to a small cup
    obj = np.array([320.0, 300.0])
    touch = obj - (80.0 / 2 + HAND / 2 - 10, 0)
    rest = touch - (0.85 * HAND, 0)
    u = np.linspace(0, 1, 25)[:, None]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    center = np.vstack([np.repeat(rest[None], 30, axis=0), rest + s * (touch - rest),
                        np.repeat(touch[None], 15, axis=0)])
    n = len(center)
    box = np.column_stack([center - HAND / 2, np.full((n, 2), HAND)])
    corners = _square(np.tile(obj, (n, 1)), 80.0)
    contact = 30 + int(np.argmax(np.hypot(*(center[30:] - touch).T) < 1.0))
    found = grasp_frame(center, box, corners)
    assert found is not None and abs(found - contact) <= 6, (found, contact)


def test_the_grasp_before_a_move_is_where_the_hand_arrived_not_where_boxes_first_met() -> None:
    # the window overlaps the outline's box from far out; the hand never stops
    # (it carries the object off at once), so the grasp comes from the
    # object's move: back from its onset only over the frames where the hand
    # was near where it moved the object from, not to where the boxes met
    center, corners, contact = _from_the_right(200.0, held=0, moved=15)
    box = np.column_stack([center - HAND / 2, np.full((len(center), 2), HAND)])
    strict = GraspConfig(max_speed_hand_sizes=1e-6)
    overlap = int(np.argmax(box_gap(box, corners) == 0.0))
    assert contact - overlap > 10
    found = grasp_frame(center, box, corners, strict)
    assert found is not None and abs(found - contact) <= 6, (found, contact, overlap)


def test_a_rest_beside_the_object_before_the_reach_to_it_is_not_the_grasp() -> None:
    # the hand enters from the frame's edge and rests beside the cup (its
    # window touching the cup's box) for 40 frames, then reaches on to the
    # cup, holds it and carries it off: the grasp is the second arrival
    side = 140.0
    obj = np.array([320.0, 300.0])
    rest = obj + (-side / 2 - HAND / 2 + 5, side / 2 + HAND / 2 - 5)  # below left
    touch = obj - (0, side / 2 + HAND / 2 - 25)  # on top
    edge = rest - (200.0, 0)
    u = np.linspace(0, 1, 25)[:, None]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    carry = touch + np.arange(1, 16)[:, None] * (0.0, -4.0)
    center = np.vstack([edge + s * (rest - edge), np.repeat(rest[None], 40, axis=0),
                        rest + s * (touch - rest), np.repeat(touch[None], 10, axis=0), carry])
    n = len(center)
    box = np.column_stack([center - HAND / 2, np.full((n, 2), HAND)])
    obj_center = np.tile(obj, (n, 1))
    obj_center[n - 15:] = obj + np.arange(1, 16)[:, None] * (0.0, -4.0)
    corners = _square(obj_center, side)
    contact = 65 + int(np.argmax(np.hypot(*(center[65:] - touch).T) < 1.0))
    assert box_gap(box[30:31], corners[30:31])[0] == 0.0  # touching while it rests
    found = grasp_frame(center, box, corners)
    assert found is not None and abs(found - contact) <= 6, (found, contact)


def test_a_window_of_zero_width_does_not_break_the_reach_test() -> None:
    # a camera session's hand box may be degenerate (w or h 0): its hand size
    # is 0, so "moved 0.75 hand sizes" holds at the first frame, which has no
    # earlier frame to compare with
    center, box, corners, _ = _approach(80.0, "side")
    box[:, 2] = 0.0
    grasp_frame(center, box, corners)  # no ValueError
