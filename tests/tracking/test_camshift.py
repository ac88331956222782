"""CAMShift tracker on synthetic skin maps with ground truth."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import pytest

from perception.constraints import KinematicConstraints
from tracking.camshift import CamshiftConfig, CamshiftTracker
from tracking.holt import HoltPredictor
from tracking.kalman import KalmanPredictor

SIZE = (640, 480)
FACE = (290, 40, 60, 60)


def blob_map(center: Sequence[float] | np.ndarray | None, *, axes=(30, 40), extra=()) -> np.ndarray:
    """A uint8 skin map with a hand-like ellipse and optional extra filled shapes."""
    prob = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    if center is not None:
        cv2.ellipse(prob, (int(center[0]), int(center[1])), axes, 0, 0, 360, 220, -1)
    for draw in extra:
        draw(prob)
    return prob


def path(n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([150 + 300 * t, 400 - 200 * np.sin(np.pi * t)])


def tracker(predictor=None) -> CamshiftTracker:
    constraints = KinematicConstraints.default()
    tr = CamshiftTracker(CamshiftConfig(), predictor or HoltPredictor(0.7, 0.3), constraints, FACE)
    return tr


@pytest.mark.parametrize("make", [lambda: HoltPredictor(0.7, 0.3), lambda: KalmanPredictor()])
def test_follows_a_moving_hand(make) -> None:
    truth = path(40)
    tr = tracker(make())
    tr.start((120, 360, 60, 80))
    errors = []
    for c in truth:
        obs = tr.update(blob_map(c))
        assert not obs.lost
        errors.append(np.hypot(*(obs.center - c)))
    assert max(errors) < 3.0


def test_face_exclusion_keeps_the_hand() -> None:
    # the hand passes right beside a face-sized skin blob; CAMShift alone is pulled onto it
    face_box = (300, 180, 70, 80)

    def face(prob: np.ndarray) -> None:
        cv2.rectangle(prob, face_box[:2], (face_box[0] + 70, face_box[1] + 80), 255, -1)

    truth = np.column_stack([np.linspace(150, 500, 30), np.full(30, 290.0)])
    results = {}
    for excluded in ((), (face_box,)):
        tr = tracker()
        tr.start((120, 250, 60, 80))
        worst = 0.0
        for c in truth:
            obs = tr.update(blob_map(c, extra=[face]), exclude_boxes=excluded)
            worst = max(worst, np.inf if obs.lost else np.hypot(*(obs.center - c)))
        results[bool(excluded)] = worst
    assert results[True] < 8.0, results
    assert results[False] > 15.0, results


def test_loss_is_bridged_and_recovered() -> None:
    truth = np.column_stack([np.linspace(100, 400, 40), np.full(40, 300.0)])
    tr = tracker()
    tr.start((70, 260, 60, 80))
    lost = []
    for i, c in enumerate(truth):
        visible = not 20 <= i < 26
        obs = tr.update(blob_map(c if visible else None))
        lost.append(obs.lost)
        if not visible:
            # the forecast keeps moving with the hand while it is hidden
            assert abs(obs.predicted[0] - c[0]) < 20
    assert lost[20:26] == [True] * 6
    assert not any(lost[27:])


def test_bare_forearm_is_cut_at_the_hand() -> None:
    # hand at the end of a skin forearm that enters from the bottom edge
    hand = np.array([330.0, 200.0])

    def arm(prob: np.ndarray) -> None:
        cv2.line(prob, (330, 230), (250, 479), 220, 44)

    tr = tracker()
    tr.start((300, 160, 60, 80))
    for _ in range(5):
        obs = tr.update(blob_map(hand, extra=[arm]))
    assert not obs.lost
    assert np.hypot(*(obs.center - hand)) < 15


def test_a_patchy_bare_forearm_is_cut_at_the_palm() -> None:
    # a textured hand and forearm back-project as speckled skin: the window's
    # edge test sees too little skin to cut the arm, CAMShift's window runs
    # down it; the palm (the widest part) still holds the hand
    hand = np.array([330.0, 200.0])
    rng = np.random.default_rng(3)
    speckle = rng.random((SIZE[1], SIZE[0])) < 0.75

    def arm(prob: np.ndarray) -> None:
        cv2.line(prob, (330, 230), (250, 420), 220, 34)

    tr = tracker()
    tr.start((300, 160, 60, 80))
    errors = []
    for _ in range(8):
        prob = blob_map(hand, axes=(30, 36), extra=[arm])
        prob[speckle] = 0
        obs = tr.update(prob)
        errors.append(np.inf if obs.lost else float(np.hypot(*(obs.center - hand))))
    assert max(errors[2:]) < 15, errors


def test_a_speck_is_not_acquired_as_the_hand() -> None:
    # recovery takes the hand-sized blob, not a speck nearer the forecast
    def speck(prob: np.ndarray) -> None:
        cv2.rectangle(prob, (318, 338), (326, 346), 255, -1)

    tr = tracker()
    obs = tr.update(blob_map((450, 330), extra=[speck]))
    assert not obs.lost
    assert np.hypot(*(obs.center - (450, 330))) < 3


def test_blob_too_big_for_a_hand_is_not_acquired() -> None:
    def big(prob: np.ndarray) -> None:
        cv2.rectangle(prob, (20, 250), (220, 470), 255, -1)

    tr = tracker()
    obs = tr.update(blob_map(None, extra=[big]))
    assert obs.lost
    obs = tr.update(blob_map((500, 350), extra=[big]))
    assert not obs.lost
    assert np.hypot(*(obs.center - (500, 350))) < 3


def test_rejects_float_map() -> None:
    with pytest.raises(ValueError, match="prob_map: expected an"):
        tracker().update(np.zeros((48, 64), np.float32))


def test_scaled_config_scales_lengths_and_areas() -> None:
    half = CamshiftConfig().scaled(0.5)
    assert (half.max_jump_px, half.eps, half.min_size_px) == (30.0, 0.5, 3)
    assert (half.min_blob_px, half.exclude_margin_px, half.blob_step_px) == (10, 3, 1)
    assert half.skin_threshold == CamshiftConfig().skin_threshold  # map values stay
    with pytest.raises(ValueError, match="factor: expected a value in"):
        CamshiftConfig().scaled(0.0)


def test_half_resolution_map_tracks_the_same_hand() -> None:
    # the same scene at half resolution: the tracker, scaled, finds half the centre
    truth = path(30)
    constraints = KinematicConstraints.default()
    half_face = (FACE[0] // 2, FACE[1] // 2, FACE[2] // 2, FACE[3] // 2)
    tr = CamshiftTracker(CamshiftConfig().scaled(0.5), HoltPredictor(0.7, 0.3), constraints,
                         half_face)
    tr.start((60, 180, 30, 40))
    for c in truth:
        prob = cv2.resize(blob_map(c), (SIZE[0] // 2, SIZE[1] // 2), interpolation=cv2.INTER_AREA)
        obs = tr.update(prob)
        assert not obs.lost
        assert np.hypot(*(obs.center * 2 + 0.5 - c)) < 3.0


def test_a_blob_two_pixels_wide_is_found_where_it_is() -> None:
    # cv2.moments reads an (n, 2) float array as n points, not as an image: the
    # centre of a 2 px wide blob landed outside the frame (issue 8)
    prob = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    prob[300:360, 200:202] = 200
    tr = tracker()
    tr.start((150, 280, 100, 100))
    obs = tr.update(prob)
    assert not obs.lost
    assert abs(obs.center[0] - 200.5) < 1.0
    assert abs(obs.center[1] - 329.5) < 1.0


def test_the_distal_cut_keeps_to_the_blob_under_the_window() -> None:
    # the hand on a bare forearm, and beside it the edges of a resting box
    # that were not suppressed: they must not tilt the arm's axis
    from tracking.forearm import distal_end

    hand = np.array([330.0, 200.0])

    def arm(prob: np.ndarray) -> None:
        cv2.line(prob, (330, 230), (300, 479), 220, 44)

    def box_edges(prob: np.ndarray) -> None:
        cv2.rectangle(prob, (400, 150), (440, 260), 255, 3)

    prob = blob_map(hand, extra=[arm, box_edges])
    limits = KinematicConstraints.default().hand_limits(FACE, SIZE)
    window = (300, 160, 60, 90)
    region = (240, 100, 220, 260)
    found = distal_end(prob, region, limits, 2, 64, 40, window=window)
    assert found is not None
    assert np.hypot(*(found.center - hand)) < 15, found.center
