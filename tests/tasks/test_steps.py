"""Steps of online classification: layouts, feature counts, prefixes and bad sessions."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.session import Session, TrackerStream
from datasets.synthetic import simulate_dataset
from tasks.curvature import CURVATURE_2D, CURVATURE_3D
from tasks.errors import TaskError, TrajectoryTooShort
from tasks.grasp_types import GraspTypeModel
from tasks.orientation import ORIENTATIONS
from tasks.steps import (
    CANONICAL_PHASES,
    DURATION_EDGES_S,
    N_DESCRIPTORS,
    PREFIX_EVERY_S,
    StepConfig,
    StepFeatures,
    extract_prefixes,
    extract_steps,
    hand_trajectory,
)

#: Tolerance on event times against the simulator's ground truth, seconds.
EVENT_TOLERANCE_S = 0.1
#: Values of every feature family: one count column each.
FAMILY_SIZES = {"curvature": len(CURVATURE_3D), "curvature_2d": len(CURVATURE_2D),
                "orientation": len(ORIENTATIONS), "object_curvature": len(CURVATURE_3D),
                "events": 2, "approach": 3,  # none, over, beside
                "duration": len(DURATION_EDGES_S) + 1}


@pytest.fixture(scope="module")
def sessions() -> list[Session]:
    """One subject: each (task, grasp) pair once, pick-and-place first."""
    return list(simulate_dataset(1, 1, 11))


def _lift_session(sessions: list[Session]) -> Session:
    return next(s for s in sessions if s.labels["task"] == "pick-and-lift")


def test_phases_layout_follows_the_canonical_order(sessions: list[Session]) -> None:
    for session in sessions:
        steps = extract_steps(session, StepConfig(steps="phases"))
        k = steps.n_steps
        assert steps.layout == "phases"
        assert steps.names == CANONICAL_PHASES[:k]
        assert k == len(CANONICAL_PHASES)  # a simulated trial ends with withdraw
        assert steps.t_end.shape == (k,)
        assert np.all(np.diff(steps.t_end) >= 0.0)
        assert steps.t_end[-1] <= session.tracker.t[-1] + 1e-9  # type: ignore[union-attr]
        assert {"curvature", "orientation", "object_curvature", "events", "duration"} <= set(
            steps.counts)
        for family, counts in steps.counts.items():
            assert counts.shape == (k, FAMILY_SIZES[family]), family
            assert counts.dtype.kind == "i" and np.all(counts >= 0), family
        assert steps.descriptors.shape == (k, N_DESCRIPTORS)
        assert np.all(np.isfinite(steps.descriptors))


def test_phases_layout_finds_grasp_and_release_near_the_truth(sessions: list[Session]) -> None:
    for session in sessions:
        steps = extract_steps(session, StepConfig(steps="phases"))
        found = {name: t for name, t, _ in steps.events}
        truth = {e.name: e.t for e in session.truth_events}
        assert set(found) == {"grasp", "release"}, session.name
        for name in found:
            assert abs(found[name] - truth[name]) < EVENT_TOLERANCE_S, (session.name, name)
        # every event is counted once, in the step it falls in
        assert steps.counts["events"][:, 1].sum() == len(steps.events)
        done = steps.is_complete
        assert np.all(steps.counts["events"][done].sum(axis=1) >= 1)
        # the phase in progress (withdraw) has no counts yet, only its state
        assert steps.open_ended and not done[-1] and done[:-1].all()
        assert all(counts[-1].sum() == 0 for counts in steps.counts.values())


def test_pick_and_place_has_an_empty_hold_and_pick_and_lift_a_real_one(
    sessions: list[Session],
) -> None:
    hold = CANONICAL_PHASES.index("hold")
    for session in sessions:
        steps = extract_steps(session, StepConfig(steps="phases"))
        duration = steps.counts["duration"][hold]
        if session.labels["task"] == "pick-and-place":
            assert duration[0] == 1  # bin 0: the phase is absent
            assert steps.t_end[hold] == steps.t_end[hold - 1]
        else:
            assert duration[0] == 0
            assert steps.t_end[hold] > steps.t_end[hold - 1]


def _fingers_only(session: Session) -> Session:
    """The session's tracker without its object station, and no glove or tactile pad."""
    tracker = session.tracker
    assert tracker is not None
    keep = [i for i, role in enumerate(tracker.stations) if role != "object"]
    hand = TrackerStream(tracker.t, tracker.positions[:, keep], tracker.orientations[:, keep],
                         tuple(tracker.stations[i] for i in keep))
    return Session(name="fingers", tracker=hand, object_position=session.object_position)


