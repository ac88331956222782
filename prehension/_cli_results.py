"""The picture commands of ``prehension`` (docs/cli.md): ``plot`` and ``report``.

They parse, call :mod:`prehension.plots` and :mod:`prehension.report` and
write the files; no algorithm lives here. :func:`register` adds them to the
command group of :mod:`prehension.cli`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from datasets.output import OutputPlan
from datasets.session import TARGETS
from prehension._cli_common import (
    emit_json,
    handle_errors,
    json_option,
    label_option,
    overwrite_option,
    progress,
    read_sessions,
    warn_nothing_seen,
    workers_option,
)
from prehension.cli_recognise import FOLDS

if TYPE_CHECKING:
    from prehension.parallel import Workers

# The pipeline and matplotlib are imported by the commands that use them, so
# that `prehension --help` starts fast.


def _suffix(ctx: click.Context, param: click.Parameter, value: Path) -> Path:
    if value.suffix.lower() not in (".png", ".svg"):
        raise click.BadParameter(f"expected a .png or .svg file name, got {value.name!r}")
    return value


@click.command()
@click.argument("session_path", metavar="SESSION", type=click.Path(exists=True, path_type=Path))
@click.option("--model", "model_path",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="A trained model: also draw the posterior over time, the 0.7 threshold "
                   "and the decision.")
@click.option("-o", "--output", "out", required=True, type=click.Path(path_type=Path),
              callback=_suffix, help="The picture to write: FILE.png or FILE.svg.")
@overwrite_option
@json_option
@handle_errors
def plot(session_path: Path, model_path: Path | None, out: Path, overwrite: bool,
         as_json: bool) -> None:
    """One session as pictures: the hand trajectory coloured by action phase with the
    contact events; hand speed, grip force and grip aperture over time with phase
    bands; with --model, the posterior of each class over time.

    SESSION is one .mcap file, raw session folder, .traj file or Liberty log.
    """
    import numpy as np

    from datasets.loader import load_session
    from prehension import pipeline, plots
    from tasks.errors import NoHandSeen, TaskError
    from tasks.phases import segment_phases
    from tasks.steps import hand_trajectory

    plan = OutputPlan(overwrite=overwrite,
                      inputs=[session_path, *([model_path] if model_path else [])])
    plan.add(out)
    session = load_session(session_path)
    model = pipeline.Model.load(model_path) if model_path is not None else None
    try:
        t, points = hand_trajectory(session)
    except NoHandSeen:
        assert session.camera is not None
        # no hand seen: the frames' times, no trajectory drawn
        t = session.camera.t
        points = np.full((len(t), 2), np.nan)
    try:
        segmentation = segment_phases(session)
        phases, events, method = segmentation.phases, segmentation.events, segmentation.method
    except TaskError:
        phases, events, method = session.truth_phases, session.truth_events, "ground truth"
    recognition = None
    if model is not None:
        classified = pipeline.classify(model, session, name=str(session_path))
        warn_nothing_seen(classified.input, classified.nothing_seen)
        recognition = classified.recognition
    figure = plots.session_figure(session, t, points, phases, events, recognition)
    with plan:
        plan.stage(out).write_bytes(plots.figure_bytes(figure, plots.FORMATS[out.suffix.lower()]))
    if as_json:
        emit_json({"input": str(session_path), "output": str(out), "phases": method,
                   **({"label": recognition.label} if recognition else {})})
        return
    decision = "" if recognition is None else (
        f", {recognition.target} = {recognition.label} ({100 * recognition.confidence:.1f} %"
        f"{'' if recognition.decided else ', undecided'})")
    click.echo(f"{session_path}: {len(phases)} phase{'' if len(phases) == 1 else 's'} "
               f"({method}){decision}; wrote {out}")


@click.command()
@click.argument("data", nargs=-1, required=True, metavar="DATA...",
                type=click.Path(exists=True))
@click.option("--target", type=click.Choice(TARGETS), required=True,
              help="The label to evaluate: task or grasp.")
@click.option("-o", "--output", "out", required=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Folder to write index.html and its figures (PNG) into.")
@click.option("--folds", type=FOLDS, default="subject", show_default=True,
              help="subject (leave one subject out) or a number of folds.")
@click.option("--method", type=click.Choice(("default", "paper")), default="default",
              show_default=True, help="The recogniser's configuration (as for evaluate).")
@label_option
@overwrite_option
@json_option
@workers_option
@handle_errors
def report(data: tuple[str, ...], target: str, out: Path, folds: str, method: str,
           labels: dict[str, str], overwrite: bool, as_json: bool, workers: Workers) -> None:
    """The evaluation as a page: OUT/index.html with the confusion matrix, the
    early-recognition curve against the baseline, the accuracy per held-out
    subject, example trajectories by phase, example posteriors and the general
    trajectory of each class.
    """
    from prehension.report import build_report

    plan = OutputPlan(overwrite=overwrite, inputs=data)
    plan.add(out / "index.html")  # checked now: the figures' names come with the page
    sessions = read_sessions(data, labels)
    command = " ".join(["prehension report", *data, "--target", target, "--folds", folds,
                        "--method", method, *[f"--label {k}={v}" for k, v in labels.items()]])
    page = build_report(sessions, target, folds=folds, method=method, command=command,
                        progress=lambda items, label, total: progress(items, label, total),
                        workers=workers)
    files = [out / name for name in page.figures] + [out / "index.html"]
    for name in page.figures:
        plan.add(out / name)
    with plan:
        for name, data_bytes in page.figures.items():
            plan.stage(out / name).write_bytes(data_bytes)
        plan.stage(out / "index.html").write_text(page.html, encoding="utf-8")
    evaluation = page.evaluation
    assert evaluation is not None
    if as_json:
        emit_json({"input": list(data), "output": str(out / "index.html"),
                   "figures": [p.name for p in files[:-1]], **evaluation.to_dict()})
        return
    click.echo(f"{target}: {evaluation.n} sessions, accuracy {evaluation.accuracy:.3f} "
               f"(baseline {evaluation.baseline_accuracy:.3f}); {len(page.figures)} figures")
    click.echo(f"wrote {out / 'index.html'}")


def register(group: click.Group) -> None:
    """Add the picture commands to ``group``."""
    for command in (plot, report):
        group.add_command(command)
