"""The evaluation as a page (``prehension report``): ``index.html`` and its figures.

:func:`build_report` runs the cross-validation of :func:`prehension.evaluation.evaluate`
(the same function ``prehension evaluate`` prints) and draws, with
:mod:`prehension.plots`: the confusion matrix, the early-recognition curve
against the peer baseline, the accuracy per held-out subject (or fold),
example trajectories coloured by their action phases, example posteriors
over time (each from a model trained without the example's subject), and
the general trajectory of each class (003 §4.2-4.4).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime

from matplotlib.figure import Figure

from datasets.session import Event, Phase, Session
from prehension import evaluation as cross_validation
from prehension import pipeline, plots
from prehension.parallel import Workers
from tasks.errors import TaskError
from tasks.generalize import generalize
from tasks.phases import segment_phases
from tasks.steps import hand_seen, hand_trajectory

#: Example sessions drawn per class.
EXAMPLES_PER_CLASS = 1
#: Points of each general trajectory.
GENERAL_POINTS = 50


@dataclass(frozen=True)
class Report:
    """A report page: its HTML and its figures as PNG bytes, by file name."""

    html: str
    figures: dict[str, bytes] = field(default_factory=dict)
    evaluation: cross_validation.Evaluation | None = None


def _curve(points: Sequence[cross_validation.EarlyPoint]) -> list[tuple[float, float]]:
    """``(where, accuracy)`` of the early-recognition points of an evaluation."""
    return [(float(p.at), float(p.accuracy)) for p in points]


def _examples(sessions: Sequence[Session], target: str) -> list[Session]:
    """The first ``EXAMPLES_PER_CLASS`` sessions of each class, of differing subjects
    where possible."""
    chosen: list[Session] = []
    used: set[str | None] = set()
    for value in sorted({s.labels[target] for s in sessions}):
        members = [s for s in sessions if s.labels[target] == value]
        fresh = [s for s in members if s.labels.get("subject") not in used] or members
        for s in fresh[:EXAMPLES_PER_CLASS]:
            chosen.append(s)
            used.add(s.labels.get("subject"))
    return chosen


def _phases(session: Session) -> tuple[Sequence[Phase], Sequence[Event]]:
    """The session's segmented phases and events (its ground truth when it cannot be segmented)."""
    try:
        result = segment_phases(session)
    except TaskError:
        return session.truth_phases, session.truth_events
    return result.phases, result.events


def build_report(
    sessions: Sequence[Session], target: str, *, folds: str = "subject",
    method: str = "default", command: str = "", progress: pipeline.Progress = None,
    workers: Workers | None = None,
) -> Report:
    """Evaluate ``sessions`` for ``target`` and draw the report.

    Raises
    ------
    DatasetError, FusionError, TaskError
        As :func:`prehension.evaluation.evaluate`.
    """
    evaluation = cross_validation.evaluate(sessions, target, folds=folds, method=method,
                                           progress=progress, workers=workers)
    figures: dict[str, bytes] = {}
    captions: dict[str, str] = {}

    def add(name: str, figure: Figure, caption: str) -> None:
        figures[name] = plots.figure_bytes(figure)
        captions[name] = caption

    what = "subject" if folds == "subject" else "fold"
    add("confusion.png", plots.confusion_figure(
        evaluation.confusion, f"{target}: confusion ({evaluation.n} trials, held-out {what}s)"),
        "Confusion matrix of the cross-validated predictions (rows: true class).")
    add("early.png", plots.early_figure(_curve(evaluation.early),
                                        _curve(evaluation.baseline_early),
                                        evaluation.baseline_name),
        "Accuracy when only the first part of each held-out trial is seen (the recording cut "
        "there), against the 1-NN peer baseline trained on prefixes of every length.")
    add("per_subject.png", plots.per_fold_figure(evaluation.per_fold, evaluation.accuracy, what),
        f"Accuracy on each held-out {what}.")
    # the pictures of trajectories need a hand trajectory (a camera track may hold none)
    drawable = [s for s in sessions if hand_seen(s)]
    examples = _examples(drawable, target)
    drawn = []
    for s in examples:
        t, points = hand_trajectory(s)
        phases, events = _phases(s)
        drawn.append((f"{s.name} ({target} {s.labels[target]})", t, points, phases, events))
    add("trajectories.png", plots.trajectories_figure(drawn),
        "Example trajectories, coloured by the action phases segment finds; markers are the "
        "contact events.")
    recognitions = []
    for s in examples:
        subject = s.labels.get("subject")
        rest = [x for x in sessions if x is not s and (subject is None
                                                        or x.labels.get("subject") != subject)]
        if len({x.labels[target] for x in rest}) < 2:
            continue
        model = pipeline.train(rest, target, method=method)
        result = pipeline.classify(model, s)
        recognitions.append((f"{s.name}: true {s.labels[target]}", result.recognition))
    if recognitions:
        add("posteriors.png", plots.posteriors_figure(recognitions),
            "Example posteriors after each step, each from a model trained without the "
            "example's subject; dashed: the 0.7 decision threshold.")
    general, trials = {}, {}
    for value in sorted({s.labels[target] for s in sessions}):
        paths = []
        for s in drawable:
            if s.labels[target] == value:
                _, pts = hand_trajectory(s)
                paths.append(pts - pts[0])
        try:
            general[value] = generalize(paths, n_points=GENERAL_POINTS).points
        except (TaskError, ValueError):
            continue
        trials[value] = paths[:30]
    if general:
        add("general.png", plots.general_figure(general, trials),
            "The general trajectory of each class (003 §4.2-4.4) over up to 30 of its trials, "
            "each trial moved to start at the origin.")
    page = _page(evaluation, captions, len(sessions), command)
    return Report(page, figures, evaluation)


def _page(evaluation: cross_validation.Evaluation, captions: dict[str, str], n_sessions: int,
          command: str) -> str:
    e = evaluation
    rows = "".join(
        f"<tr><td>{100 * f:.0f} %</td><td>{a:.3f}</td><td>{b:.3f}</td></tr>"
        for (f, a), (_, b) in zip(_curve(e.early), _curve(e.baseline_early), strict=True))
    figures = "".join(
        f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>\n"
        for name, caption in captions.items())
    classes = ", ".join(html.escape(c) for c in e.confusion)
    made = datetime.now(tz=UTC).strftime("%Y-%m-%d %H:%M UTC")
    ran = f"<p><code>{html.escape(command)}</code></p>" if command else ""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>Prehension report: {html.escape(e.target)}</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 0.3em 0.8em; text-align: right; }}
figure {{ margin: 2em 0; }} img {{ max-width: 100%; }}
figcaption {{ color: #555; font-size: 0.9em; }}
</style></head><body>
<h1>Prehension report: {html.escape(e.target)}</h1>
{ran}
<p>{n_sessions} sessions, classes {classes}; cross-validation with folds = {html.escape(e.folds)}
(leave one {"subject" if e.folds == "subject" else "fold"} out). Made {made}.</p>
<table>
<tr><th>accuracy</th><th>Brier</th><th>decided (p &ge; 0.7)</th><th>baseline accuracy</th></tr>
<tr><td>{e.accuracy:.3f}</td><td>{e.brier:.3f}</td><td>{e.decided_rate:.3f}</td>
<td>{e.baseline_accuracy:.3f}</td></tr>
</table>
<h2>Early recognition</h2>
<table><tr><th>seen</th><th>Prehension</th><th>{html.escape(e.baseline_name)}</th></tr>
{rows}</table>
<h2>Figures</h2>
{figures}</body></html>
"""


__all__ = ["Report", "build_report"]
