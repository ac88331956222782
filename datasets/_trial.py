"""The plan of one simulated trial: every random choice and event time (:mod:`datasets.synthetic`).

:func:`plan_trial` draws a trial's geometry (where the object and the resting
hand are, how the grasp turns the palm), its hand postures and its event
timeline from the subject's style; the simulator then samples every device
stream from the plan. The per-trial random ranges are the fields of
:class:`TrialRanges`; the draws happen in a fixed order, so that a seed gives
the same trial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datasets import _motion as mo
from datasets.phase_thresholds import LIFT_OFF_M, RELEASE_FORCE_N
from datasets.rotations import matrix_to_quaternion
from datasets.session import Phase


@dataclass(frozen=True)
class ObjectShape:
    """A graspable object: ``width`` is the grip width (mug diameter, box side)."""

    name: str
    width_m: float
    height_m: float
    mass_kg: float


#: The objects a trial may use.
OBJECTS = (ObjectShape("mug", 0.082, 0.095, 0.30), ObjectShape("box", 0.065, 0.110, 0.20))


_UP = np.array([0.0, 0.0, 1.0])
#: Direction from the index tip to the thumb tip (palm frame) in each grasp.
_OPPOSITION = {"top": np.array([-0.95, 0.3, 0.0]), "side": np.array([-0.7, 0.35, 0.6])}
#: Marker thickness added to the object width in the thumb-index distance, m.
_MARKER_GAP_M = 0.012


@dataclass(frozen=True)
class TrialRanges:
    """Per-trial random ranges of :func:`plan_trial`.

    Pairs are ``(low, high)``: the bounds of a uniform draw, or the bounds a
    normal draw is clipped to; ``*_std`` fields are standard deviations of
    normal draws about the subject's value (or zero).

    Attributes
    ----------
    jitter_bounds : (float, float), default (0.8, 1.2)
        Clip of the relative jitter factor of durations and sizes (its std is
        :attr:`SimulationConfig.trial_jitter`).
    rest_curl_rad : (float, float), default (0.3, 0.45)
        Finger curl of the resting hand.
    open_curl_rad : (float, float), default (0.05, 0.15)
        Finger curl at peak aperture.
    top_curl_rad, side_curl_rad : (float, float), default (0.5, 0.75), (0.9, 1.15)
        Finger curl of a top (precision) and a side (cylindrical) grasp.
    bearing_std_rad : float, default 0.05
        Rest direction about the subject's.
    rest_return_std_m : float, default 0.015
        Where the hand comes back to rest, per table axis (x, y).
    rest_yaw_std_rad : float, default 0.1
        Yaw of the resting hand about the vertical.
    grasp_angle_std_rad : float, default 0.06
        Top-grasp tilt and side-grasp roll about the subject's.
    top_tilt_bounds_rad, side_roll_bounds_rad : (float, float), default (0, 0.6), (0.95, 1.6)
        Clip of the top-grasp tilt and of the side-grasp roll.
    onset_s : (float, float), default (0.1, 0.3)
        Trigger to movement onset.
    peak_aperture_at : (float, float), default (0.6, 0.75)
        Fraction of the reach at which the aperture peaks.
    load_s : (float, float), default (0.1, 0.3)
        Load phase before the subject's tempo, and its bounds after (the
        grip force rises over it; the subject's ``lift_delay_s`` is added).
    carry_distance_bounds_m : (float, float), default (0.18, 0.47)
        Clip of the pick-and-place carry.
    carry_heading_std_rad : float, default 0.15
        Carry direction about the subject's.
    carry_arc_m : (float, float), default (0, 0.02)
        Height of the arc over the carry.
    lift_drift_back_m : (float, float), default (0, 0.03)
        Pick-and-lift: backward drift of the object while it rises.
    lift_drift_side_std_m : float, default 0.01
        Pick-and-lift: sideways drift while it rises.
    hold_s : (float, float), default (0.4, 1.0)
        Pick-and-lift hold.
    set_down_std_m : float, default 0.008
        Pick-and-lift: where the object is set down, per table axis, about
        its start.
    grip_bounds_n : (float, float), default (3, 10)
        Clip of the grip force.
    release_delay_s : (float, float), default (0.02, 0.1)
        Table touch to the grip force starting to fall.
    release_fall_s : (float, float), default (0.15, 0.35)
        Duration of the fall of the grip force.
    withdraw_delay_s : (float, float), default (0.02, 0.15)
        Release end to the withdrawal.
    final_rest_s : (float, float), default (0.2, 1.0)
        The hand at rest after the withdrawal, until the recording ends (the
        recordings do not end on cue, so a given fraction of one falls in
        different phases).
    posture_std_deg : float, default 3.0
        Glove angles of a grasp about the subject's posture.
    peak_velocity_std : float, default 0.015
        Where in the reach the speed peaks, about the subject's fraction.
    peak_velocity_bounds : (float, float), default (0.3, 0.5)
        Clip of that fraction.
    """

    jitter_bounds: tuple[float, float] = (0.8, 1.2)
    rest_curl_rad: tuple[float, float] = (0.3, 0.45)
    open_curl_rad: tuple[float, float] = (0.05, 0.15)
    top_curl_rad: tuple[float, float] = (0.5, 0.75)
    side_curl_rad: tuple[float, float] = (0.9, 1.15)
    bearing_std_rad: float = 0.05
    rest_return_std_m: float = 0.015
    rest_yaw_std_rad: float = 0.1
    grasp_angle_std_rad: float = 0.06
    top_tilt_bounds_rad: tuple[float, float] = (0.0, 0.6)
    side_roll_bounds_rad: tuple[float, float] = (0.95, 1.6)
    onset_s: tuple[float, float] = (0.1, 0.3)
    peak_aperture_at: tuple[float, float] = (0.6, 0.75)
    load_s: tuple[float, float] = (0.1, 0.3)
    carry_distance_bounds_m: tuple[float, float] = (0.18, 0.47)
    carry_heading_std_rad: float = 0.15
    carry_arc_m: tuple[float, float] = (0.0, 0.02)
    lift_drift_back_m: tuple[float, float] = (0.0, 0.03)
    lift_drift_side_std_m: float = 0.01
    hold_s: tuple[float, float] = (0.4, 1.0)
    set_down_std_m: float = 0.008
    grip_bounds_n: tuple[float, float] = (3.0, 10.0)
    release_delay_s: tuple[float, float] = (0.02, 0.1)
    release_fall_s: tuple[float, float] = (0.15, 0.35)
    withdraw_delay_s: tuple[float, float] = (0.02, 0.15)
    final_rest_s: tuple[float, float] = (0.2, 1.0)
    posture_std_deg: float = 3.0
    peak_velocity_std: float = 0.015
    peak_velocity_bounds: tuple[float, float] = (0.3, 0.5)


@dataclass(frozen=True, eq=False)
class TrialPlan:
    """Every random choice and event time of one trial (seconds, metres); see :func:`plan_trial`."""

    task: str
    grasp: str
    shape: ObjectShape
    object_start: np.ndarray
    object_yaw: float
    moves: tuple[np.ndarray, np.ndarray, np.ndarray]  # starts, durations, deltas (object)
    bump: tuple[float, float, float]  # start, duration, height of the carry's arc
    rest: np.ndarray
    rest_end: np.ndarray
    palm_contact: np.ndarray
    q_rest: np.ndarray
    q_grasp: np.ndarray
    q_rest_end: np.ndarray
    opposition: np.ndarray
    onset: float
    reach_s: float
    peak_fraction: float
    reach_height: float
    rotation_onset: float
    withdraw_start: float
    withdraw_s: float
    withdraw_height: float
    key_times: np.ndarray
    key_values: np.ndarray  # (k, 2 + 22): aperture, curl, glove angles (deg)
    force_times: np.ndarray
    force_values: np.ndarray
    phases: tuple[Phase, ...]
    end: float


@dataclass(frozen=True)
class SubjectStyle:
    """How one subject moves; drawn by :func:`datasets.synthetic.draw_subject`.

    Attributes
    ----------
    subject : str, e.g. ``"s03"``
    reach_duration_s : float, movement time of the reach (0.6-1.3 s)
    tempo : float, duration factor of the later phases (load, lift, transport, withdraw)
    peak_velocity_fraction : float, where in the reach the speed peaks (0.34-0.46)
    path_height_m : float, arc of the reach above the straight path (0.02-0.12 m)
    side_height_ratio : float, share of that arc kept for side grasps (0.35-1)
    rise_onset : float, fraction of the reach at which the hand is half-way up
        (0.3 = rises early, 0.7 = rises near the object; 001 §V.C)
    rotation_onset : float, fraction of the reach when the wrist starts turning
    rest_distance_m : float, rest position of the palm from the object (0.25-0.6 m)
    rest_bearing_rad : float, direction of the rest position about the -x axis
    hand_scale : float, finger and palm lengths relative to an average hand
    aperture_margin_m : float, peak aperture beyond the object width (0.015-0.045 m)
    top_tilt_rad : float, tilt of the palm normal from vertical in a top grasp
    side_roll_rad : float, tilt of the palm normal from vertical in a side grasp
    lift_height_m : float, pick-and-lift height (0.12-0.30 m)
    lift_delay_s : float, pause between the grip and the lift-off (0-1 s, times
        the trial jitter): some subjects lift as soon as they hold the object,
        others settle the grip first, so the lift falls at different moments
    place_clearance_m : float, pick-and-place rise before the carry (0.02-0.09 m)
    transport_distance_m : float, pick-and-place carry (0.2-0.45 m)
    transport_bearing_rad : float, direction of the carry relative to the reach
    grip_force_n : float, pick-and-place grip force (3-7 N; lifts grip harder)
    noise_level : float, multiplies every device noise (0.7-1.4)
    glove_offset_counts : tuple of 22 float, this subject's glove calibration offsets
    posture_bias_deg : tuple of 22 float, this subject's deviation from the mean grasp posture
    """

    subject: str
    reach_duration_s: float
    tempo: float
    peak_velocity_fraction: float
    path_height_m: float
    side_height_ratio: float
    rise_onset: float
    rotation_onset: float
    rest_distance_m: float
    rest_bearing_rad: float
    hand_scale: float
    aperture_margin_m: float
    top_tilt_rad: float
    side_roll_rad: float
    lift_height_m: float
    lift_delay_s: float
    place_clearance_m: float
    transport_distance_m: float
    transport_bearing_rad: float
    grip_force_n: float
    noise_level: float
    glove_offset_counts: tuple[float, ...]
    posture_bias_deg: tuple[float, ...]

    @property
    def finger_lengths_m(self) -> np.ndarray:
        """Thumb..pinky lengths from knuckle to marker, shape (5,), metres."""
        return self.hand_scale * np.array([0.060, 0.072, 0.080, 0.075, 0.060])

    @property
    def palm_size_m(self) -> tuple[float, float]:
        """Palm (length, width), metres."""
        return 0.095 * self.hand_scale, 0.085 * self.hand_scale


def plan_trial(task: str, grasp: str, style: SubjectStyle, rng: np.random.Generator,
               ranges: TrialRanges, *, trial_jitter: float, object_jitter_m: float) -> TrialPlan:
    """Draw one trial: geometry, postures and the event timeline.

    Parameters
    ----------
    task : ``"pick-and-place"`` or ``"pick-and-lift"`` (checked by the caller)
    grasp : ``"top"`` or ``"side"`` (checked by the caller)
    style : the subject's :class:`SubjectStyle`
    rng : numpy.random.Generator, the only source of randomness
    ranges : :class:`TrialRanges`, ``SimulationConfig.trial``
    trial_jitter, object_jitter_m : ``SimulationConfig.trial_jitter`` and
        ``SimulationConfig.object_jitter_m``

    Returns
    -------
    TrialPlan
    """
    u = rng.uniform

    def jit() -> float:
        return float(np.clip(rng.normal(1.0, trial_jitter), *ranges.jitter_bounds))

    place = task == "pick-and-place"
    holds: tuple[Phase, ...]
    shape = OBJECTS[int(rng.integers(len(OBJECTS)))]
    radius = shape.width_m / 2.0
    obj0 = np.array([*rng.normal(0.0, object_jitter_m, 2), 0.0])
    bearing = style.rest_bearing_rad + rng.normal(0.0, ranges.bearing_std_rad)
    fwd = np.array([np.cos(bearing), np.sin(bearing), 0.0])
    left = np.cross(_UP, fwd)
    lengths, palm = style.finger_lengths_m, style.palm_size_m

    # Hand: rest palm-down on the table; the grasp turns it (000 §IV.C).
    curl_rest, curl_open = u(*ranges.rest_curl_rad), u(*ranges.open_curl_rad)
    curl_grasp = u(*ranges.top_curl_rad) if grasp == "top" else u(*ranges.side_curl_rad)
    rest = obj0 - fwd * style.rest_distance_m * jit()
    rest[2] = 0.012 + lengths[2] * np.sin(curl_rest)
    rest_end = rest + np.array([*rng.normal(0.0, ranges.rest_return_std_m, 2), 0.0])
    yaw = mo.rotation_about(_UP, rng.normal(0.0, ranges.rest_yaw_std_rad))
    q_rest = matrix_to_quaternion(mo.palm_frame(yaw @ fwd, _UP))
    q_rest_end = matrix_to_quaternion(mo.palm_frame(yaw @ fwd, _UP))
    if grasp == "top":
        tilt = style.top_tilt_rad + rng.normal(0.0, ranges.grasp_angle_std_rad)
        tilt = float(np.clip(tilt, *ranges.top_tilt_bounds_rad))
        grasp_frame = mo.palm_frame(fwd, _UP * np.cos(tilt) + fwd * np.sin(tilt))
        tip = obj0 + fwd * 0.85 * radius + _UP * (shape.height_m + 0.006)
    else:
        roll = style.side_roll_rad + rng.normal(0.0, ranges.grasp_angle_std_rad)
        roll = float(np.clip(roll, *ranges.side_roll_bounds_rad))
        grasp_frame = mo.palm_frame(fwd, _UP * np.cos(roll) - left * np.sin(roll))
        tip = obj0 + fwd * 0.8 * radius + left * 0.3 * radius + _UP * (0.02 + 0.72 * palm[1])
    opposition = _OPPOSITION[grasp] / np.linalg.norm(_OPPOSITION[grasp])
    aperture_rest = 0.045 * style.hand_scale * jit()
    side_extra = 0.0 if grasp == "top" else 0.008
    aperture_contact = shape.width_m + _MARKER_GAP_M + side_extra
    aperture_peak = aperture_contact + side_extra + style.aperture_margin_m * jit()
    offsets, _ = mo.finger_offsets(np.array([curl_grasp]), np.array([aperture_contact]),
                                   opposition, lengths, palm)
    palm_contact = tip - grasp_frame @ offsets[0, 1]

    # Timeline.
    onset = u(*ranges.onset_s)
    reach_s = style.reach_duration_s * jit() * (1.05 if place else 1.0)
    t_contact = onset + reach_s
    grip_rise_s = float(np.clip(u(*ranges.load_s) * style.tempo, *ranges.load_s))
    load_s = grip_rise_s + style.lift_delay_s * jit()
    t_lift = t_contact + load_s
    if place:
        lift_s = 0.35 * style.tempo * jit()
        clearance = style.place_clearance_m * jit()
        distance = style.transport_distance_m * jit()
        distance = float(np.clip(distance, *ranges.carry_distance_bounds_m))
        heading = style.transport_bearing_rad + rng.normal(0.0, ranges.carry_heading_std_rad)
        carry = distance * (np.cos(heading) * fwd + np.sin(heading) * left)
        carry_s = (0.5 + 1.0 * distance) * style.tempo * jit()
        t_carry = t_lift + 0.8 * lift_s  # horizontal motion starts: end of the lift phase
        t_lower = t_carry + 0.45 * carry_s
        t_touch = t_carry + carry_s
        starts = np.array([t_lift, t_carry, t_lower])
        durations = np.array([lift_s, carry_s, t_touch - t_lower])
        deltas = np.array([_UP * clearance, carry, -_UP * clearance])
        bump = (t_carry, carry_s, u(*ranges.carry_arc_m))
        t_lift_end, holds = t_carry, ()
    else:
        height = style.lift_height_m * jit()
        lift_s = (0.4 + 1.5 * height) * style.tempo * jit()
        drift = (-fwd * u(*ranges.lift_drift_back_m)
                 + left * rng.normal(0.0, ranges.lift_drift_side_std_m))
        t_lift_end = t_lift + lift_s
        t_hold_end = t_lift_end + u(*ranges.hold_s)
        lower_s = (0.4 + 1.5 * height) * style.tempo * jit()
        back = np.array([*rng.normal(0.0, ranges.set_down_std_m, 2), 0.0]) - drift
        t_touch = t_hold_end + lower_s
        starts = np.array([t_lift, t_hold_end])
        durations = np.array([lift_s, lower_s])
        deltas = np.array([_UP * height + drift, back - _UP * height])
        bump = (t_lift, 1.0, 0.0)
        holds = (Phase("hold", t_lift_end, t_hold_end),)
    moves = (starts, durations, deltas)
    grip = float(np.clip(style.grip_force_n * jit() * (1.0 if place else 1.35)
                         + 4.0 * shape.mass_kg, *ranges.grip_bounds_n))
    t_drop = t_touch + u(*ranges.release_delay_s)
    fall_s = u(*ranges.release_fall_s)
    # Release ends when the falling force is within RELEASE_FORCE_N of the baseline.
    t_release = t_drop + fall_s * mo.invert_increasing(
        lambda x: float(mo.minimum_jerk(x)), 1.0 - RELEASE_FORCE_N / grip, 0.0, 1.0)
    t_withdraw = t_release + u(*ranges.withdraw_delay_s)
    withdraw_s = style.reach_duration_s * style.tempo * jit()
    end = t_withdraw + withdraw_s + u(*ranges.final_rest_s)

    def t_object_z(level: float) -> float:
        def z(x: float) -> float:
            return float(mo.segment_sum(np.array([x]), starts[:1], durations[:1], deltas[:1])[0, 2])
        return mo.invert_increasing(z, level, t_lift, t_lift + lift_s)

    t_liftoff = t_object_z(LIFT_OFF_M)

    # Hand posture keyframes: aperture, curl and the 22 glove angles.
    bias = np.asarray(style.posture_bias_deg)
    posture = {k: np.asarray(v, dtype=float) for k, v in mo.GLOVE_POSTURES_DEG.items()}
    grasp_deg = posture[grasp] + bias + rng.normal(0.0, ranges.posture_std_deg, 22)
    squeeze_deg = grasp_deg + 3.0 * (grip / 10.0)
    opened_deg = 0.6 * grasp_deg + 0.4 * posture["open"]
    rows = [
        (onset, aperture_rest, curl_rest, posture["rest"] + bias),
        (onset + u(*ranges.peak_aperture_at) * reach_s, aperture_peak, curl_open,
         posture["open"] + 0.5 * bias),
        (t_contact, aperture_contact, curl_grasp, grasp_deg),
        (t_lift, aperture_contact - 0.0005, curl_grasp, squeeze_deg),
        (t_touch, aperture_contact - 0.0005, curl_grasp, squeeze_deg),
        (t_release, aperture_contact, curl_grasp, grasp_deg),
        (t_withdraw + 0.3 * withdraw_s, aperture_contact + 0.02, 0.5 * curl_grasp, opened_deg),
        (t_withdraw + withdraw_s, aperture_rest, curl_rest, posture["rest"] + bias),
    ]
    phases = (
        Phase("reach", 0.0, t_contact),
        Phase("load", t_contact, t_liftoff),
        Phase("lift", t_liftoff, t_lift_end),
        *holds,
        Phase("transport", holds[0].end if holds else t_lift_end, t_touch),
        Phase("release", t_touch, t_release),
        Phase("withdraw", t_release, end),
    )
    return TrialPlan(
        task=task, grasp=grasp, shape=shape, object_start=obj0,
        object_yaw=u(-np.pi, np.pi), moves=moves, bump=bump, rest=rest, rest_end=rest_end,
        palm_contact=palm_contact, q_rest=q_rest, q_grasp=matrix_to_quaternion(grasp_frame),
        q_rest_end=q_rest_end, opposition=opposition, onset=onset, reach_s=reach_s,
        peak_fraction=float(np.clip(style.peak_velocity_fraction
                                    + rng.normal(0.0, ranges.peak_velocity_std)
                                    - (0.02 if place else 0.0), *ranges.peak_velocity_bounds)),
        reach_height=style.path_height_m * jit() * (1.0 if grasp == "top"
                                                    else style.side_height_ratio),
        rotation_onset=style.rotation_onset, withdraw_start=t_withdraw, withdraw_s=withdraw_s,
        withdraw_height=0.5 * style.path_height_m * jit(),
        key_times=np.array([row[0] for row in rows]),
        key_values=np.array([[row[1], row[2], *row[3]] for row in rows]),
        force_times=np.array([t_contact, t_contact + 1.1 * grip_rise_s, t_drop, t_drop + fall_s]),
        force_values=np.array([[0.0], [grip], [grip], [0.0]]),
        phases=phases, end=end,
    )


def object_path(plan: TrialPlan, t: np.ndarray) -> np.ndarray:
    """Object-marker positions at times ``t`` (n,), shape (n, 3), metres."""
    path = plan.object_start + mo.segment_sum(t, *plan.moves)
    start, duration, height = plan.bump
    path[:, 2] += height * mo.arc_bump((t - start) / duration, 0.4)
    return path
