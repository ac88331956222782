"""Task and grasp recognition from webcam video: the whole camera path, unseen subjects.

Renders ``subjects x trials`` trials of every task x grasp pair with
:func:`datasets.synthetic_video.simulate_video_dataset` (640 x 480, 30 fps,
plain variant; ``--hard`` adds the four variants that stress the skin
tracker), every video with a look of its own by default (``--look drawn``: its
own cup or box, skin tone, hand size, clothes, room and light), runs the
camera path on each (:func:`prehension.pipeline.track_session`: skin from the
face, CAMShift + Holt, SIFT object from that video's ``.object.png``), and
cross-validates leave one subject out (:func:`prehension.evaluation.evaluate`,
``folds="subject"``) for ``task`` (pick-and-place / pick-and-lift) and
``grasp`` (top / side). Camera sessions use the ``period`` layout (7-frame
periods, 2D curvature, 002) and the grasp event (hand near the object).

Printed as markdown: accuracy per target with the Brier score and the
decided rate, per-fold (per held-out subject) accuracy, the early-recognition
curve beside the 1-NN Euclidean baseline of the same folds, and the wall
times of rendering, tracking and evaluation. The same videos are also
tracked without the object template (no grasp event): what ``classify``
without ``--object`` gives; and the tracks with the object are evaluated once
more without the kernel model of the step descriptors
(``RecogniserConfig(kernel=False)``: 2D curvature tables and grasp event only).

Issue 4 item 3 acceptance: accuracy >= 0.9 for each target on the plain variant.

Run: ``.venv/bin/python -m benchmarks.bench_video_recognition [--subjects N]
[--trials T] [--seed S] [--hard] [--variant V] [--look fixed|drawn]`` (defaults
5 x 2, seed 0, plain only, drawn looks).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from datasets.session import Session
from datasets.synthetic_video import (
    DISTRACTORS,
    OBJECT_TEMPLATE,
    VARIANTS,
    VideoConfig,
    VideoTruth,
    simulate_video_dataset,
    template_path,
    truth_path,
)
from fusion.recogniser import RecogniserConfig
from prehension import pipeline
from prehension.evaluation import Evaluation, evaluate

#: Labels the benchmark learns.
TARGETS = ("task", "grasp")
#: Accuracy issue 4 item 3 asks of each target on unseen subjects.
REQUIRED_ACCURACY = 0.9
#: The row without the kernel sequence model on the step descriptors: the 2D
#: curvature tables and the grasp event only, the recogniser of 002.
NO_KERNEL = "--object, no kernel"


@dataclass(frozen=True)
class BenchConfig:
    """What is rendered.

    Attributes
    ----------
    subjects : int
        Simulated subjects (5); each is one leave-one-subject-out fold.
    trials : int
        Trials of every task x grasp pair per subject (2).
    seed : int
        Seed of the simulated subjects and trials (0, as ``prehension simulate``).
    hard : bool
        Also render and evaluate the four single-distractor variants (False).
    extra : tuple of str
        Further variants to render and evaluate (``--variant webcam``).
    look : str
        ``"drawn"``: every video its own object, subject and room; ``"fixed"``.
    """

    subjects: int = 5
    trials: int = 2
    seed: int = 0
    hard: bool = False
    extra: tuple[str, ...] = ()
    look: str = "drawn"

    @property
    def variants(self) -> tuple[str, ...]:
        return ("plain", *(DISTRACTORS if self.hard else ()), *self.extra)


@dataclass(frozen=True)
class Tracked:
    """The sessions of one variant, with and without the object, and the costs (s)."""

    variant: str
    sessions: list[Session]
    sessions_no_object: list[Session]
    frames: int
    render_s: float
    track_s: float
    track_no_object_s: float
    untracked: int = 0


def _labels(video: Path) -> dict[str, str]:
    truth = VideoTruth.load(truth_path(video))
    return {"task": truth.task, "grasp": truth.grasp, "subject": truth.subject}


def render_and_track(config: BenchConfig, variant: str, folder: Path) -> Tracked:
    """Render one variant's videos into ``folder`` and track each, with and without the object."""
    started = time.perf_counter()
    videos = simulate_video_dataset(folder, config.subjects, config.trials, config.seed,
                                    variants=(variant,), config=VideoConfig(look=config.look))
    rendered = time.perf_counter()

    def template(video: Path) -> Path:  # the video's own object, or the dataset's
        own = template_path(video)
        return own if own.is_file() else folder / OBJECT_TEMPLATE

    sessions = [pipeline.track_session(v, object_image=template(v), labels=_labels(v))
                for v in videos]
    tracked = time.perf_counter()
    bare = [pipeline.track_session(v, labels=_labels(v)) for v in videos]
    done = time.perf_counter()
    frames = sum(s.camera.samples for s in sessions if s.camera is not None)
    # a video whose hand was never found cannot be classified: left out of
    # the folds and counted as wrong (report)
    kept = [i for i, s in enumerate(sessions) if _positions(s) >= 2 and _positions(bare[i]) >= 2]
    return Tracked(variant, [sessions[i] for i in kept], [bare[i] for i in kept], frames,
                   rendered - started, tracked - rendered, done - tracked,
                   untracked=len(sessions) - len(kept))


def _positions(session: Session) -> int:
    """Frames of a camera session with a hand position."""
    camera = session.camera
    return 0 if camera is None else int(np.isfinite(camera.center).all(axis=1).sum())


def _early_cells(evaluation: Evaluation) -> list[str]:
    return [f"{a.accuracy:.3f} / {b.accuracy:.3f}" for a, b in
            zip(evaluation.early, evaluation.baseline_early, strict=True)]


