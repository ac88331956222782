"""Kinematic constraints: learned face/hand priors (002)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.constraints import KinematicConstraints, clip_box
from perception.errors import PerceptionError

FRAME = (640, 480)


def samples(n: int = 400, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    fw = rng.normal(60, 4, n)
    fc = np.column_stack([rng.normal(320, 10, n), rng.normal(70, 5, n)])
    faces = np.column_stack([fc - fw[:, None] / 2, fw, fw])
    offset = np.column_stack([rng.normal(-2.0, 0.5, n), rng.normal(5.0, 0.4, n)])
    size = np.column_stack([rng.normal(1.5, 0.1, n), rng.normal(1.6, 0.1, n)])
    hc = fc + offset * fw[:, None]
    hs = size * fw[:, None]
    hands = np.column_stack([hc - hs / 2, hs])
    return faces, hands


def test_fit_recovers_the_priors() -> None:
    faces, hands = samples()
    prior = KinematicConstraints().fit(faces, hands, FRAME)
    close = np.testing.assert_allclose
    close(np.asarray(prior.hand_offset_mean_), np.array([-2.0, 5.0]), atol=0.08)
    close(np.asarray(prior.hand_offset_std_), np.array([0.5, 0.4]), atol=0.06)
    close(np.asarray(prior.hand_size_mean_), np.array([1.5, 1.6]), atol=0.03)
    close(np.asarray(prior.face_center_mean_), np.array([0.5, 70 / 480]),
                               atol=0.01)
    assert prior.face_width_mean_ == pytest.approx(60 / 640, abs=0.003)


def test_initial_window_and_plausibility() -> None:
    faces, hands = samples()
    prior = KinematicConstraints().fit(faces, hands, FRAME)
    face = (290, 40, 60, 60)
    x, y, w, h = prior.initial_window(face, FRAME)
    assert abs(x + w / 2 - (320 - 2.0 * 60)) < 6
    assert abs(y + h / 2 - (70 + 5.0 * 60)) < 6
    assert prior.plausible_hand((x, y, w, h), face)
    assert not prior.plausible_hand((x, y, 3 * w, 3 * h), face)  # larger than a hand
    assert not prior.plausible_hand((600, 10, w, h), face)  # beside the face: never seen


def test_without_a_face_the_prior_face_is_used() -> None:
    prior = KinematicConstraints.default()
    box = prior.initial_window(None, FRAME)
    assert box == clip_box(box, FRAME)
    limits = prior.hand_limits(None, FRAME)
    assert (limits.min_size < limits.mean_size).all()
    assert (limits.mean_size < limits.max_size).all()


def test_errors() -> None:
    with pytest.raises(PerceptionError, match="not fitted"):
        KinematicConstraints().initial_window(None, FRAME)
    with pytest.raises(ValueError, match=r"face_boxes: expected an \(n, 4\) array"):
        KinematicConstraints().fit(np.zeros((3, 3)), np.zeros((3, 4)), FRAME)
    faces, hands = samples(10)
    with pytest.raises(ValueError, match="hand_boxes: expected 10 rows"):
        KinematicConstraints().fit(faces, hands[:5], FRAME)


def test_plausible_face_rejects_a_face_on_the_table() -> None:
    prior = KinematicConstraints.default()
    assert prior.plausible_face((290, 42, 60, 60), FRAME)
    assert not prior.plausible_face((211, 385, 76, 76), FRAME)  # a Haar hit on the hand
    assert not prior.plausible_face((100, 40, 400, 400), FRAME)  # far too large


def test_face_search_region_holds_every_plausible_face() -> None:
    prior = KinematicConstraints.default()
    x, y, w, h = prior.face_search_region(FRAME)
    assert (x, y, w) == (0, 0, 640) and h < 0.75 * FRAME[1]  # the table is left out
    rng = np.random.default_rng(3)
    kept = 0
    for _ in range(2000):
        side = int(rng.uniform(10, 200))
        box = (int(rng.uniform(-50, 640)), int(rng.uniform(-50, 480)), side, side)
        if prior.plausible_face(box, FRAME):
            kept += 1
            assert box[1] + box[3] <= y + h + 1, box  # bottom edge inside the region
    assert kept > 50
