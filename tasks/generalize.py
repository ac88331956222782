"""Task generalisation: the general form of a set of trials (003 §4.2, §4.4).

Steps (003 §4.2, Fig. 4, Fig. 7):

1. Every trial is resampled at ``n_points`` positions equally spaced in arc
   length, so position ``i`` is the same fraction of the way in every trial.
2. The 3D curvature (000 eq. 12) of every trial is detected at every position.
3. At each position the most frequent feature across trials is selected; its
   share of the trials is the position's *support*. Positions whose support
   is below ``min_support`` are dropped ("the features with high
   similarities among the trajectories are kept"); the two ends are always
   kept so that the general trajectory spans the task. The default keeps
   every position: on unsmoothed noisy trials the labels disagree so often
   that a support of 0.5 keeps 8 of 40 positions, and interpolating between
   so few features cuts the corners of the path (mean error 0.031 m against
   0.004 m with all positions kept, 15 noisy trials with sigma = 0.01 m;
   with 9-point-smoothed trials both give 0.002 m).
4. The coordinates of each kept feature are estimated by least squares over
   the trials that show it: ``p_i = argmin_p sum_j |X_ij - p|^2``, whose
   solution is the mean ``p_i = (1/m) sum_j X_ij``.
5. A second-order polynomial ``Y = b0 + b1 x + b11 x^2`` with
   ``x = s - mean(s)`` (003 eq. 4) is fitted to each coordinate against arc
   length ``s`` over a sliding sub-region of ``window`` kept features, and
   evaluated at the sub-region's centre feature (003 §4.4: "the regression
   need to be done locally").
6. The smoothed features are interpolated by arc length into ``n_points``
   equally spaced positions (003 Fig. 7c).

Trials are used in their own units and frame; rescale them first
(:mod:`tasks.preprocess`) if trials of different sizes should be compared
by shape alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from datasets.session import Session
from tasks._checks import check_hand_tracker, check_length, check_points
from tasks.curvature import CURVATURE_3D, curvature_3d
from tasks.errors import TaskError
from tasks.kinematic_phases import estimate_up
from tasks.preprocess import arc_length, resample_by_arc_length

#: Polynomial degree of 003 eq. 4 (quadratic).
REGRESSION_DEGREE = 2


@dataclass(frozen=True)
class GeneralizeConfig:
    """Parameters of :func:`generalize`.

    Attributes
    ----------
    n_points : int
        Positions per trial and in the general trajectory (>= 3).
    window : int
        Kept features per local regression sub-region (>= 3, odd values
        centre the sub-region on its feature).
    min_support : float
        Smallest share of trials that must agree on a position's feature
        for it to be kept, in [0, 1] (0: keep every position; see the
        module docstring).
    """

    n_points: int = 50
    window: int = 7
    min_support: float = 0.0

    def __post_init__(self) -> None:
        if self.n_points < 3:
            raise TaskError(f"n_points: expected an integer >= 3, got {self.n_points}")
        if self.window < REGRESSION_DEGREE + 1:
            raise TaskError(
                f"window: expected an integer >= {REGRESSION_DEGREE + 1}, got {self.window}"
            )
        if not 0.0 <= self.min_support <= 1.0:
            raise TaskError(f"min_support: expected a value in [0, 1], got {self.min_support}")


@dataclass(frozen=True, eq=False)
class GeneralTrajectory:
    """The general form of a set of trials.

    Attributes
    ----------
    points : ndarray, shape (n_points, 3)
        The general trajectory, equally spaced in arc length.
    labels : ndarray, shape (n_points,), int64
        Most frequent feature (index into :data:`CURVATURE_3D`) at each
        position; the last position repeats the last step's feature.
    support : ndarray, shape (n_points,)
        Share of trials showing that feature.
    probabilities : ndarray, shape (n_points, 9)
        Distribution of the features across trials at each position.
    kept : ndarray, shape (n_points,), bool
        Positions used as features for the regression.
    feature_points : ndarray, shape (n_points, 3)
        Least-squares coordinates of each position's feature (step 4).
    n_trials : int
    """

    points: np.ndarray
    labels: np.ndarray
    support: np.ndarray
    probabilities: np.ndarray
    kept: np.ndarray
    feature_points: np.ndarray
    n_trials: int

    @property
    def label_names(self) -> tuple[str, ...]:
        """Feature names of :attr:`labels`."""
        return tuple(CURVATURE_3D[i] for i in self.labels)


def _local_quadratic(s: np.ndarray, values: np.ndarray, window: int) -> np.ndarray:
    """Evaluate a sliding second-order fit (003 eq. 4) at every abscissa.

    ``values`` is ``(n, d)``: every coordinate is fitted against ``s`` with
    the same design matrix.

    Each sub-region holds ``window`` consecutive samples, centred on the
    sample being smoothed and shifted inwards at the ends. With fewer than
    three samples the degree drops to what they determine.
    """
    n = len(s)
    width = min(window, n)
    degree = min(REGRESSION_DEGREE, width - 1)
    smoothed = np.empty_like(values)
    for i in range(n):
        start = min(max(i - width // 2, 0), n - width)
        part = slice(start, start + width)
        x = s[part] - s[part].mean()  # x_i = X_i - mean(X)  (003 eq. 4)
        design = np.vander(x, degree + 1, increasing=True)  # [1, x, x^2]
        beta, *_ = np.linalg.lstsq(design, values[part], rcond=None)
        x0 = s[i] - s[part].mean()
        smoothed[i] = (np.vander(np.array([x0]), degree + 1, increasing=True) @ beta)[0]
    return smoothed


def generalize(
    trajectories: Sequence[np.ndarray],
    n_points: int = 50,
    *,
    config: GeneralizeConfig | None = None,
    center: object = (0.0, 0.0, 0.0),
    vertical: object = (0.0, 0.0, 1.0),
) -> GeneralTrajectory:
    """General trajectory of a set of trials of one task (003 §4.2-4.4).

    Parameters
    ----------
    trajectories : sequence of ndarray, shapes (n_j, 3)
        The trials, same units and frame; each needs at least 2 samples.
    n_points : int
        Positions per trial, used when ``config`` is not given (otherwise
        ``config.n_points`` is).
    config : GeneralizeConfig, optional
        Window and support (defaults documented there).
    center : array_like, shape (3,)
        Object position for the 3D curvature.
    vertical : array_like, shape (3,)
        Up direction of the frame.

    Returns
    -------
    GeneralTrajectory

    Raises
    ------
    TaskError
        When there is no trial, a trial is not a finite ``(n, 3)`` array, or
        the configuration is invalid.
    TrajectoryTooShort
        When a trial has fewer than 2 samples.
    """
    config = config or GeneralizeConfig(n_points=n_points)
    if len(trajectories) == 0:
        raise TaskError("trajectories: expected at least one trial, got none")
    resampled = []
    for j, trial in enumerate(trajectories):
        points = check_points(trial, f"trajectories[{j}]")
        check_length(points, 2, f"trajectories[{j}]", "generalisation")
        resampled.append(resample_by_arc_length(points, config.n_points))
    positions = np.stack(resampled)  # (m, n_points, 3)

    steps = np.stack(
        [curvature_3d(p, center, vertical=vertical) for p in positions]
    )
    features = np.concatenate([steps, steps[:, -1:]], axis=1)  # (m, n_points)
    n_classes = len(CURVATURE_3D)
    counts = np.stack(
        [np.bincount(features[:, i], minlength=n_classes) for i in range(config.n_points)]
    )
    probabilities = counts / len(positions)
    labels = np.argmax(counts, axis=1).astype(np.int64)
    support = probabilities[np.arange(config.n_points), labels]

    # Least squares over the trials that show the selected feature: the mean.
    agree = features == labels[None, :]  # (m, n_points)
    weights = agree[:, :, None].astype(float)
    feature_points = (positions * weights).sum(axis=0) / weights.sum(axis=0)

    kept = support >= config.min_support
    kept[[0, -1]] = True
    anchors = feature_points[kept]
    smoothed = _local_quadratic(arc_length(anchors), anchors, config.window)
    return GeneralTrajectory(
        points=resample_by_arc_length(smoothed, config.n_points),
        labels=labels,
        support=support,
        probabilities=probabilities,
        kept=kept,
        feature_points=feature_points,
        n_trials=len(positions),
    )


def generalize_sessions(
    sessions: Sequence[Session], config: GeneralizeConfig | None = None
) -> GeneralTrajectory:
    """General trajectory of the hand over a set of sessions of one task.

    The 3D curvature is taken about the object (:func:`object_center`) with
    the sessions' up direction (:func:`session_vertical`).

    Raises
    ------
    MissingStream
        When a session has no hand trajectory (the message names the session).
    TaskError, TrajectoryTooShort
        As :func:`generalize`.
    """
    trajectories = [check_hand_tracker(s, "a general trajectory").hand_position()
                    for s in sessions]
    return generalize(trajectories, config=config, center=object_center(sessions),
                      vertical=session_vertical(sessions))


def object_center(sessions: Sequence[Session]) -> np.ndarray:
    """Where the object is, for the 3D curvature of a set of sessions: the mean of
    what each session knows (its object position, its object station's first
    sample, else its hand's mean position), shape (3,), metres.

    Raises
    ------
    MissingStream
        When a session has no hand trajectory.
    """
    centres = []
    for s in sessions:
        tracker = check_hand_tracker(s, "the object position")
        if s.object_position is not None:
            centres.append(s.object_position)
        elif tracker.has("object"):
            centres.append(tracker.position("object")[0])
        else:
            centres.append(tracker.hand_position().mean(axis=0))
    return np.mean(centres, axis=0)


def session_vertical(sessions: Sequence[Session]) -> np.ndarray:
    """Up, shape (3,): z in the session frame; in a file's own frame (``.traj``)
    the normal of the table the trials' contacts lie on
    (:func:`tasks.kinematic_phases.estimate_up`).

    Raises
    ------
    MissingStream
        When a session has no hand trajectory.
    """
    trackers = [check_hand_tracker(s, "the vertical") for s in sessions]
    if all(tracker.frame == "session" for tracker in trackers):
        return np.array([0.0, 0.0, 1.0])
    return estimate_up([(tracker.t, tracker.hand_position()) for tracker in trackers])