def report(tracked: Tracked) -> dict[str, float]:
    """Print one variant's tables; the accuracy of each target (with the object)."""
    n = len(tracked.sessions)
    total = n + tracked.untracked
    print(f"\n### {tracked.variant}: {total} videos, {tracked.frames} frames\n")
    if tracked.untracked:
        print(f"{tracked.untracked} of the {total} videos hold fewer than 2 hand positions "
              f"(the hand never found, with or without the object): left out of the folds, "
              f"and counted as errors in the accuracy over every video below.\n")
    evaluations: dict[tuple[str, str], Evaluation] = {}
    timings: dict[tuple[str, str], float] = {}
    rows = (("--object", tracked.sessions, None),
            ("no object", tracked.sessions_no_object, None),
            (NO_KERNEL, tracked.sessions, RecogniserConfig(kernel=False)))
    for target in TARGETS:
        for kind, sessions, recogniser in rows:
            started = time.perf_counter()
            evaluations[target, kind] = evaluate(sessions, target, folds="subject",
                                                 recogniser=recogniser)
            timings[target, kind] = time.perf_counter() - started
    fractions = [p.at for p in evaluations[TARGETS[0], "--object"].early]
    print("| target | tracked | accuracy | Brier | decided | 1-NN | "
          + " | ".join(f"early {100 * f:.0f} % ours / 1-NN" for f in fractions) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(fractions))
    for (target, kind), e in evaluations.items():
        print(f"| {target} | {kind} | {e.accuracy:.3f} | {e.brier:.3f} | {e.decided_rate:.3f} | "
              f"{e.baseline_accuracy:.3f} | " + " | ".join(_early_cells(e)) + " |")
    subjects = list(evaluations[TARGETS[0], "--object"].per_fold)
    print("\nPer held-out subject (accuracy, tracked with --object):\n")
    print("| target | " + " | ".join(subjects) + " |")
    print("|---|" + "---|" * len(subjects))
    for target in TARGETS:
        folds = evaluations[target, "--object"].per_fold
        print(f"| {target} | " + " | ".join(f"{folds[s]:.2f}" for s in subjects) + " |")
    print("\nConfusion (rows true, columns predicted, tracked with --object):\n")
    for target in TARGETS:
        confusion = evaluations[target, "--object"].confusion
        print(f"- {target}: " + "; ".join(
            f"{true}: " + ", ".join(f"{p} {c}" for p, c in row.items())
            for true, row in confusion.items()))
    per_frame = 1000.0 / max(tracked.frames, 1)
    print("\nWall time, s:\n")
    print("| render | track --object | track, no object | "
          + " | ".join(f"evaluate {t} ({k})" for t, k in timings) + " |")
    print("|---|---|---|" + "---|" * len(timings))
    print(f"| {tracked.render_s:.1f} ({tracked.render_s * per_frame:.1f} ms/frame) "
          f"| {tracked.track_s:.1f} ({tracked.track_s * per_frame:.1f} ms/frame) "
          f"| {tracked.track_no_object_s:.1f} | "
          + " | ".join(f"{s:.1f}" for s in timings.values()) + " |")
    # over every video: an untracked one is an error
    overall = {target: evaluations[target, "--object"].accuracy * n / total for target in TARGETS}
    if tracked.untracked:
        print("\nAccuracy over every video (untracked ones wrong), --object: "
              + ", ".join(f"{t} {a:.3f}" for t, a in overall.items()))
    return overall


def run(config: BenchConfig) -> dict[str, dict[str, float]]:
    """Render, track and evaluate every variant of ``config``; accuracy per variant and target."""
    print(f"Leave-one-subject-out `prehension.evaluation.evaluate` on "
          f"`simulate_video_dataset({config.subjects}, {config.trials}, seed={config.seed})` "
          f"({config.look} looks) "
          f"videos tracked by `pipeline.track_session` (period layout: 7-frame periods, "
          f"2D curvature, grasp event). Early = accuracy on the first 20/40/60/80 % of each "
          f"test trial; 1-NN = Euclidean 1-NN on 100-point image trajectories of the same "
          f"folds. Load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())}.")
    results: dict[str, dict[str, float]] = {}
    for variant in config.variants:
        with tempfile.TemporaryDirectory(prefix=f"bench_video_{variant}_") as tmp:
            results[variant] = report(render_and_track(config, variant, Path(tmp)))
    plain = results.get("plain", {})
    verdict = all(plain.get(t, 0.0) >= REQUIRED_ACCURACY for t in TARGETS)
    print(f"\nAcceptance (plain, each target >= {REQUIRED_ACCURACY}): "
          f"{'met' if verdict else 'NOT met'} - "
          + ", ".join(f"{t} {plain.get(t, float('nan')):.3f}" for t in TARGETS))
    return results


def main(argv: Sequence[str] = ()) -> None:
    """Parse ``argv`` (empty under :mod:`benchmarks.run`: the defaults) and run."""
    parser = argparse.ArgumentParser(prog="bench_video_recognition")
    parser.add_argument("--subjects", type=int, default=BenchConfig.subjects)
    parser.add_argument("--trials", type=int, default=BenchConfig.trials)
    parser.add_argument("--seed", type=int, default=BenchConfig.seed)
    parser.add_argument("--hard", action="store_true", help="also the four hard variants")
    parser.add_argument("--variant", action="append", default=[], choices=VARIANTS,
                        help="also this variant (repeatable), e.g. webcam or hard")
    parser.add_argument("--look", choices=("drawn", "fixed"), default=BenchConfig.look,
                        help="every video its own object, subject and room (drawn)")
    args = parser.parse_args(list(argv))
    run(BenchConfig(args.subjects, args.trials, args.seed, args.hard, tuple(args.variant),
                    args.look))


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
