"""The camera features of the steps: where the hand arrives relative to the object."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.session import CameraStream, Session
from tasks.steps import extract_steps
from tests.tasks.test_grasp_event import _approach


def camera_session(direction: str, object_side: float, mirrored: bool = False) -> Session:
    center, box, corners, _ = _approach(object_side, direction, held=10, moved=10)
    if mirrored:  # a selfie view: the same reach seen from the other side
        center, corners = center * (-1, 1) + (640, 0), corners * (-1, 1) + (640, 0)
        box = np.column_stack([center - box[:, 2:] / 2, box[:, 2:]])
    n = len(center)
    cam = CameraStream(np.arange(n) / 30.0, center, box, center.copy(), np.zeros(n, bool),
                       corners.mean(axis=1), corners, np.full(n, 20), (640, 480))
    return Session(name=f"{direction}-{object_side}", camera=cam)


@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("object_side", [80.0, 200.0])
@pytest.mark.parametrize("direction, kind", [("top", 1), ("side", 2)])
def test_the_approach_is_over_the_object_for_a_top_grasp_beside_it_for_a_side_one(
        direction: str, kind: int, object_side: float, mirrored: bool) -> None:
    steps = extract_steps(camera_session(direction, object_side, mirrored))
    approach = steps.counts["approach"]
    assert approach.shape == (len(steps.names), 3)  # none, over, beside
    assert (approach.sum(axis=1) == 1).all()
    grasped = np.flatnonzero(approach[:, 0] == 0)
    # "none" until the step holding the grasp, then where the hand arrived, to the end
    assert grasped.size and (grasped == np.arange(grasped[0], len(steps.names))).all()
    assert (approach[grasped, kind] == 1).all()
    grasp_t = [e[1] for e in steps.events if e[0] == "grasp"][0]
    assert steps.t_end[grasped[0]] >= grasp_t and \
        (grasped[0] == 0 or steps.t_end[grasped[0] - 1] < grasp_t)


def test_no_grasp_no_approach() -> None:
    session = camera_session("top", 120.0)
    cam = session.camera
    assert cam is not None
    cam.object_corners[:] = np.nan
    cam.object_center[:] = np.nan
    approach = extract_steps(session).counts["approach"]
    assert (approach[:, 0] == 1).all()
