"""Tests of the session simulator: determinism, device sampling, kinematics and truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from datasets import _motion as mo
from datasets.cyberglove import CYBERGLOVE_22
from datasets.synthetic import (
    GRASPS,
    TASKS,
    SimulationConfig,
    draw_subject,
    simulate_dataset,
    simulate_session,
)

#: Noise-free devices, to measure the generator's kinematics exactly.
QUIET = SimulationConfig(tracker_noise_mm=0.0, tracker_drift_mm=0.0, orientation_noise_deg=0.0,
                         glove_noise_counts=0.0, tactile_noise_kpa=0.0)


@pytest.fixture(scope="module")
def noisy():
    return list(simulate_dataset(subjects=3, trials=2, seed=11))


@pytest.fixture(scope="module")
def quiet():
    return list(simulate_dataset(subjects=4, trials=2, seed=5, config=QUIET))


def _phase(session, name):
    return next(p for p in session.truth_phases if p.name == name)


def _movement(session):
    """Hand speed (m/s), movement onset index and contact index of the reach."""
    tracker = session.tracker
    hand = tracker.positions[:, :2, :].mean(axis=1)
    speed = np.linalg.norm(np.gradient(hand, tracker.t, axis=0), axis=1)
    contact = int(np.searchsorted(tracker.t, _phase(session, "reach").end))
    onset = int(np.argmax(speed > 0.005))
    return speed, onset, contact


def _plane_tilt_deg(positions):
    """Angle (deg) of the index/middle/ring plane normal from vertical (000 §IV.C)."""
    index, middle, ring = positions[1], positions[2], positions[3]
    normal = np.cross(middle - index, ring - index)
    return float(np.degrees(np.arccos(abs(normal[2]) / np.linalg.norm(normal))))


def test_same_seed_same_sessions_and_other_seed_differs():
    first = list(simulate_dataset(subjects=2, trials=1, seed=3))
    again = list(simulate_dataset(subjects=2, trials=1, seed=3))
    other = list(simulate_dataset(subjects=2, trials=1, seed=4))
    assert [s.name for s in first] == [s.name for s in again]
    for a, b in zip(first, again, strict=True):
        assert a.tracker and b.tracker and a.glove and b.glove and a.tactile and b.tactile
        np.testing.assert_array_equal(a.tracker.positions, b.tracker.positions)
        np.testing.assert_array_equal(a.glove.raw, b.glove.raw)
        np.testing.assert_array_equal(a.tactile.pressure_kpa, b.tactile.pressure_kpa)
        assert a.truth_phases == b.truth_phases
    assert first[0].tracker and other[0].tracker
    assert not np.array_equal(first[0].tracker.positions[:50], other[0].tracker.positions[:50])


def test_dataset_order_names_labels_and_source(noisy):
    assert len(noisy) == 3 * 4 * 2
    assert noisy[0].name == "s01_pick-and-place_top_t1"
    assert noisy[3].name == "s01_pick-and-place_side_t2"
    assert noisy[-1].name == "s03_pick-and-lift_side_t2"
    for s in noisy:
        assert s.labels["task"] in TASKS and s.labels["grasp"] in GRASPS
        assert s.labels["object"] in ("mug", "box")
        assert s.name == (f"{s.labels['subject']}_{s.labels['task']}_{s.labels['grasp']}"
                          f"_t{s.labels['trial']}")
        assert s.source["generator"] == "prehension.synthetic" and s.source["seed"] == "11"
        assert s.object_position.shape == (3,)
        np.testing.assert_allclose(s.object_position, s.tracker.position("object")[0], atol=0.01)


def test_streams_have_device_shapes_and_exact_sample_times(noisy):
    for s in noisy[:4]:
        tr, gl, tk = s.tracker, s.glove, s.tactile
        n = tr.samples
        assert tr.positions.shape == (n, 6, 3) and tr.orientations.shape == (n, 6, 4)
        assert tr.stations == ("thumb", "index", "middle", "ring", "pinky", "object")
        np.testing.assert_array_equal(tr.t, np.arange(n) / 240.0)
        np.testing.assert_array_equal(gl.t, np.arange(gl.samples) / 100.0)
        np.testing.assert_array_equal(tk.t, np.arange(tk.samples) / 100.0)
        np.testing.assert_allclose(np.linalg.norm(tr.orientations, axis=-1), 1.0, atol=1e-12)
        assert gl.raw.shape == (gl.samples, 22) and gl.sensor_names == CYBERGLOVE_22
        assert gl.raw.dtype.kind == "i" and gl.raw.min() >= 0 and gl.raw.max() <= 255
        assert tk.pressure_kpa.shape == (tk.samples, 16, 10)
        assert abs(tr.duration_s - gl.duration_s) < 0.02


def test_truth_phases_are_ordered_contiguous_and_cover_the_session(noisy):
    for s in noisy:
        names = [p.name for p in s.truth_phases]
        if s.labels["task"] == "pick-and-place":
            assert names == ["reach", "load", "lift", "transport", "release", "withdraw"]
        else:
            assert names == ["reach", "load", "lift", "hold", "transport", "release", "withdraw"]
        assert s.truth_phases[0].start == 0.0
        for a, b in zip(s.truth_phases, s.truth_phases[1:], strict=False):
            assert a.end == b.start and a.end > a.start
        assert abs(s.truth_phases[-1].end - s.tracker.t[-1]) < 1.0 / 240.0 + 1e-9
        grasp, release = s.truth_events
        assert (grasp.name, grasp.t) == ("grasp", _phase(s, "load").start)
        assert (release.name, release.t) == ("release", _phase(s, "withdraw").start)


def test_reach_speed_peaks_early_and_lasts_like_a_human_reach(quiet):
    fractions, durations = [], []
    for s in quiet:
        speed, onset, contact = _movement(s)
        peak = onset + int(np.argmax(speed[onset:contact]))
        fractions.append((peak - onset) / (contact - onset))
        durations.append(s.tracker.t[contact] - s.tracker.t[onset])
    assert np.median(fractions) < 0.45 and np.quantile(fractions, 0.9) < 0.5
    assert 0.5 < min(durations) and max(durations) < 1.6


def test_grip_aperture_peaks_at_60_to_75_percent_then_closes_on_the_object(quiet):
    for s in quiet:
        _, onset, contact = _movement(s)
        pos = s.tracker.positions
        aperture = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1)
        peak = onset + int(np.argmax(aperture[onset:contact]))
        assert 0.55 < (peak - onset) / (contact - onset) < 0.8
        assert aperture[peak] > aperture[contact] + 0.01 > aperture[onset] + 0.01


def test_hand_plane_normal_is_vertical_for_top_and_horizontal_for_side(noisy):
    for s in noisy:
        contact = int(np.searchsorted(s.tracker.t, _phase(s, "reach").end))
        tilt = _plane_tilt_deg(s.tracker.positions[contact])
        if s.labels["grasp"] == "top":
            assert tilt < 40.0, s.name
        else:
            assert tilt > 50.0, s.name
        # At rest the hand lies palm-down whatever the grasp to come.
        assert _plane_tilt_deg(s.tracker.positions[0]) < 25.0


def test_object_trajectory_tells_the_task(noisy):
    for s in noisy:
        obj = s.tracker.position("object")
        carried = np.linalg.norm(obj[-1, :2] - obj[0, :2])
        height = obj[:, 2].max() - obj[0, 2]
        if s.labels["task"] == "pick-and-place":
            assert carried > 0.15 and height < 0.12
        else:
            assert carried < 0.05 and height > 0.1
        # Static until lift-off: only sensor noise and drift before then.
        still = s.tracker.t < _phase(s, "load").end - 0.12
        assert np.ptp(obj[still, 2]) < 0.008


def test_lift_off_is_where_the_object_has_risen_3_mm(quiet):
    for s in quiet:
        obj_z = s.tracker.position("object")[:, 2]
        t = s.tracker.t
        at = np.interp(_phase(s, "load").end, t, obj_z) - obj_z[0]
        assert 0.002 < at < 0.0045
        assert np.all(obj_z[t < _phase(s, "load").end - 0.01] - obj_z[0] < 0.003)


def test_grip_force_baseline_rise_and_release(noisy):
    for s in noisy:
        tk = s.tactile
        force = tk.total_force_n
        np.testing.assert_allclose(
            force, np.nansum(tk.pressure_kpa, axis=(1, 2)) * 1e3 * tk.sensel_area_m2)
        reach = tk.t < _phase(s, "reach").end
        assert force[reach].mean() < 0.02
        held = (tk.t > _phase(s, "lift").start) & (tk.t < _phase(s, "transport").end)
        assert 2.5 < np.median(force[held]) < 10.5
        after = tk.t > _phase(s, "release").end + 0.05
        assert force[after].mean() < 0.02 + 0.05
        load = (tk.t >= _phase(s, "load").start) & (tk.t <= _phase(s, "load").end)
        assert np.all(np.diff(np.convolve(force[load], np.ones(3) / 3, "valid")) > -0.3)


def test_glove_flexure_differs_by_grasp_within_a_subject(quiet):
    pij = CYBERGLOVE_22.index("IndexPIJ")
    at_contact: dict[tuple[str, str], list[float]] = {}
    for s in quiet:
        i = int(np.searchsorted(s.glove.t, _phase(s, "reach").end))
        opened = s.glove.raw[: i, pij].min()
        assert opened < s.glove.raw[i, pij]  # the fingers extend, then close on the object
        at_contact.setdefault((s.labels["subject"], s.labels["grasp"]), []).append(
            float(s.glove.raw[i, pij]))
    for subject in {k[0] for k in at_contact}:
        assert min(at_contact[subject, "side"]) > max(at_contact[subject, "top"]) + 15


def test_tracker_noise_has_the_configured_size():
    style = draw_subject(np.random.default_rng(0), 0)
    config = SimulationConfig(tracker_drift_mm=0.0)
    s = simulate_session("pick-and-lift", "top", style, 1, np.random.default_rng(1), config)
    assert s.tracker is not None
    rest = s.tracker.t < 0.1  # the hand has not moved yet
    noise = s.tracker.positions[rest, 1, :] - s.tracker.positions[rest, 1, :].mean(axis=0)
    expected = config.tracker_noise_mm * 1e-3 * style.noise_level
    assert 0.7 * expected < noise.std() < 1.3 * expected


def test_the_config_sets_the_hold_and_the_onset():
    style = draw_subject(np.random.default_rng(0), 0)
    config = dataclasses.replace(QUIET, hold_s=(0.5, 0.5), onset_s=(0.2, 0.2))
    s = simulate_session("pick-and-lift", "side", style, 1, np.random.default_rng(2), config)
    hold = next(p for p in s.truth_phases if p.name == "hold")
    assert hold.end - hold.start == pytest.approx(0.5)
    # The hand starts moving at the onset: still before it, moving soon after.
    assert s.tracker is not None
    grip = s.tracker.positions[:, :2, :].mean(axis=1)
    speed = np.linalg.norm(np.diff(grip, axis=0), axis=1) * config.tracker_rate_hz
    t = s.tracker.t[1:]
    assert speed[t < 0.2].max() < 1e-6 < speed[(t > 0.25) & (t < 0.3)].min()


def test_subjects_have_their_own_style():
    styles = [draw_subject(np.random.default_rng((9, 0, i)), i) for i in range(6)]
    assert [s.subject for s in styles] == [f"s0{i}" for i in range(1, 7)]
    assert len({round(s.reach_duration_s, 3) for s in styles}) == 6
    assert len({round(s.rise_onset, 3) for s in styles}) == 6
    for s in styles:
        assert 0.6 <= s.reach_duration_s <= 1.3 and 0.25 <= s.rest_distance_m <= 0.6


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"task": "pick-and-throw"}, "task: expected one of pick-and-place, pick-and-lift"),
     ({"grasp": "pinch"}, "grasp: expected one of top, side")],
)
def test_bad_task_or_grasp_is_rejected(kwargs, message):
    args = {"task": "pick-and-place", "grasp": "top"} | kwargs
    style = draw_subject(np.random.default_rng(0), 0)
    with pytest.raises(ValueError, match=message):
        simulate_session(args["task"], args["grasp"], style, 1, np.random.default_rng(0))


def test_bad_dataset_sizes_are_rejected():
    with pytest.raises(ValueError, match="subjects: expected an integer >= 1, got 0"):
        next(simulate_dataset(subjects=0, trials=1, seed=0))
    with pytest.raises(ValueError, match="index: expected a subject number >= 0"):
        draw_subject(np.random.default_rng(0), -1)


@pytest.mark.parametrize("peak", [0.35, 0.4, 0.45, 0.5])
def test_skewed_minimum_jerk_peaks_where_asked(peak):
    u = np.linspace(0.0, 1.0, 20001)
    s = mo.skewed_minimum_jerk(u, peak)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert abs(u[np.argmax(np.gradient(s, u))] - peak) < 1e-3


def test_keyframes_pass_through_their_values():
    times = np.array([0.0, 1.0, 3.0])
    values = np.array([[0.0, 1.0], [2.0, -1.0], [5.0, 0.0]])
    out = mo.keyframes(np.array([-1.0, 0.0, 1.0, 2.0, 3.0, 9.0]), times, values)
    np.testing.assert_allclose(out[[1, 2, 4]], values)
    np.testing.assert_allclose(out[0], values[0])
    np.testing.assert_allclose(out[3], (values[1] + values[2]) / 2)
    np.testing.assert_allclose(out[5], values[2])
