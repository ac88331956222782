"""Multimodal phase rules on small synthetic sessions with known phase boundaries."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.session import Session, TactileStream, TrackerStream
from tasks.errors import TaskError
from tasks.phases import MissingStream, segment_phases

TRACKER_HZ = 240.0
TACTILE_HZ = 100.0
GRIP_N = 3.0


def _ramp(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """Minimum-jerk profile 0 -> 1 between ``start`` and ``start + duration``."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _session(
    task: str,
    rng: np.random.Generator,
    *,
    tactile: bool = True,
    object_station: bool = True,
    noise_m: float = 0.0003,
    noise_n: float = 0.01,
) -> tuple[Session, dict[str, float]]:
    """A grasp-lift trial: the grip point reaches, lifts the object 10 cm, carries it
    30 cm (pick-and-place) or holds it still (pick-and-lift), puts it down, lets go.

    Returns the session and the true phase start times (``end``: the release end).
    """
    contact, load_s, rise_s, carry_s, lower_s, unload_s = 0.8, 0.15, 0.5, 0.8, 0.5, 0.2
    rise_at = contact + load_s
    top = rise_at + rise_s
    lower_at = top + carry_s
    touch = lower_at + lower_s
    release_end = touch + unload_s
    end = release_end + 0.8
    t = np.arange(0.0, end, 1.0 / TRACKER_HZ)

    start = np.array([0.0, -0.4, 0.25])
    resting = np.array([0.0, 0.0, 0.05])
    carry = np.array([0.3, 0.0, 0.0]) if task == "pick-and-place" else np.zeros(3)
    lift = np.array([0.0, 0.0, 0.1])
    body = (
        resting
        + _ramp(t, rise_at, rise_s)[:, None] * lift
        + _ramp(t, top, carry_s)[:, None] * carry
        - _ramp(t, lower_at, lower_s)[:, None] * lift
    )
    reach = _ramp(t, 0.0, contact)[:, None] * (resting - start) + start
    leave = _ramp(t, release_end, 0.6)[:, None] * np.array([0.0, -0.3, 0.2])
    grip = np.where((t < contact)[:, None], reach, body) + leave
    half_width = np.array([0.0, 0.03, 0.0])
    stations = [grip - half_width, grip + half_width]
    names = ["thumb", "index"]
    if object_station:
        stations.append(body)
        names.append("object")
    positions = np.stack(stations, axis=1) + rng.normal(0.0, noise_m, (len(t), len(names), 3))
    orientations = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), len(names), 1))
    tracker = TrackerStream(t, positions, orientations, tuple(names))

    tactile_stream = None
    if tactile:
        tt = np.arange(0.0, end, 1.0 / TACTILE_HZ)
        force = GRIP_N * (_ramp(tt, contact, load_s) - _ramp(tt, touch, unload_s)) + 0.1
        force = force + rng.normal(0.0, noise_n, tt.shape)
        tactile_stream = TactileStream(tt, force[:, None, None] / 1e-4, force, 1e-4)
    # Lift-off is where the object has risen 3 mm: solve on a fine grid.
    fine = np.linspace(rise_at, top, 20001)
    lift_off = float(fine[np.argmax(_ramp(fine, rise_at, rise_s) * 0.1 > 0.003)])
    fine = np.linspace(touch - unload_s, release_end, 20001)
    truth = {"reach": 0.0, "load": contact, "lift": lift_off, "release": touch}
    truth["end"] = float(fine[np.argmax(GRIP_N * (1 - _ramp(fine, touch, unload_s)) <= 0.05)])
    if task == "pick-and-place":
        truth["transport"] = top
    else:
        truth["hold"] = top
        truth["transport"] = lower_at
    session = Session("synthetic", {"task": task}, tracker=tracker, tactile=tactile_stream)
    return session, truth


@pytest.mark.parametrize("task", ["pick-and-place", "pick-and-lift"])
def test_phases_start_where_the_truth_says(task: str) -> None:
    rng = np.random.default_rng(11)
    session, truth = _session(task, rng)
    seg = segment_phases(session)
    assert seg.method == "multimodal"
    expected = ["reach", "load", "lift"] + (["hold"] if task == "pick-and-lift" else [])
    assert [p.name for p in seg.phases] == [*expected, "transport", "release", "withdraw"]
    for name, start in truth.items():
        if name == "end":
            continue
        phase = seg.phase(name)
        assert phase is not None, name
        assert abs(phase.start - start) < 0.05, (name, phase.start, start)
    release = seg.phase("release")
    assert release is not None and abs(release.end - truth["end"]) < 0.05
    for before, after in zip(seg.phases[:-1], seg.phases[1:], strict=True):
        assert before.end == after.start
    assert seg.phases[-1].end == session.tracker.t[-1]  # type: ignore[union-attr]