def test_auto_layout_is_phases_with_force_and_periods_without(sessions: list[Session]) -> None:
    assert extract_steps(sessions[0]).layout == "phases"
    for session in (_fingers_only(sessions[0]),):
        steps = extract_steps(session)
        assert steps.layout == "period"
        assert "object_curvature" not in steps.counts
        assert "curvature" not in steps.counts  # its "still" test needs the whole trajectory
        assert "duration" not in steps.counts


def test_period_layout_gives_fixed_periods_and_the_step_in_progress(
    sessions: list[Session],
) -> None:
    session = sessions[0]
    tracker = session.tracker
    assert tracker is not None
    duration = float(tracker.t[-1] - tracker.t[0])
    steps = extract_steps(session, StepConfig(steps="period", period_s=0.25))
    whole = int(np.floor(duration / 0.25 + 1e-9))
    np.testing.assert_allclose(steps.t_end[:whole], tracker.t[0] + 0.25 * np.arange(1, whole + 1))
    assert steps.is_complete[:whole].all()
    if steps.n_steps > whole:  # the samples after the last full period
        assert steps.n_steps == whole + 1 and not steps.is_complete[-1]
        assert steps.t_end[-1] == tracker.t[-1]
    # every sample's orientation is counted in exactly one step
    assert steps.counts["orientation"].sum() == tracker.samples
    assert steps.descriptors.shape == (steps.n_steps, N_DESCRIPTORS)
    assert np.all(np.isfinite(steps.descriptors))


def test_a_session_of_three_samples_has_one_partial_step(sessions: list[Session]) -> None:
    tracker = sessions[0].tracker
    assert tracker is not None
    three = sessions[0].until(float(tracker.t[2]))
    steps = extract_steps(three, StepConfig(steps="period"))
    assert steps.n_steps == 1 and not steps.is_complete[0]
    with pytest.raises(TrajectoryTooShort, match=r"hand trajectory: needed at least 3"):
        extract_steps(sessions[0].until(float(tracker.t[1])))


def _assert_causal(session: Session, cuts: np.ndarray, config: StepConfig) -> None:
    whole = extract_steps(session, config)
    for c in cuts:
        part = extract_steps(session.until(float(c)), config)
        k = int(part.is_complete.sum())
        assert k <= whole.n_steps
        assert part.names[:k] == whole.names[:k]
        np.testing.assert_array_equal(part.t_end[:k], whole.t_end[:k])
        np.testing.assert_allclose(part.descriptors[:k], whole.descriptors[:k], rtol=0, atol=1e-12)
        assert set(part.counts) == set(whole.counts)
        for family in part.counts:
            np.testing.assert_array_equal(part.counts[family][:k], whole.counts[family][:k],
                                          err_msg=family)
        assert [e[1] for e in part.events] == [e[1] for e in whole.events if e[1] <= c]


def test_period_steps_are_causal_on_simulated_sessions(sessions: list[Session]) -> None:
    rng = np.random.default_rng(5)
    for session in sessions:
        t = session.tracker.t  # type: ignore[union-attr]
        _assert_causal(session, rng.uniform(t[2], t[-1], size=6), StepConfig(steps="period"))


def test_phases_seen_before_contact_are_the_reach_in_progress(sessions: list[Session]) -> None:
    for session in sessions:
        contact = session.truth_phases[0].end
        steps = extract_steps(session.until(0.5 * contact), StepConfig(steps="phases"))
        assert steps.names == ("reach",) and not steps.is_complete[0] and steps.open_ended
        assert all(counts.sum() == 0 for counts in steps.counts.values())
        assert steps.events == ()


def test_complete_phases_of_a_cut_session_are_the_whole_sessions(
    sessions: list[Session],
) -> None:
    """Online phases: every phase complete in a cut session is the whole session's
    phase of that name, ending where it ends there (within the 0.15 s lag the
    online contract allows), with the same evidence - every feature family's
    counts (the curvature's still test included) and the state of the motion at
    its end; nothing is declared over for want of data."""
    rng = np.random.default_rng(9)
    config = StepConfig(steps="phases")
    grasp_model = GraspTypeModel().fit(np.concatenate([s.glove.raw for s in sessions]))  # type: ignore[union-attr]
    for session in sessions:
        whole = extract_steps(session, config, grasp_model=grasp_model)
        t = session.tracker.t  # type: ignore[union-attr]
        for c in rng.uniform(t[20], t[-1], size=8):
            part = extract_steps(session.until(float(c)), config, grasp_model=grasp_model)
            k = int(part.is_complete.sum())
            where = f"{session.name} cut at {c:.2f} s"
            assert k == part.n_steps - 1 and not part.is_complete[-1]
            assert part.names[:k] == whole.names[:k], where
            np.testing.assert_allclose(part.t_end[:k], whole.t_end[:k], atol=0.15, err_msg=where)
            assert set(part.counts) == set(whole.counts) >= {"curvature", "grasp_type"}
            for family in part.counts:
                np.testing.assert_array_equal(part.counts[family][:k], whole.counts[family][:k],
                                              err_msg=f"{family}, {where}")
            np.testing.assert_array_equal(part.descriptors[:k], whole.descriptors[:k],
                                          err_msg=where)
            # ... and every step the whole session ends by the cut (less the lag) is
            # there: an absent hold of a pick-and-place, dated at the transport's
            # start, appeared only once the transport had ended, a second later
            ended = int((whole.is_complete & (whole.t_end <= c - 0.15)).sum())
            assert k >= ended, (where, part.names, whole.names)


