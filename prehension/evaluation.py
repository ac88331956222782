"""Cross-validation of the recogniser beside a peer baseline on the same folds.

Everything is measured as a user would get it. The early-recognition curve
cuts each test session (:meth:`datasets.session.Session.until`) after a
fraction of its samples, or at an absolute time, and classifies what remains
with nothing about the rest given. The peer is a 1-NN (Euclidean) trained on
prefixes of every length of the training trajectories, with absolute time kept
and the fraction never given (prefixes padded by holding their last sample).

:func:`fold_keys` assigns the folds and :func:`evaluate_fold` does all the
work of one fold (one model trained, every test session classified whole and
cut); :func:`evaluate` runs the folds on its workers (:mod:`prehension.parallel`:
this process, a local pool or a Dask cluster, one task per fold with the same
folds and seeds) and pools them in fold order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from datasets.errors import DatasetError
from datasets.session import Session
from fusion.baseline import NearestNeighbour, on_time_grid
from fusion.errors import FusionError
from fusion.recogniser import RecogniserConfig
from prehension.parallel import Workers, map_inputs
from prehension.pipeline import (
    Progress,
    _labelled,
    _no_progress,
    check_target,
    step_config,
    train,
)
from tasks.errors import TaskError
from tasks.steps import StepConfig, hand_seen, hand_trajectory

__all__ = [
    "BASELINE_DT_S", "BASELINE_PREFIXES", "EARLY_FRACTIONS", "EARLY_SECONDS", "CV_SEED",
    "EarlyPoint", "Evaluation", "FoldResult", "cut", "evaluate", "evaluate_fold", "fold_keys",
]

#: Fractions of each test trial's samples of the early-recognition curve (the cut
#: files of ``/work/shared/tools/cut_traj.py``: the first round(n * f) samples).
EARLY_FRACTIONS = (0.2, 0.4, 0.6, 0.8, 1.0)

#: Absolute times (s from the first sample) of the second early curve.
EARLY_SECONDS = (0.5, 1.0, 1.5, 2.0)

#: Prefixes (fractions) of every training trajectory the 1-NN peer learns from.
BASELINE_PREFIXES = tuple(np.round(np.arange(1, 11) / 10, 1))

#: Time step of the peer's trajectories, s (20 Hz: the 100 Hz FasTrak wrist
#: track has no more than that below its ~20 Hz jitter; it keeps the
#: references small).
BASELINE_DT_S = 0.05

#: Seed of the shuffle behind ``--folds N``: fixed so that a rerun gives the same folds.
CV_SEED = 0


@dataclass(frozen=True)
class EarlyPoint:
    """Scores of the sessions cut at one point (a fraction of samples, or seconds)."""

    at: float
    accuracy: float
    brier: float
    wrong_confidence: float | None
    n: int

    def to_dict(self, key: str) -> dict[str, Any]:
        return {key: self.at, "accuracy": round(self.accuracy, 4), "brier": round(self.brier, 4),
                "wrong_confidence": (None if self.wrong_confidence is None
                                     else round(self.wrong_confidence, 4)),
                "n": self.n}


@dataclass(frozen=True)
class Evaluation:
    """Cross-validated accuracy of the recogniser and of the peer baseline."""

    target: str
    folds: str
    n: int
    accuracy: float
    brier: float
    confusion: dict[str, dict[str, int]]
    early: tuple[EarlyPoint, ...]
    early_seconds: tuple[EarlyPoint, ...]
    decided_rate: float
    baseline_name: str
    baseline_accuracy: float
    baseline_early: tuple[EarlyPoint, ...]
    baseline_early_seconds: tuple[EarlyPoint, ...]
    per_fold: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "target": self.target,
            "folds": self.folds,
            "n": self.n,
            "accuracy": round(self.accuracy, 4),
            "brier": round(self.brier, 4),
            "decided_rate": round(self.decided_rate, 4),
            "confusion": self.confusion,
            "early": [p.to_dict("fraction") for p in self.early],
            "early_seconds": [p.to_dict("t") for p in self.early_seconds],
            "per_fold": {k: round(v, 4) for k, v in self.per_fold.items()},
            "baseline": {
                "name": self.baseline_name,
                "accuracy": round(self.baseline_accuracy, 4),
                "early": [p.to_dict("fraction") for p in self.baseline_early],
                "early_seconds": [p.to_dict("t") for p in self.baseline_early_seconds],
            },
        }


@dataclass(frozen=True)
class FoldResult:
    """What one fold measured, per test session (in the order given).

    ``posteriors[key]`` holds, for each test session, the final posterior over
    ``classes`` when cut at ``key`` (``("fraction", f)`` or ``("t", s)``);
    ``baseline[key]`` the peer's label.
    """

    classes: tuple[str, ...]
    labels: tuple[str, ...]
    decided: tuple[bool, ...]
    posteriors: dict[tuple[str, float], np.ndarray]
    baseline: dict[tuple[str, float], tuple[str, ...]]


def fold_keys(sessions: Sequence[Session], folds: str) -> list[str]:
    """The fold of each session: its subject (``"subject"``) or one of N shuffled folds."""
    if folds == "subject":
        missing = [s.name for s in sessions if "subject" not in s.labels]
        if missing:
            raise DatasetError(
                f"{missing[0]}: label 'subject' is missing (needed by --folds subject)")
        subjects = sorted({s.labels["subject"] for s in sessions})
        if len(subjects) < 2:
            # leaving the one subject out leaves nothing to train on
            raise FusionError(
                f"--folds subject: expected sessions of at least 2 subjects, found 1 "
                f"({subjects[0] if subjects else 'none'}); give --folds N to split its "
                "sessions instead")
        return [s.labels["subject"] for s in sessions]
    try:
        k = int(folds)
    except ValueError as exc:
        raise FusionError(
            f"--folds: expected 'subject' or a number of folds, got {folds!r}") from exc
    if k < 2:
        raise FusionError(f"--folds: expected at least 2 folds, got {k}")
    # More folds than sessions is leave-one-session-out; the result says so.
    k = min(k, len(sessions))
    order = np.random.default_rng(CV_SEED).permutation(len(sessions))
    keys = [""] * len(sessions)
    for rank, i in enumerate(order):
        keys[i] = f"fold{rank % k + 1}"
    return keys


def cut(session: Session, key: tuple[str, float]) -> Session:
    """The session as seen at ``key``: the first ``max(2, round(n * f))`` hand samples
    (``("fraction", f)``, as ``cut_traj.py`` cuts the files) or up to ``s`` seconds
    after the first sample (``("t", s)``)."""
    t = hand_trajectory(session)[0]
    kind, value = key
    if kind == "fraction":
        if value >= 1.0:
            return session
        return session.until(float(t[max(2, int(round(len(t) * value))) - 1]))
    return session.until(float(t[0]) + value)


def _peer_series(session: Session, fraction: float, n_points: int) -> np.ndarray:
    t, points = hand_trajectory(session)
    k = max(2, int(round(len(t) * fraction)))
    return on_time_grid(t[:k], points[:k], BASELINE_DT_S, n_points)


def evaluate_fold(
    train_sessions: Sequence[Session],
    test_sessions: Sequence[Session],
    target: str,
    *,
    method: str = "default",
    steps: StepConfig | None = None,
    recogniser: RecogniserConfig | None = None,
    fractions: Sequence[float] = EARLY_FRACTIONS,
    seconds: Sequence[float] = EARLY_SECONDS,
) -> FoldResult:
    """Train once on ``train_sessions``; classify every test session whole and cut."""
    model = train(train_sessions, target, method=method, steps=steps, recogniser=recogniser)
    keys = [("fraction", float(f)) for f in fractions] + [("t", float(s)) for s in seconds]
    if ("fraction", 1.0) not in keys:
        keys.append(("fraction", 1.0))
    uniform = np.full(len(model.classes), 1.0 / len(model.classes))
    posteriors: dict[tuple[str, float], list[np.ndarray]] = {k: [] for k in keys}
    decided: list[bool] = []
    for s in test_sessions:
        for key in keys:
            try:
                result = model.recogniser.classify(model.features(cut(s, key)))
                # no step (no hand seen in a camera track): the undecided prior
                posterior = result.history[-1] if len(result.history) else uniform
                if key == ("fraction", 1.0):
                    decided.append(result.decided)
            except (TaskError, FusionError):
                # too little seen to hold evidence: the undecided prior
                posterior = uniform
                if key == ("fraction", 1.0):
                    decided.append(False)
            posteriors[key].append(posterior)
    # the peer learns from, and judges, the sessions with a hand trajectory; one
    # with no hand seen gets the first class, as the undecided prior does
    learned = [x for x in train_sessions if hand_seen(x)]
    flags = [hand_seen(x) for x in test_sessions]
    seen = [x for x, flag in zip(test_sessions, flags, strict=True) if flag]
    longest = max(float(np.ptp(hand_trajectory(x)[0])) for x in learned)
    n_points = int(np.ceil(longest / BASELINE_DT_S)) + 1
    peer = NearestNeighbour(n_points=n_points).fit(
        [_peer_series(x, f, n_points) for x in learned for f in BASELINE_PREFIXES],
        [x.labels[target] for x in learned for _ in BASELINE_PREFIXES])
    baseline: dict[tuple[str, float], tuple[str, ...]] = {}
    for kind, value in keys:
        if kind == "fraction":
            series = [_peer_series(x, value, n_points) for x in seen]
        else:
            series = []
            for x in seen:
                t, points = hand_trajectory(x)
                k = max(2, int(np.searchsorted(t, t[0] + value + 1e-12, side="right")))
                series.append(on_time_grid(t[:k], points[:k], BASELINE_DT_S, n_points))
        judged = iter(peer.predict(series) if series else [])
        baseline[kind, value] = tuple(next(judged) if flag else model.classes[0]
                                      for flag in flags)
    return FoldResult(model.classes, tuple(x.labels[target] for x in test_sessions),
                      tuple(decided), {k: np.stack(v) for k, v in posteriors.items()}, baseline)


@dataclass(frozen=True)
class _FoldJob:
    """What every fold of one :func:`evaluate` shares (sent once to each worker)."""

    sessions: tuple[Session, ...]
    keys: tuple[str, ...]
    target: str
    method: str
    steps: StepConfig
    recogniser: RecogniserConfig | None
    fractions: tuple[float, ...]
    seconds: tuple[float, ...]


def _run_fold(key: str, job: _FoldJob) -> FoldResult:
    """Fold ``key`` of :func:`evaluate`: train on the others, score its sessions (a task)."""
    test = [s for s, k in zip(job.sessions, job.keys, strict=True) if k == key]
    train_set = [s for s, k in zip(job.sessions, job.keys, strict=True) if k != key]
    return evaluate_fold(train_set, test, job.target, method=job.method, steps=job.steps,
                         recogniser=job.recogniser, fractions=job.fractions,
                         seconds=job.seconds)


def _score(
    results: Sequence[FoldResult], key: tuple[str, float]
) -> tuple[EarlyPoint, EarlyPoint]:
    hits = base_hits = n = 0
    brier = 0.0
    wrong: list[float] = []
    for r in results:
        post = r.posteriors[key]
        for p, y, b in zip(post, r.labels, r.baseline[key], strict=True):
            truth = np.array([c == y for c in r.classes], dtype=float)
            best = int(np.argmax(p))
            right = r.classes[best] == y
            hits += right
            if not right:
                wrong.append(float(p[best]))
            brier += float(np.sum((p - truth) ** 2))
            base_hits += b == y
            n += 1
    ours = EarlyPoint(key[1], hits / n, brier / n, float(np.mean(wrong)) if wrong else None, n)
    peer = EarlyPoint(key[1], base_hits / n, float("nan"), None, n)
    return ours, peer


def evaluate(
    sessions: Sequence[Session],
    target: str = "task",
    *,
    folds: str = "subject",
    method: str = "default",
    steps: StepConfig | None = None,
    fractions: Sequence[float] = EARLY_FRACTIONS,
    seconds: Sequence[float] = EARLY_SECONDS,
    recogniser: RecogniserConfig | None = None,
    progress: Progress = None,
    workers: Workers | None = None,
) -> Evaluation:
    """Cross-validate the recogniser and the prefix-trained 1-NN peer on the same folds.

    The folds run on ``workers`` (this process by default), one task each; the
    result is the same wherever they run.

    Raises
    ------
    DatasetError
        A session lacks the target (or, for ``folds="subject"``, the subject) label.
    FusionError
        Unknown target, method or folds.
    """
    check_target(target)
    sessions = _labelled(sessions, target)
    keys = fold_keys(sessions, folds)
    config = steps or step_config(method)
    show = progress or _no_progress
    results: list[FoldResult] = []
    per_fold: dict[str, float] = {}
    order = sorted(set(keys))
    job = _FoldJob(tuple(sessions), tuple(keys), target, method, config, recogniser,
                   tuple(fractions), tuple(seconds))
    folds_done = map_inputs(_run_fold, order, workers or Workers(), shared=job)
    for key, r in zip(order, show(folds_done, "folds", len(order)), strict=True):
        results.append(r)
        final = r.posteriors["fraction", 1.0]
        per_fold[key] = float(np.mean([r.classes[int(np.argmax(p))] == y
                                       for p, y in zip(final, r.labels, strict=True)]))
    labels = [y for r in results for y in r.labels]
    predicted = [r.classes[int(np.argmax(p))]
                 for r in results for p in r.posteriors["fraction", 1.0]]
    classes = sorted(set(labels) | set(predicted))
    confusion = {t: {p: 0 for p in classes} for t in sorted(set(labels))}
    for y, p in zip(labels, predicted, strict=True):
        confusion[y][p] += 1
    whole, peer_whole = _score(results, ("fraction", 1.0))
    early = [_score(results, ("fraction", float(f))) for f in fractions]
    early_s = [_score(results, ("t", float(s))) for s in seconds]
    return Evaluation(
        target=target, folds=folds if folds == "subject" else str(len(set(keys))),
        n=len(labels), accuracy=whole.accuracy, brier=whole.brier,
        confusion=confusion,
        early=tuple(o for o, _ in early), early_seconds=tuple(o for o, _ in early_s),
        decided_rate=float(np.mean([d for r in results for d in r.decided])),
        baseline_name=f"1-NN euclidean on prefixes of every length (fraction unknown, "
                      f"{1 / BASELINE_DT_S:.0f} Hz)",
        baseline_accuracy=peer_whole.accuracy,
        baseline_early=tuple(p for _, p in early),
        baseline_early_seconds=tuple(p for _, p in early_s),
        per_fold=per_fold,
    )