def test_events_carry_the_grip_point() -> None:
    rng = np.random.default_rng(12)
    session, truth = _session("pick-and-place", rng)
    seg = segment_phases(session)
    assert [e.name for e in seg.events] == ["grasp", "release"]
    grasp, release = seg.events
    assert abs(grasp.t - truth["load"]) < 0.05 and abs(release.t - truth["end"]) < 0.05
    assert grasp.position is not None and release.position is not None
    assert np.allclose(grasp.position, [0.0, 0.0, 0.05], atol=0.005)
    assert np.allclose(release.position, [0.3, 0.0, 0.05], atol=0.005)


def test_object_alone_places_contact_near_the_hand_stop() -> None:
    rng = np.random.default_rng(13)
    session, truth = _session("pick-and-place", rng, tactile=False)
    seg = segment_phases(session)
    assert seg.method == "multimodal"
    lift = seg.phase("lift")
    load = seg.phase("load")
    assert lift is not None and load is not None
    assert abs(lift.start - truth["lift"]) < 0.05
    assert abs(load.start - truth["load"]) < 0.15


def test_force_alone_uses_the_grip_point_as_the_object() -> None:
    rng = np.random.default_rng(14)
    session, truth = _session("pick-and-lift", rng, object_station=False)
    seg = segment_phases(session)
    for name in ("load", "lift", "release"):
        phase = seg.phase(name)
        assert phase is not None and abs(phase.start - truth[name]) < 0.05, name


def test_hand_only_session_falls_back_to_kinematics() -> None:
    rng = np.random.default_rng(15)
    session, _ = _session("pick-and-place", rng, tactile=False, object_station=False)
    seg = segment_phases(session)
    assert seg.method == "kinematic"
    assert seg.phases[0].name == "reach"


def test_no_tracker_is_a_missing_stream() -> None:
    with pytest.raises(MissingStream, match="trial7: no tracker stream"):
        segment_phases(Session("trial7"))
    assert issubclass(MissingStream, TaskError)


@pytest.mark.parametrize("stations", [("station1", "station2"), ("object", "station2")])
def test_no_hand_station_is_a_missing_stream(stations: tuple[str, str]) -> None:
    # A single Liberty log numbers its stations: none is known to be the hand.
    n = 50
    tracker = TrackerStream(
        t=np.arange(n) / TRACKER_HZ,
        positions=np.zeros((n, 2, 3)),
        orientations=np.tile([1.0, 0.0, 0.0, 0.0], (n, 2, 1)),
        stations=stations,
    )
    with pytest.raises(
        MissingStream,
        match=rf"^log: no tracker station for the hand \(wrist or a finger\), needed for "
        rf"action phases; found {stations[0]}, station2 ",
    ):
        segment_phases(Session("log", tracker=tracker))


def test_untouched_object_has_no_contact() -> None:
    rng = np.random.default_rng(16)
    session, _ = _session("pick-and-lift", rng)
    tactile = session.tactile
    assert tactile is not None
    flat = np.full(tactile.samples, 0.1)
    quiet = TactileStream(tactile.t, tactile.pressure_kpa, flat, tactile.sensel_area_m2)
    with pytest.raises(TaskError, match="no contact found"):
        segment_phases(Session("s", tracker=session.tracker, tactile=quiet))


def test_simulated_dataset_meets_the_acceptance_bar() -> None:
    """SPEC acceptance on the simulator's truth: every phase found in >= 90 % of
    sessions, median boundary error <= 0.1 s (measured on 160 sessions: <= 0.067 s)."""
    synthetic = pytest.importorskip("datasets.synthetic")
    sessions = list(synthetic.simulate_dataset(subjects=2, trials=3, seed=5))
    assert sessions
    for name in ("reach", "load", "lift", "transport", "release"):
        errors = []
        for session in sessions:
            truth = next(p for p in session.truth_phases if p.name == name)
            found = segment_phases(session).phase(name)
            if found is not None:
                errors += [abs(found.start - truth.start), abs(found.end - truth.end)]
        assert len(errors) >= 0.9 * 2 * len(sessions), name
        assert float(np.median(errors)) <= 0.1, name
    place = [s for s in sessions if s.label("task") == "pick-and-place"]
    assert all(segment_phases(s).phase("hold") is None for s in place)


def test_without_force_the_simulators_noisy_sessions_keep_their_phases() -> None:
    """The simulator's 240 Hz tracker with its object sensor, the Tekscan left out:
    the smoothed speed's noise (0.05-0.1 m/s) is far over 5 mm/s, so the hand's stop
    landed anywhere (0.01 s into the reach, or 0.6 s late) and no release was found."""
    from dataclasses import replace

    synthetic = pytest.importorskip("datasets.synthetic")
    for session in synthetic.simulate_dataset(subjects=2, trials=1, seed=9):
        with_force = segment_phases(session)
        seg = segment_phases(replace(session, tactile=None))
        load, truth = seg.phase("load"), with_force.phase("load")
        assert load is not None and truth is not None
        assert -0.35 < load.start - truth.start < 0.1, session.name
        assert seg.phase("release") is not None, session.name