def _assert_same_steps(a: StepFeatures, b: StepFeatures) -> None:
    assert (a.layout, a.names, a.open_ended) == (b.layout, b.names, b.open_ended)
    np.testing.assert_array_equal(a.t_end, b.t_end)
    np.testing.assert_array_equal(a.descriptors, b.descriptors)
    np.testing.assert_array_equal(a.is_complete, b.is_complete)
    assert list(a.counts) == list(b.counts)
    for family in a.counts:
        np.testing.assert_array_equal(a.counts[family], b.counts[family], err_msg=family)
    assert [(n, t) for n, t, _ in a.events] == [(n, t) for n, t, _ in b.events]


def test_training_prefixes_are_the_session_cut_every_quarter_second(
    sessions: list[Session],
) -> None:
    """extract_prefixes reads the per-sample evidence once; what it gives must be
    exactly what extract_steps gives for the session cut at each 0.25 s."""
    for session in sessions[:2]:
        t = session.tracker.t  # type: ignore[union-attr]
        cuts = np.arange(t[0] + PREFIX_EVERY_S, t[-1], PREFIX_EVERY_S)
        prefixes = extract_prefixes(session)
        assert len(prefixes) == len(cuts)
        for cut, steps in zip(cuts, prefixes, strict=True):
            _assert_same_steps(steps, extract_steps(session.until(float(cut))))


def test_prefix_method_keeps_the_events_seen_so_far(sessions: list[Session]) -> None:
    steps = extract_steps(_lift_session(sessions), StepConfig(steps="phases"))
    first = steps.prefix(1)
    assert first.names == ("reach",)
    assert all(t <= first.t_end[0] for _, t, _ in first.events)
    assert steps.prefix(steps.n_steps).events == steps.events
    assert steps.prefix(0).n_steps == 0 and steps.prefix(0).events == ()


def test_slices_layout_gives_n_slices(sessions: list[Session]) -> None:
    steps = extract_steps(sessions[2], StepConfig(steps="slices", n_steps=8, rescale="per-axis"))
    assert steps.names == tuple(f"slice{i + 1}" for i in range(8))
    assert np.all(np.diff(steps.t_end) >= 0.0)
    assert steps.counts["orientation"].shape == (8, 2)


def test_hand_trajectory_is_the_trackers_hand(sessions: list[Session]) -> None:
    session = sessions[0]
    t, points = hand_trajectory(session)
    tracker = session.tracker
    assert tracker is not None
    np.testing.assert_array_equal(t, tracker.t)
    np.testing.assert_array_equal(points, tracker.hand_position())


def test_too_short_session_raises_trajectory_too_short(sessions: list[Session]) -> None:
    short = sessions[0].until(0.02)  # 5 samples at 240 Hz, the paper's filter needs 11
    with pytest.raises(TrajectoryTooShort, match=r"s01_.*hand trajectory: needed at least 11"):
        extract_steps(short, StepConfig(steps="slices"))
    assert extract_steps(short, StepConfig(steps="period")).n_steps == 1  # the step in progress
    reach = extract_steps(short)  # the phases layout: the reach in progress
    assert reach.names == ("reach",) and not reach.is_complete[0]


def test_session_without_tracker_or_camera_raises(sessions: list[Session]) -> None:
    glove_only = Session(name="gloves", glove=sessions[0].glove, labels={"task": "x"})
    with pytest.raises(TaskError, match=r"^gloves: no tracker or camera stream"):
        extract_steps(glove_only)
    with pytest.raises(TaskError, match="no tracker or camera stream"):
        hand_trajectory(Session(name="empty"))


def test_unknown_layout_is_refused(sessions: list[Session]) -> None:
    with pytest.raises(TaskError, match=r"steps: expected one of auto, period.*got 'arcs'"):
        extract_steps(sessions[0], StepConfig(steps="arcs"))
