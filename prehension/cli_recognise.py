"""The recognition commands (``train``, ``classify``, ``evaluate``, ``demo``; docs/cli.md).

They parse, call :mod:`prehension.pipeline` and print; no algorithm lives here.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from datasets.errors import DatasetError
from datasets.output import OutputPlan
from datasets.session import TARGETS, Session
from prehension._cli_common import (
    Source,
    emit_json,
    hand_option,
    handle_errors,
    json_option,
    label_option,
    map_paths,
    overwrite_option,
    progress,
    read_sessions,
    skin_option,
    warn_nothing_seen,
    warn_outside,
    workers_option,
)
from prehension._cli_files import output_targets, source_name

if TYPE_CHECKING:
    from prehension import pipeline
    from prehension.parallel import Workers

# The pipeline (and the five packages with it) is imported by the commands
# that use it, so that `prehension --help` starts fast.

_TARGET = click.option(
    "--target", type=click.Choice(TARGETS), required=True,
    help="The label to learn, task or grasp. Its classes are the values the sessions carry, "
         "whatever they are: e.g. pick-and-place / pick-and-lift (simulated), pick-and-place / "
         "place-or-remove (the FasTrak dataset), top / side.",
)
_METHOD = click.option(
    "--method", type=click.Choice(("default", "paper")), default="default", show_default=True,
    help="default: online steps (0.1 s periods, causal features) chosen by measurement; "
         "paper: the papers' choices with the trajectory's extent known a priori (8 arc-length "
         "slices of the whole trial, per-axis rescale, dominant-feature updates, entropy "
         "fusion), not for recordings still going or cut early.",
)
_STEPS = click.option(
    "--steps", type=click.Choice(("auto", "period", "phases", "slices")), default=None,
    help="Override the step layout (auto: phases for sessions with tactile force or an object "
         "sensor, else period; period: fixed 0.1 s periods, online; phases: the action phases, "
         "found online as the recording goes; slices: equal arc length of the whole "
         "trajectory, known a priori).",
)


def _steps(method: str, steps: str | None) -> pipeline.StepConfig:
    from prehension import pipeline

    return pipeline.step_config(method, **({"steps": steps} if steps else {}))


@click.command()
@click.argument("data", nargs=-1, required=True, type=click.Path(exists=True))
@_TARGET
@click.option("-o", "--output", "model_path", required=True, type=click.Path(dir_okay=False),
              help="Model file to write (JSON).")
@_METHOD
@_STEPS
@label_option
@overwrite_option
@json_option
@handle_errors
def train(data: tuple[str, ...], target: str, model_path: str, method: str, steps: str | None,
          labels: dict[str, str], overwrite: bool, as_json: bool) -> None:
    """Learn a model for --target from labelled sessions (files or folders)."""
    from prehension import pipeline

    plan = OutputPlan(overwrite=overwrite, inputs=data)
    plan.add(model_path)
    sessions = read_sessions(data, labels)
    started = time.perf_counter()
    model = pipeline.train(sessions, target, method=method, steps=_steps(method, steps),
                           progress=lambda items, label, total: progress(items, label, total))
    if model.left_out:
        click.echo(f"prehension: warning: {', '.join(model.left_out)}: no hand was seen (the "
                   "camera track holds fewer than 2 hand positions): left out of the training",
                   err=True)
    with plan:
        model.save(plan.stage(model_path))
    summary = {"input": list(data), "model": model_path, "target": target,
               "classes": list(model.classes),
               "sessions": model.n_sessions, "models": list(model.recogniser.model_names()),
               "weights": model.recogniser.weights_, "seconds": time.perf_counter() - started}
    if as_json:
        emit_json(summary)
        return
    click.echo(f"trained {target} model on {model.n_sessions} sessions "
               f"({', '.join(model.classes)}) -> {model_path}")
    weights = ", ".join(f"{k} {v:.2f}" for k, v in model.recogniser.weights_.items())
    click.echo(f"models: {', '.join(model.recogniser.model_names())}; entropy weights: {weights}")


def _print_recognition(result: pipeline.Classification) -> None:
    r = result.recognition
    classes = list(r.steps[0].posterior) if r.steps else []
    click.echo(f"{result.input}: {r.target} = {r.label} ({100 * r.confidence:.1f} %), "
               f"{'decided' if r.decided else 'undecided'}"
               f"{f' at step {r.decided_at_step}' if r.decided_at_step else ''}")
    if not r.steps:
        click.echo("  no step: no hand was seen, the posterior is the prior")
        return
    header = f"  {'step':>4}  {'phase':<10} {'t_end':>7}  " + "  ".join(f"{c:>16}" for c in classes)
    click.echo(header)
    for s in r.steps:
        probs = "  ".join(f"{100 * s.posterior[c]:>15.2f}%" for c in classes)
        mark = "" if s.complete else "  (in progress)"
        click.echo(f"  {s.step:>4}  {s.phase:<10} {s.t_end:>7.2f}  {probs}{mark}")


@click.command()
@click.argument("model_path", metavar="MODEL", type=click.Path(exists=True, dir_okay=False))
@click.argument("inputs", nargs=-1, required=True, type=click.Path(exists=True))
@click.option("--object", "object_image", type=click.Path(exists=True, dir_okay=False),
              help="Template image of the object, for video inputs.")
@skin_option
@hand_option
@click.option("--target", type=click.Choice(TARGETS), default=None,
              help="Check that the model predicts this target.")
@click.option("-o", "--output", "out", type=click.Path(path_type=Path),
              help="Write each input's session with /phases, /events and /posterior: the "
                   ".mcap file (one input) or a folder of <name>.mcap.")
@click.option("--until", "until", type=click.FloatRange(min=0.0), default=None, metavar="SECONDS",
              help="Classify what had been seen SECONDS after the first sample (the rest of "
                   "the recording is ignored; -o writes what was seen).")
@overwrite_option
@json_option
@workers_option
@handle_errors
def classify(model_path: str, inputs: tuple[str, ...], object_image: str | None,
             skin_image: Path | None, hand: str, target: str | None, out: Path | None,
             until: float | None, overwrite: bool, as_json: bool, workers: Workers) -> None:
    """Per-step posteriors and the decision for each session, raw folder, tracker log or video.

    With -o, every input is classified before anything is written: one bad
    input leaves no output.
    """
    from datasets.loader import find_inputs
    from prehension import pipeline

    model = pipeline.Model.load(model_path)
    if target is not None and target != model.target:
        raise pipeline.ModelMismatchError(
            f"{model_path}: the model was trained for target {model.target!r} "
            f"(classes {', '.join(model.classes)}), not {target!r}")
    paths = find_inputs(inputs)
    if not paths:
        raise DatasetError(f"{', '.join(inputs)}: no session or video found")
    image = None if object_image is None else str(workers.worker_path(object_image))
    skin = None
    if skin_image is not None:
        from perception.skin import SkinModel  # cv2: only for videos

        skin = SkinModel.from_file(skin_image)  # a bad sample stops the run now
    camera = _Camera(image, skin, hand)
    # every input is classified before anything is printed: a bad one stops the run
    # with its one line and no output
    done = [entry for _, results in map_paths(_classify_input, paths, workers, "Classifying",
                                               shared=(model, camera, out is not None, until))
            for entry in results]
    outputs: list[Path | None] = [None] * len(done)
    if out is not None:
        single = len(done) == 1 and len(inputs) == 1 and Path(inputs[0]) == paths[0]
        outputs = list(output_targets(out, [stem for *_, stem in done], single,
                                      [result.input for result, *_ in done]))
        plan = OutputPlan(overwrite=overwrite,
                          inputs=[model_path, *inputs, *paths,
                                  *([object_image] if object_image else []),
                                  *([skin_image] if skin_image else [])])
        for output in outputs:
            if output is not None:
                plan.add(output)
        _write_classified(done, outputs, plan)
    hits: list[bool] = []
    truths: list[str | None] = []
    for (result, truth, _, _), output in zip(done, outputs, strict=True):
        warn_outside(result.input, result.outside)
        warn_nothing_seen(result.input, result.nothing_seen)
        truths.append(truth)
        hits.append(truth == result.label if truth is not None else False)
        if as_json:
            emit_json({**result.to_dict(), **({"output": str(output)} if output else {})})
        else:
            _print_recognition(result)
            if output is not None:
                click.echo(f"  wrote {output}")
    if not as_json and all(truth is not None for truth in truths):
        click.echo(f"accuracy {sum(hits)}/{len(hits)} = {sum(hits) / len(hits):.3f} "
                   f"against the inputs' {model.target} labels")


if TYPE_CHECKING:
    #: One classified session: the result, its label of the model's target (or None), the
    #: session itself when it is to be written (``-o``), and its output file's stem.
    _Classified = tuple[pipeline.Classification, str | None, Session | None, str]


@dataclass(frozen=True)
class _Camera:
    """How ``classify`` tracks a video input: the object template, the skin model
    (None: learnt from the face) and the hand to follow."""

    object_image: str | None
    skin: Any  # perception.skin.SkinModel or None
    hand: str


def _classify_input(source: Source, shared: tuple[pipeline.Model, _Camera, bool, float | None]
                    ) -> list[_Classified]:
    """Each session of one input (a video goes through the camera path), classified,
    with its label of the model's target (None if it has none): a task of
    ``classify``. The results are named after the input, and after the session
    too when the input holds several."""
    from datasets.loader import is_video, load_source
    from prehension import pipeline

    model, camera, keep, until = shared
    path = Path(source.name)
    if is_video(source.path):
        session = pipeline.seen_until(pipeline.track_session(
            source.path, object_image=camera.object_image, skin=camera.skin, hand=camera.hand),
            until)
        return [(pipeline.classify(model, session, name=source.name), None,
                 session if keep else None, path.stem)]
    sessions = [pipeline.seen_until(s, until) for s in load_source(source.path)]
    return [(pipeline.classify(model, session, name=source.name if len(sessions) == 1
                               else f"{source.name}:{session.name}"),
             session.labels.get(model.target), session if keep else None,
             source_name(path) if len(sessions) == 1 else session.name)
            for session in sessions]


def _write_classified(done: Sequence[_Classified], outputs: Sequence[Path | None],
                      plan: OutputPlan) -> None:
    """Each session with its phases, events and posterior (all files or none)."""
    from prehension.results import camera_extras, write_results
    from tasks.errors import TaskError
    from tasks.phases import segment_phases

    with plan:
        for (result, _, session, _), output in zip(done, outputs, strict=True):
            assert output is not None and session is not None
            try:
                segmentation = segment_phases(session)
            except TaskError:
                segmentation = None  # /phases then holds the classifier's steps
            images, camera_model = camera_extras(session, Path(result.input))
            write_results(session, plan.stage(output), segmentation=segmentation,
                          recognition=result.recognition, images=images,
                          camera_model=camera_model)


class FoldsType(click.ParamType):
    """``--folds``: ``subject`` or a whole number of folds >= 2 (else a usage error)."""

    name = "subject|N"

    def convert(self, value: object, param: click.Parameter | None,
                ctx: click.Context | None) -> str:
        text = str(value).strip()
        if text == "subject":
            return text
        try:
            folds = int(text)
        except ValueError:
            self.fail(f"expected 'subject' or a number of folds >= 2, got {value!r}", param, ctx)
        if folds < 2:
            self.fail(f"expected 'subject' or a number of folds >= 2, got {value!r}", param, ctx)
        return str(folds)


#: ``--folds`` of ``evaluate`` and ``report``.
FOLDS = FoldsType()


@click.command()
@click.argument("data", nargs=-1, required=True, type=click.Path(exists=True))
@_TARGET
@click.option("--folds", type=FOLDS, default="subject", show_default=True,
              help="subject (leave one subject out) or a number of folds.")
@_METHOD
@_STEPS
@label_option
@json_option
@workers_option
@handle_errors
def evaluate(data: tuple[str, ...], target: str, folds: str, method: str, steps: str | None,
             labels: dict[str, str], as_json: bool, workers: Workers) -> None:
    """Cross-validation: accuracy, confusion, early recognition, and a 1-NN peer baseline."""
    from prehension import evaluation

    sessions = read_sessions(data, labels)
    result = evaluation.evaluate(sessions, target, folds=folds, method=method,
                                 steps=_steps(method, steps),
                                 progress=lambda items, label, total: progress(items, label, total),
                                 workers=workers)
    if as_json:
        emit_json({"input": list(data), **result.to_dict()})
        return
    used = "" if result.folds == folds else f" (asked for {folds}; there are {result.n} sessions)"
    click.echo(f"{target}: {result.n} sessions, folds = {result.folds}{used}, method = {method}")
    click.echo(f"accuracy {result.accuracy:.3f}   Brier {result.brier:.3f}   "
               f"decided (p >= 0.7) {result.decided_rate:.3f}")
    click.echo("per fold: " + ", ".join(f"{k} {v:.3f}" for k, v in result.per_fold.items()))
    classes = sorted({p for row in result.confusion.values() for p in row})
    click.echo("confusion (rows true, columns predicted):")
    click.echo(f"  {'':<18}" + "".join(f"{c:>18}" for c in classes))
    for true, row in result.confusion.items():
        click.echo(f"  {true:<18}" + "".join(f"{row.get(c, 0):>18}" for c in classes))
    click.echo("early recognition on cut sessions (nothing about the rest given)")
    click.echo(f"  {'seen':>8} {'accuracy':>9} {'Brier':>7} {'wrong p':>8} {'1-NN':>7}")
    rows = [(f"{100 * o.at:.0f} %", o, b)
            for o, b in zip(result.early, result.baseline_early, strict=True)]
    rows += [(f"{o.at:g} s", o, b)
             for o, b in zip(result.early_seconds, result.baseline_early_seconds, strict=True)]
    for seen, o, b in rows:
        wrong = "-" if o.wrong_confidence is None else f"{o.wrong_confidence:.3f}"
        click.echo(f"  {seen:>8} {o.accuracy:>9.3f} {o.brier:>7.3f} {wrong:>8} {b.accuracy:>7.3f}")
    click.echo(f"baseline: {result.baseline_name}")


@click.command()
@click.option("--subjects", default=6, show_default=True, help="Simulated subjects.")
@click.option("--trials", default=2, show_default=True, help="Trials per subject and class.")
@click.option("--seed", default=7, show_default=True,
              help="Seed of the simulated dataset; the same seed prints the same tables.")
@handle_errors
def demo(subjects: int, trials: int, seed: int) -> None:
    """The embedded end-to-end example: simulate, train, classify unseen subjects."""
    from datasets.synthetic import simulate_dataset
    from prehension import pipeline

    if subjects < 3:
        raise click.BadParameter("expected at least 3 subjects", param_hint="--subjects")
    started = time.perf_counter()
    sessions = list(progress(simulate_dataset(subjects, trials, seed), "Simulating",
                             subjects * trials * 4))
    held_out = {s.labels["subject"] for s in sessions[-2 * 4 * trials:]}
    train_set = [s for s in sessions if s.labels["subject"] not in held_out]
    test_set = [s for s in sessions if s.labels["subject"] in held_out]
    click.echo(f"simulated {len(sessions)} sessions of {subjects} subjects "
               f"(tracker 240 Hz x 6 stations, CyberGlove 22, Tekscan grip)")
    click.echo(f"training on {len(train_set)} sessions, classifying {len(test_set)} sessions "
               f"of unseen subjects {', '.join(sorted(held_out))}")
    for target in TARGETS:
        model = pipeline.train(train_set, target)
        results = [pipeline.classify(model, s) for s in test_set]
        hits = sum(r.label == s.labels[target] for r, s in zip(results, test_set, strict=True))
        decided = [r.decided_at_step for r in results if r.decided_at_step]
        click.echo("")
        click.echo(f"== {target}: accuracy {hits}/{len(test_set)} = {hits / len(test_set):.3f}; "
                   f"models {', '.join(model.recogniser.used_)}")
        if decided:
            click.echo(f"   decided (p >= 0.7, never changing) by step {min(decided)}-"
                       f"{max(decided)}, median {sorted(decided)[len(decided) // 2]}")
        example = results[0]
        click.echo(f"   per-phase probabilities for {test_set[0].name} "
                   f"(true {target}: {test_set[0].labels[target]}), cf. seed 003 Table I:")
        _print_recognition(example)
    click.echo("")
    click.echo(f"done in {time.perf_counter() - started:.1f} s")


def register(group: click.Group) -> None:
    """Add the recognition commands to ``group``."""
    for command in (train, classify, evaluate, demo):
        group.add_command(command)


__all__ = ["register"]
