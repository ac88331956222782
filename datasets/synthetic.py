"""Simulated multimodal sessions of pick-and-place and pick-and-lift.

Each session is one trial of one subject: a reach to a mug or a box with a top
(precision, from above) or a side (cylindrical, from beside) grasp, then the
task, sampled as the real devices would be - a Polhemus Liberty with five
fingertip markers and one object marker (240 Hz), a 22-sensor CyberGlove
(100 Hz) and a Tekscan grip pad (100 Hz). Subjects differ in speed, path
height, when along the reach the hand rises (001 §V.C), rest position, hand
size, how long they hold before lifting, lift height, transport distance,
grip force and glove calibration, so the classes overlap across subjects; the
recordings run on for a varying time after the hand is back at rest, so a cut
at a given fraction of the duration falls in different phases.

Session frame: metres, z up, the table is z = 0; the object marker sits at
the centre of the object's base, near (0, 0, 0) with per-trial jitter. Time 0
is the trigger; every stream starts at 0 with samples at exact multiples of
1 / rate.

Ground truth (exact, from the generator; boundaries are the physically
observable events that the phase rules of docs/design.md#methods detect):

- ``reach``: 0 -> contact (the hand stops on the object; the grip force starts
  rising at contact).
- ``load``: contact -> lift-off, the first instant the object has risen 3 mm.
- ``lift``: lift-off -> end of the vertical rise: for pick-and-place the start
  of horizontal transport, for pick-and-lift the moment the object reaches its
  lift height.
- ``hold`` (pick-and-lift only): the object is static in the air.
- ``transport``: the object moves while held after the lift or hold until it
  touches the table again (the horizontal carry and set-down of
  pick-and-place; the lowering back of pick-and-lift).
- ``release``: table touch -> the grip force is back within 0.05 N of its
  baseline (the noise-free force, baseline 0 N).
- ``withdraw``: release end -> end of the session.

Events: ``grasp`` at contact and ``release`` at the release end, each with the
hand position then (mean of the noise-free thumb and index tips).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from datasets import _motion as mo
from datasets._trial import (
    OBJECTS,
    ObjectShape,
    SubjectStyle,
    TrialPlan,
    object_path,
    plan_trial,
)
from datasets.cyberglove import CYBERGLOVE_22
from datasets.phase_thresholds import LIFT_OFF_M, RELEASE_FORCE_N
from datasets.rotations import quaternion_to_matrix
from datasets.session import Event, GloveStream, Session, TactileStream, TrackerStream

__all__ = ["GRASPS", "LIFT_OFF_M", "OBJECTS", "RELEASE_FORCE_N", "STATIONS", "TASKS",
           "ObjectShape", "SimulationConfig", "SubjectStyle", "dataset_names",
           "draw_subject",
           "simulate_dataset", "simulate_session"]

#: The manipulation tasks and grasps the simulator performs.
TASKS = ("pick-and-place", "pick-and-lift")
GRASPS = ("top", "side")

#: Tracker station roles in the order of the position/orientation arrays.
STATIONS = (*mo.FINGERS, "object")

def draw_subject(rng: np.random.Generator, index: int) -> SubjectStyle:
    """Draw the style of subject number ``index`` (0-based; named ``s{index+1:02d}``).

    Raises
    ------
    ValueError
        When ``index`` is negative.
    """
    if index < 0:
        raise ValueError(f"index: expected a subject number >= 0, got {index}")
    u = rng.uniform
    return SubjectStyle(
        subject=f"s{index + 1:02d}",
        reach_duration_s=u(0.6, 1.3),
        tempo=u(0.8, 1.25),
        peak_velocity_fraction=u(0.34, 0.46),
        path_height_m=u(0.02, 0.12),
        side_height_ratio=u(0.35, 1.0),
        rise_onset=u(0.3, 0.7),
        rotation_onset=u(0.05, 0.45),
        rest_distance_m=u(0.25, 0.6),
        rest_bearing_rad=u(-0.5, 0.5),
        hand_scale=u(0.88, 1.12),
        aperture_margin_m=u(0.015, 0.045),
        top_tilt_rad=u(0.05, 0.5),
        side_roll_rad=u(1.0, 1.5),
        lift_height_m=u(0.12, 0.30),
        place_clearance_m=u(0.02, 0.09),
        transport_distance_m=u(0.2, 0.45),
        transport_bearing_rad=u(-1.2, 1.2),
        grip_force_n=u(3.0, 7.0),
        noise_level=u(0.7, 1.4),
        glove_offset_counts=tuple(rng.normal(0.0, 10.0, 22).round(1)),
        posture_bias_deg=tuple(rng.normal(0.0, 6.0, 22).round(1)),
        lift_delay_s=u(0.0, 1.0),  # drawn last: the other traits of a seed stay as they were
    )


@dataclass(frozen=True)
class SimulationConfig:
    """Device rates and noise of the simulated recordings.

    Attributes
    ----------
    tracker_rate_hz : float, default 240.0 (Polhemus Liberty, six stations)
    glove_rate_hz : float, default 100.0 (CyberGlove II, 22 sensors)
    tactile_rate_hz : float, default 100.0 (Tekscan Grip)
    tactile_rows, tactile_cols : int, default 16 x 10 sensels of the grip pad
    sensel_area_m2 : float, default 1.61e-5 m² (0.161 cm², a 4 mm pitch: the
        Tekscan Grip 4256E's ~6.2 sensels/cm²)
    tracker_noise_mm : float, default 0.7, white position noise (std) per axis
    tracker_drift_mm : float, default 0.5, RMS slow drift per axis (4-20 s periods)
    orientation_noise_deg : float, default 0.5, std of the rotation noise per axis
    glove_noise_counts : float, default 1.0, std of the raw glove noise (±2 counts)
    glove_gain_counts_per_deg : float, default 1.6, raw counts per degree of flexure
    tactile_noise_kpa : float, default 0.3, std of the per-sensel pressure noise
    tactile_threshold_kpa : float, default 1.0, readings below it are zeroed, as
        the Tekscan NOISE_THRESHOLD does (keeps the unloaded baseline < 0.02 N)
    dead_sensels : int, default 3, sensels that always read 0
    object_jitter_m : float, default 0.02, std of the object's start position (x, y)
    trial_jitter : float, default 0.06, relative std of per-trial durations and sizes
    hold_s : (float, float), default (0.4, 1.0), bounds of the uniform pick-and-lift hold
    onset_s : (float, float), default (0.1, 0.3), bounds of the uniform trigger-to-movement
        onset
    """

    tracker_rate_hz: float = 240.0
    glove_rate_hz: float = 100.0
    tactile_rate_hz: float = 100.0
    tactile_rows: int = 16
    tactile_cols: int = 10
    sensel_area_m2: float = 1.61e-5
    tracker_noise_mm: float = 0.7
    tracker_drift_mm: float = 0.5
    orientation_noise_deg: float = 0.5
    glove_noise_counts: float = 1.0
    glove_gain_counts_per_deg: float = 1.6
    tactile_noise_kpa: float = 0.3
    tactile_threshold_kpa: float = 1.0
    dead_sensels: int = 3
    object_jitter_m: float = 0.02
    trial_jitter: float = 0.06
    hold_s: tuple[float, float] = (0.4, 1.0)
    onset_s: tuple[float, float] = (0.1, 0.3)


def _check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(allowed)}, got {value!r}")


def _poses(plan: TrialPlan, style: SubjectStyle, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free station positions (n, 6, 3) and orientations (n, 6, 4).

    The reach and the withdrawal move the grasp centre (mean of thumb and index
    tips) along a smooth arc, as the transport component of prehension does;
    the palm follows from the hand's current orientation and posture.
    """
    t_contact = plan.phases[0].end
    held = t >= t_contact
    away = t >= plan.withdraw_start
    # The wrist turns toward the grasp over the reach (000 §IV.C) and back on withdrawal.
    frac = (t - plan.onset) / plan.reach_s
    turn = mo.minimum_jerk((frac - plan.rotation_onset) / (0.9 - plan.rotation_onset))
    q = mo.slerp(plan.q_rest, plan.q_grasp, np.where(held, 1.0, turn))
    back = mo.minimum_jerk((t - plan.withdraw_start) / (0.5 * plan.withdraw_s))
    q = np.where(away[:, None], mo.slerp(plan.q_grasp, plan.q_rest_end, back), q)
    rot = quaternion_to_matrix(q)
    keys = mo.keyframes(t, plan.key_times, plan.key_values[:, :2])
    offsets, flexion = mo.finger_offsets(keys[:, 1], keys[:, 0], plan.opposition,
                                         style.finger_lengths_m, style.palm_size_m)
    centre = np.einsum("nij,nj->ni", rot, offsets[:, :2, :].mean(axis=1))
    # Grasp centre at rest, at contact, when withdrawing and back at rest (world).
    ends = np.array([plan.onset, t_contact, plan.withdraw_start, plan.key_times[-1]])
    end_keys = mo.keyframes(ends, plan.key_times, plan.key_values[:, :2])
    end_offsets, _ = mo.finger_offsets(end_keys[:, 1], end_keys[:, 0], plan.opposition,
                                       style.finger_lengths_m, style.palm_size_m)
    end_centre = end_offsets[:, :2, :].mean(axis=1)
    grasp_rot = quaternion_to_matrix(plan.q_grasp)
    placed = object_path(plan, ends[2:3])[0] - plan.object_start
    c_rest = plan.rest + quaternion_to_matrix(plan.q_rest) @ end_centre[0]
    c_contact = plan.palm_contact + grasp_rot @ end_centre[1]
    c_release = plan.palm_contact + placed + grasp_rot @ end_centre[2]
    c_rest_end = plan.rest_end + quaternion_to_matrix(plan.q_rest_end) @ end_centre[3]
    obj = object_path(plan, t)
    moved = obj - plan.object_start
    reach = mo.point_to_point(t, plan.onset, plan.reach_s, c_rest, c_contact, plan.reach_height,
                 style.rise_onset, plan.peak_fraction) - centre
    withdraw = mo.point_to_point(t, plan.withdraw_start, plan.withdraw_s, c_release, c_rest_end,
                    plan.withdraw_height, 0.65, plan.peak_fraction) - centre
    palm = np.where(held[:, None], plan.palm_contact + moved, reach)
    palm = np.where(away[:, None], withdraw, palm)
    tips, tip_q = mo.fingertips(palm, rot, offsets, flexion)
    half = plan.object_yaw / 2.0
    obj_q = np.broadcast_to([np.cos(half), 0.0, 0.0, np.sin(half)], (t.size, 4))
    return (np.concatenate([tips, obj[:, None, :]], axis=1),
            np.concatenate([tip_q, obj_q[:, None, :]], axis=1))


def _tracker(plan: TrialPlan, style: SubjectStyle, rng: np.random.Generator,
             config: SimulationConfig) -> TrackerStream:
    t = mo.sample_times(plan.end, config.tracker_rate_hz)
    positions, orientations = _poses(plan, style, t)
    scale = style.noise_level * 1e-3
    positions = positions + rng.normal(0.0, config.tracker_noise_mm * scale, positions.shape)
    positions += mo.slow_drift(t, rng, config.tracker_drift_mm * scale, 3)[:, None, :]
    # Small random rotations q_n = (1, δ/2) compose with the true orientation.
    delta = rng.normal(0.0, np.radians(config.orientation_noise_deg) * style.noise_level,
                       orientations.shape[:2] + (3,))
    noise_q = np.concatenate([np.ones(delta.shape[:2] + (1,)), delta / 2.0], axis=-1)
    noise_q /= np.linalg.norm(noise_q, axis=-1, keepdims=True)
    orientations = mo.quaternion_multiply(noise_q, orientations)
    orientations *= np.where(orientations[..., :1] < 0, -1.0, 1.0)
    return TrackerStream(t=t, positions=positions, orientations=orientations, stations=STATIONS)


def _glove(plan: TrialPlan, style: SubjectStyle, rng: np.random.Generator,
           config: SimulationConfig) -> GloveStream:
    t = mo.sample_times(plan.end, config.glove_rate_hz)
    angles = mo.keyframes(t, plan.key_times, plan.key_values[:, 2:])
    counts = (mo.GLOVE_ZERO_COUNTS + np.asarray(style.glove_offset_counts)
              + config.glove_gain_counts_per_deg * angles)
    counts += rng.normal(0.0, config.glove_noise_counts * style.noise_level, counts.shape)
    raw = np.clip(np.rint(counts), 0, 255).astype(np.int64)
    return GloveStream(t=t, raw=raw, sensor_names=CYBERGLOVE_22)


def _tactile(plan: TrialPlan, style: SubjectStyle, rng: np.random.Generator,
             config: SimulationConfig) -> TactileStream:
    t = mo.sample_times(plan.end, config.tactile_rate_hz)
    rows, cols = config.tactile_rows, config.tactile_cols
    template = mo.tactile_template(plan.grasp, rows, cols, rng)
    dead = rng.choice(rows * cols, size=min(config.dead_sensels, rows * cols), replace=False)
    force = mo.keyframes(t, plan.force_times, plan.force_values)[:, 0]
    # p = F w / A, in kPa, so that sum(p) * 1e3 * A = F before noise.
    pressure = force[:, None, None] * template / (config.sensel_area_m2 * 1e3)
    pressure = pressure + rng.normal(0.0, config.tactile_noise_kpa * style.noise_level,
                                     pressure.shape)
    pressure[pressure < config.tactile_threshold_kpa] = 0.0
    pressure.reshape(t.size, -1)[:, dead] = 0.0
    total = pressure.sum(axis=(1, 2)) * 1e3 * config.sensel_area_m2
    return TactileStream(t=t, pressure_kpa=pressure, total_force_n=total,
                         sensel_area_m2=config.sensel_area_m2)


def simulate_session(task: str, grasp: str, style: SubjectStyle, trial: int,
                     rng: np.random.Generator,
                     config: SimulationConfig = SimulationConfig()) -> Session:
    """Simulate one trial with every device stream and its ground truth.

    Parameters
    ----------
    task : ``"pick-and-place"`` or ``"pick-and-lift"``
    grasp : ``"top"`` or ``"side"``
    style : the subject's :class:`SubjectStyle`
    trial : int, trial number (used in the name and labels)
    rng : numpy.random.Generator, the only source of randomness
    config : device rates and noise

    Returns
    -------
    Session
        Named ``"{subject}_{task}_{grasp}_t{trial}"``, with tracker, glove and
        tactile streams, ``truth_phases`` and ``truth_events`` as defined in the
        module docstring, ``object_position`` the object's start, shape (3,).

    Raises
    ------
    ValueError
        When ``task`` or ``grasp`` is not one of :data:`TASKS` / :data:`GRASPS`.
    """
    _check_choice("task", task, TASKS)
    _check_choice("grasp", grasp, GRASPS)
    plan = plan_trial(task, grasp, style, rng, trial_jitter=config.trial_jitter,
                      object_jitter_m=config.object_jitter_m, hold_s=config.hold_s,
                      onset_s=config.onset_s)
    t_contact, t_release = plan.phases[0].end, plan.phases[-1].start
    truth_positions, _ = _poses(plan, style, np.array([t_contact, t_release]))
    hand = truth_positions[:, :2, :].mean(axis=1)
    events = tuple(Event(name, when, (float(p[0]), float(p[1]), float(p[2])))
                   for name, when, p in (("grasp", t_contact, hand[0]),
                                         ("release", t_release, hand[1])))
    return Session(
        name=f"{style.subject}_{task}_{grasp}_t{trial}",
        labels={"task": task, "grasp": grasp, "subject": style.subject,
                "object": plan.shape.name, "trial": str(trial)},
        tracker=_tracker(plan, style, rng, config),
        glove=_glove(plan, style, rng, config),
        tactile=_tactile(plan, style, rng, config),
        truth_phases=plan.phases,
        truth_events=events,
        object_position=plan.object_start.copy(),
        source={"generator": "prehension.synthetic",
                "tracker_rate_hz": str(config.tracker_rate_hz),
                "glove_rate_hz": str(config.glove_rate_hz),
                "tactile_rate_hz": str(config.tactile_rate_hz)},
    )


def simulate_dataset(subjects: int, trials: int, seed: int,
                     config: SimulationConfig = SimulationConfig()) -> Iterator[Session]:
    """Simulate ``trials`` trials of every (task, grasp) pair for each subject.

    Subject ``i``'s style comes from ``default_rng((seed, 0, i))`` and each
    session from ``default_rng((seed, 1, i, combo, trial))``, so any session can
    be regenerated alone and the dataset is identical for a seed.

    Yields
    ------
    Session
        In subject, task, grasp, trial order (trials numbered from 1); ``source``
        holds ``"seed"``.

    Raises
    ------
    ValueError
        When ``subjects`` or ``trials`` is below 1 or ``seed`` is negative.
    """
    for name, value in (("subjects", subjects), ("trials", trials)):
        if value < 1:
            raise ValueError(f"{name}: expected an integer >= 1, got {value}")
    if seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed}")
    for index in range(subjects):
        style = draw_subject(np.random.default_rng((seed, 0, index)), index)
        for combo, (task, grasp) in enumerate((k, g) for k in TASKS for g in GRASPS):
            for trial in range(1, trials + 1):
                rng = np.random.default_rng((seed, 1, index, combo, trial))
                session = simulate_session(task, grasp, style, trial, rng, config)
                yield replace(session, source={**session.source, "seed": str(seed)})


def dataset_names(subjects: int, trials: int) -> list[str]:
    """The session names :func:`simulate_dataset` yields, in its order, without
    simulating (so a command can check its outputs before the work)."""
    return [f"s{index + 1:02d}_{task}_{grasp}_t{trial}" for index in range(subjects)
            for task in TASKS for grasp in GRASPS for trial in range(1, trials + 1)]
