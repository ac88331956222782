"""The plan of one simulated trial: every random choice and event time (:mod:`datasets.synthetic`).

:func:`plan_trial` draws a trial's geometry (where the object and the resting
hand are, how the grasp turns the palm), its hand postures and its event
timeline from the subject's style; the simulator then samples every device
stream from the plan. The draws happen in a fixed order, so that a seed
gives the same trial.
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
               *, trial_jitter: float, object_jitter_m: float,
               hold_s: tuple[float, float], onset_s: tuple[float, float]) -> TrialPlan:
    """Draw one trial: geometry, postures and the event timeline.

    Parameters
    ----------
    task : ``"pick-and-place"`` or ``"pick-and-lift"`` (checked by the caller)
    grasp : ``"top"`` or ``"side"`` (checked by the caller)
    style : the subject's :class:`SubjectStyle`
    rng : numpy.random.Generator, the only source of randomness
    trial_jitter, object_jitter_m, hold_s, onset_s : the fields of
        ``SimulationConfig`` of these names

    Returns
    -------
    TrialPlan
    """
    u = rng.uniform

    def jit() -> float:
        return float(np.clip(rng.normal(1.0, trial_jitter), 0.8, 1.2))

    place = task == "pick-and-place"
    holds: tuple[Phase, ...]
    shape = OBJECTS[int(rng.integers(len(OBJECTS)))]
    radius = shape.width_m / 2.0
    obj0 = np.array([*rng.normal(0.0, object_jitter_m, 2), 0.0])
    bearing = style.rest_bearing_rad + rng.normal(0.0, 0.05)
    fwd = np.array([np.cos(bearing), np.sin(bearing), 0.0])
    left = np.cross(_UP, fwd)
    lengths, palm = style.finger_lengths_m, style.palm_size_m

    # Hand: rest palm-down on the table; the grasp turns it (000 §IV.C).
    curl_rest, curl_open = u(0.3, 0.45), u(0.05, 0.15)
    curl_grasp = u(0.5, 0.75) if grasp == "top" else u(0.9, 1.15)
    rest = obj0 - fwd * style.rest_distance_m * jit()
    rest[2] = 0.012 + lengths[2] * np.sin(curl_rest)
    rest_end = rest + np.array([*rng.normal(0.0, 0.015, 2), 0.0])  # where it comes back to
    yaw = mo.rotation_about(_UP, rng.normal(0.0, 0.1))
    q_rest = matrix_to_quaternion(mo.palm_frame(yaw @ fwd, _UP))
    q_rest_end = matrix_to_quaternion(mo.palm_frame(yaw @ fwd, _UP))
    if grasp == "top":
        tilt = style.top_tilt_rad + rng.normal(0.0, 0.06)
        tilt = float(np.clip(tilt, 0.0, 0.6))
        grasp_frame = mo.palm_frame(fwd, _UP * np.cos(tilt) + fwd * np.sin(tilt))
        tip = obj0 + fwd * 0.85 * radius + _UP * (shape.height_m + 0.006)
    else:
        roll = style.side_roll_rad + rng.normal(0.0, 0.06)
        roll = float(np.clip(roll, 0.95, 1.6))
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
    onset = u(*onset_s)
    reach_s = style.reach_duration_s * jit() * (1.05 if place else 1.0)
    t_contact = onset + reach_s
    grip_rise_s = float(np.clip(u(0.1, 0.3) * style.tempo, 0.1, 0.3))  # the grip force rises
    load_s = grip_rise_s + style.lift_delay_s * jit()
    t_lift = t_contact + load_s
    if place:
        lift_s = 0.35 * style.tempo * jit()
        clearance = style.place_clearance_m * jit()
        distance = style.transport_distance_m * jit()
        distance = float(np.clip(distance, 0.18, 0.47))
        heading = style.transport_bearing_rad + rng.normal(0.0, 0.15)
        carry = distance * (np.cos(heading) * fwd + np.sin(heading) * left)
        carry_s = (0.5 + 1.0 * distance) * style.tempo * jit()
        t_carry = t_lift + 0.8 * lift_s  # horizontal motion starts: end of the lift phase
        t_lower = t_carry + 0.45 * carry_s
        t_touch = t_carry + carry_s
        starts = np.array([t_lift, t_carry, t_lower])
        durations = np.array([lift_s, carry_s, t_touch - t_lower])
        deltas = np.array([_UP * clearance, carry, -_UP * clearance])
        bump = (t_carry, carry_s, u(0.0, 0.02))
        t_lift_end, holds = t_carry, ()
    else:
        height = style.lift_height_m * jit()
        lift_s = (0.4 + 1.5 * height) * style.tempo * jit()
        drift = -fwd * u(0.0, 0.03) + left * rng.normal(0.0, 0.01)  # while the object rises
        t_lift_end = t_lift + lift_s
        t_hold_end = t_lift_end + u(*hold_s)
        lower_s = (0.4 + 1.5 * height) * style.tempo * jit()
        back = np.array([*rng.normal(0.0, 0.008, 2), 0.0]) - drift  # set down about its start
        t_touch = t_hold_end + lower_s
        starts = np.array([t_lift, t_hold_end])
        durations = np.array([lift_s, lower_s])
        deltas = np.array([_UP * height + drift, back - _UP * height])
        bump = (t_lift, 1.0, 0.0)
        holds = (Phase("hold", t_lift_end, t_hold_end),)
    moves = (starts, durations, deltas)
    grip = float(np.clip(style.grip_force_n * jit() * (1.0 if place else 1.35)
                         + 4.0 * shape.mass_kg, 3.0, 10.0))
    t_drop = t_touch + u(0.02, 0.1)  # the grip force starts to fall
    fall_s = u(0.15, 0.35)
    # Release ends when the falling force is within RELEASE_FORCE_N of the baseline.
    t_release = t_drop + fall_s * mo.invert_increasing(
        lambda x: float(mo.minimum_jerk(x)), 1.0 - RELEASE_FORCE_N / grip, 0.0, 1.0)
    t_withdraw = t_release + u(0.02, 0.15)
    withdraw_s = style.reach_duration_s * style.tempo * jit()
    # The hand rests until the recording ends: recordings do not end on cue, so
    # a given fraction of one falls in different phases.
    end = t_withdraw + withdraw_s + u(0.2, 1.0)

    def t_object_z(level: float) -> float:
        def z(x: float) -> float:
            return float(mo.segment_sum(np.array([x]), starts[:1], durations[:1], deltas[:1])[0, 2])
        return mo.invert_increasing(z, level, t_lift, t_lift + lift_s)

    t_liftoff = t_object_z(LIFT_OFF_M)

    # Hand posture keyframes: aperture, curl and the 22 glove angles.
    bias = np.asarray(style.posture_bias_deg)
    posture = {k: np.asarray(v, dtype=float) for k, v in mo.GLOVE_POSTURES_DEG.items()}
    grasp_deg = posture[grasp] + bias + rng.normal(0.0, 3.0, 22)
    squeeze_deg = grasp_deg + 3.0 * (grip / 10.0)
    opened_deg = 0.6 * grasp_deg + 0.4 * posture["open"]
    rows = [
        (onset, aperture_rest, curl_rest, posture["rest"] + bias),
        (onset + u(0.6, 0.75) * reach_s, aperture_peak, curl_open,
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
                                    + rng.normal(0.0, 0.015)
                                    - (0.02 if place else 0.0), 0.3, 0.5)),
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
