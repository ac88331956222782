"""Wrist-only segmentation: synthetic stops with known places, and the real FasTrak data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tasks.errors import TaskError
from tasks.kinematic_phases import (
    Segmentation,
    estimate_up,
    segment_kinematic,
)

RATE_HZ = 100.0


def _minimum_jerk(a: np.ndarray, b: np.ndarray, duration_s: float) -> np.ndarray:
    """Positions of a minimum-jerk move from ``a`` to ``b`` (Flash & Hogan), shape (n, 3)."""
    s = np.arange(int(duration_s * RATE_HZ)) / (duration_s * RATE_HZ)
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    return a + profile[:, None] * (b - a)


def _trial(
    stops: list[np.ndarray], rng: np.random.Generator, dwell_s: float = 0.3
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Enter high, stop at each of ``stops`` on the table, leave high; jittered like FasTrak."""
    entry = np.array([0.0, 0.6, 0.5])
    exit_ = np.array([0.1, 0.6, 0.55])
    waypoints = [entry, *stops, exit_]
    pieces: list[np.ndarray] = []
    stop_times: list[float] = []
    for k, (a, b) in enumerate(zip(waypoints[:-1], waypoints[1:], strict=True)):
        pieces.append(_minimum_jerk(a, b, 0.8))
        if k < len(stops):
            stop_times.append(sum(len(p) for p in pieces) / RATE_HZ)
            pieces.append(np.repeat(b[None], int(dwell_s * RATE_HZ), axis=0))
    positions = np.vstack(pieces)
    # The recording starts with the hand already moving into the box.
    positions = positions[5:]
    stop_times = [s - 5 / RATE_HZ for s in stop_times]
    positions = positions + rng.normal(0.0, 0.001, positions.shape)
    t = np.arange(len(positions)) / RATE_HZ
    return t, positions, stop_times


def test_pick_and_place_gives_grasp_then_release_at_the_stops() -> None:
    rng = np.random.default_rng(3)
    grasp_at, release_at = np.array([0.3, 0.1, 0.0]), np.array([-0.2, 0.0, 0.0])
    t, positions, stop_times = _trial([grasp_at, release_at], rng)
    seg = segment_kinematic(t, positions, up=np.array([0.0, 0.0, 1.0]))
    assert seg.method == "kinematic"
    assert [e.name for e in seg.events] == ["grasp", "release"]
    for event, truth, t_stop in zip(seg.events, (grasp_at, release_at), stop_times, strict=True):
        assert event.position is not None
        assert np.linalg.norm(np.asarray(event.position) - truth) < 0.01
        assert t_stop - 0.05 <= event.t <= t_stop + 0.35
    assert [p.name for p in seg.phases] == ["reach", "transport", "withdraw"]
    assert seg.phases[0].start == t[0] and seg.phases[-1].end == t[-1]
    transport = seg.phase("transport")
    assert transport is not None and transport.start == seg.events[0].t
    assert seg.phase("lift") is None


def test_single_stop_is_one_contact() -> None:
    rng = np.random.default_rng(4)
    t, positions, _ = _trial([np.array([0.4, -0.2, 0.0])], rng)
    seg = segment_kinematic(t, positions)
    assert [e.name for e in seg.events] == ["contact"]
    assert [p.name for p in seg.phases] == ["reach", "withdraw"]


def test_a_pause_high_above_the_table_is_not_a_contact_when_up_is_known() -> None:
    rng = np.random.default_rng(5)
    hover = np.array([0.2, 0.3, 0.6])  # 0.6 m above the table
    t, positions, _ = _trial([hover, np.array([0.4, -0.2, 0.0])], rng)
    assert len(segment_kinematic(t, positions).events) == 2
    seg = segment_kinematic(t, positions, up=np.array([0.0, 0.0, 2.0]))
    assert [e.name for e in seg.events] == ["contact"]


def test_still_hand_has_no_events() -> None:
    t = np.arange(50) / RATE_HZ
    seg = segment_kinematic(t, np.zeros((50, 3)))
    assert seg == Segmentation((seg.phases[0],), (), "kinematic")
    assert seg.phases[0].name == "reach"


def test_estimate_up_recovers_a_tilted_table() -> None:
    rng = np.random.default_rng(6)
    angle = np.radians(20.0)
    rotation = np.array(
        [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    )
    trials = []
    for _ in range(6):
        stops = [np.array([*rng.uniform(-0.5, 0.5, 2), 0.0]) for _ in range(2)]
        t, positions, _ = _trial(stops, rng)
        trials.append((t, positions @ rotation.T))
    up = estimate_up(trials)
    assert np.degrees(np.arccos(up @ (rotation @ [0.0, 0.0, 1.0]))) < 2.0


@pytest.mark.parametrize(
    ("t", "positions", "up", "match"),
    [
        (np.arange(20.0), np.zeros((20, 2)), None, "positions: expected an array of shape"),
        (np.arange(19.0), np.zeros((20, 3)), None, "t: expected a 1-D array of 20"),
        (np.zeros(20), np.zeros((20, 3)), None, "strictly increasing"),
        (np.arange(5.0), np.zeros((5, 3)), None, "needed at least 10 samples"),
        (np.arange(20.0), np.zeros((20, 3)), np.zeros(3), "up: expected a non-zero"),
    ],
)
def test_bad_input_names_the_argument(
    t: np.ndarray, positions: np.ndarray, up: np.ndarray | None, match: str
) -> None:
    with pytest.raises(TaskError, match=match):
        segment_kinematic(t, positions, up=up)


def test_estimate_up_needs_contacts() -> None:
    t = np.arange(50) / RATE_HZ
    with pytest.raises(TaskError, match="at least 3 contact points"):
        estimate_up([(t, np.zeros((50, 3)))])


def _read_traj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Wrist positions of a ``.traj`` file (4x4 matrices) and its ``.res`` changes."""
    matrices = np.array(path.read_text().split(), dtype=float).reshape(-1, 4, 4)
    truth = np.loadtxt(path.with_name(path.name + ".res"), ndmin=2)
    return matrices[:, :3, 3], truth


def test_polhemus_dataset_events_match_the_labelled_changes(polhemus_dataset: Path) -> None:
    """Stored accuracy that must not regress (measured: median 1.19 cm, 110/110, 219/220)."""
    errors: list[float] = []
    agree: dict[str, int] = {}
    total: dict[str, int] = {}
    for path in sorted(polhemus_dataset.glob("*/*.traj")):
        positions, truth = _read_traj(path)
        t = np.arange(len(positions)) / RATE_HZ
        seg = segment_kinematic(t, positions)
        found = np.array([e.position for e in seg.events], dtype=float).reshape(-1, 3)
        folder = path.parent.name
        total[folder] = total.get(folder, 0) + 1
        agree[folder] = agree.get(folder, 0) + int(len(found) == len(truth))
        for change in truth:
            errors.append(
                float(np.min(np.linalg.norm(found - change, axis=1))) if len(found) else np.inf
            )
    assert total == {"pick_and_place": 110, "placements_removals": 220}
    assert np.median(errors) < 0.015
    assert np.mean(np.asarray(errors) < 0.05) > 0.95
    assert agree["pick_and_place"] >= 108
    assert agree["placements_removals"] >= 216
