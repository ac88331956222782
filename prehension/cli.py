"""The ``prehension`` command line (docs/cli.md): the group, data and segmentation commands.

Each command parses its arguments, calls the library and prints the result;
no algorithm lives here. Bad input is turned into one line on stderr and exit
code 1 by :func:`prehension._cli_common.handle_errors`. The camera commands
(``calibrate``, ``track``) and the recognition commands (``train``,
``classify``, ``evaluate``, ``demo``) are registered by
:mod:`prehension._cli_camera` and :mod:`prehension.cli_recognise` at the end
of this module.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from datasets.output import OutputPlan
from datasets.session import Session
from prehension._cli_common import (
    PrehensionGroup,
    Source,
    emit_json,
    handle_errors,
    install_signal_handlers,
    json_line,
    json_option,
    keep_file_name_bytes,
    label_option,
    map_paths,
    overwrite_option,
    plain,
    progress,
    read_sessions,
    session_paths,
    stream_paths,
    workers_option,
)
from prehension._cli_files import output_targets, source_name

if TYPE_CHECKING:
    from prehension.parallel import Workers

# The readers, writers and simulators (mcap, msgspec, ...) are imported by the
# commands that use them, so that `prehension --help` starts fast.

#: AV_LOG_QUIET: OpenCV passes this environment value to FFmpeg's av_log_set_level.
QUIET_FFMPEG_LOG_LEVEL = "-8"
#: The recording date of the first simulated session (the next ones follow a minute apart).
SIMULATED_START = "2026-01-05T09:00:00Z"
#: Sub-folder of ``simulate OUT`` that holds the videos of ``--video``.
VIDEO_FOLDER = "video"

#: An input path on the command line: one that does not exist is a usage error (exit 2).
INPUT_PATH = click.Path(exists=True)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("prehension")
    except PackageNotFoundError:
        return "unknown"


def _print_version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    # importlib.metadata costs tens of ms: looked up only when --version is asked
    if value and not ctx.resilient_parsing:
        click.echo(f"prehension, version {_version()}")
        ctx.exit()


@click.group(cls=PrehensionGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=_print_version, help="Show the version and exit.")
def main() -> None:
    """Recognise manipulation tasks and grasps from tracker, glove, tactile and camera recordings.

    Exit codes: 0 success, 1 bad input (one line on stderr naming the file
    and what was expected), 2 usage error, 130 interrupted (Ctrl-C).
    No command replaces an existing file unless --overwrite is given.
    """
    install_signal_handlers()
    keep_file_name_bytes()
    # FFmpeg logs its own complaints about a bad video ("moov atom not found")
    # straight to stderr; the CLI reports a bad video in its single line instead.
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", QUIET_FFMPEG_LOG_LEVEL)


# ------------------------------------------------------------------ helpers
def _fmt_rate(rate: float) -> str:
    return f"{rate:g} Hz"


# ----------------------------------------------------------------- simulate
@main.command()
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--subjects", type=click.IntRange(min=1), default=3, show_default=True,
              help="Number of simulated subjects.")
@click.option("--trials", type=click.IntRange(min=1), default=2, show_default=True,
              help="Trials of every task x grasp pair per subject.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed; the same seed gives the same dataset.")
@click.option("--raw", is_flag=True, help="Write raw session folders instead of MCAP files.")
@click.option("--video", is_flag=True, help="Also write webcam-like videos with ground truth.")
@overwrite_option
@json_option
@handle_errors
def simulate(out: Path, subjects: int, trials: int, seed: int, raw: bool, video: bool,
             overwrite: bool, as_json: bool) -> None:
    """Write a labelled synthetic dataset to OUT.

    \b
    OUT/<session>.mcap           one MCAP session per trial (default)
    OUT/<session>/session.json   raw session folders with device logs (--raw)
    OUT/video/<session>.mp4      webcam-like videos, each with <session>.truth.json
    OUT/video/object.png         and the object template for --object (--video)

    Sessions are named <subject>_<task>_<grasp>_t<trial> and labelled with
    task, grasp, subject, object and trial; truth phases and events are stored
    with them. Other files in OUT (and in its session folders) stay as they are.
    --json prints one line per file written: {"input": null, "output",
    "session", "labels"} (a simulation reads no input).
    """
    from datasets.folder import raw_folder_files, write_raw_folder
    from datasets.mcap_io import write_session_mcap
    from datasets.recording_time import parse_start_time, with_start_time
    from datasets.synthetic import dataset_names, simulate_dataset
    from datasets.synthetic_video import simulate_video_dataset, video_dataset_files

    names = dataset_names(subjects, trials)
    plan = OutputPlan(overwrite=overwrite)
    for name in names:
        for file in raw_folder_files() if raw else (f"{name}.mcap",):
            plan.add(out / name / file if raw else out / file)
    video_files = video_dataset_files(subjects, trials) if video else []
    for file in video_files:
        plan.add(out / VIDEO_FOLDER / file)
    start = parse_start_time(SIMULATED_START)
    written: list[dict[str, Any]] = []
    with plan:
        for i, session in enumerate(
                progress(simulate_dataset(subjects, trials, seed), "Simulating", len(names))):
            # a date for Foxglove's timeline: one simulated trial a minute
            session = with_start_time(session, start + i * 60_000_000_000, "simulated")
            target = out / session.name if raw else out / f"{session.name}.mcap"
            if raw:
                write_raw_folder(session, plan.stage_folder(target))
            else:
                write_session_mcap(session, plan.stage(target))
            written.append({"input": None, "output": str(target), "session": session.name,
                            "labels": session.labels})
        if video:
            videos = simulate_video_dataset(plan.stage_folder(out / VIDEO_FOLDER), subjects,
                                            trials, seed)
            written += [{"input": None, "output": str(out / VIDEO_FOLDER / Path(path).name),
                         "session": Path(path).stem, "video": True} for path in videos]
    if as_json:
        for entry in written:
            emit_json(entry)
        return
    kind = "raw session folders" if raw else "MCAP sessions"
    click.echo(f"wrote {len(names)} {kind} to {out}")
    if video:
        click.echo(f"wrote {(len(video_files) - 1) // 2} videos with ground truth to "
                   f"{out / VIDEO_FOLDER}")


# ------------------------------------------------------------------- import
@main.command("import")
@click.argument("sources", nargs=-1, required=True, metavar="SOURCE...", type=INPUT_PATH)
@click.option("-o", "--output", "out", required=True, type=click.Path(path_type=Path),
              help="OUT.mcap: the file to write (one source); otherwise the folder to write "
                   "<source name>.mcap files into.")
@label_option
@overwrite_option
@json_option
@workers_option
@handle_errors
def import_(sources: tuple[str, ...], out: Path, labels: dict[str, str], overwrite: bool,
            workers: Workers, as_json: bool) -> None:
    """Convert raw session folders or tracker logs (.traj, Liberty .txt) to MCAP.

    OUT ending in .mcap is the one file to write, for one SOURCE. Any other
    OUT is a folder (made if needed) holding <source name>.mcap for each
    session (the folder's name or the file's stem): one SOURCE, several, or a
    folder of sessions. Every output is checked before anything is read: one
    that exists (without --overwrite) stops the run. One bad source leaves no
    output at all: the sessions are written under temporary names and renamed
    into place only when all are done. Sources are read one (or --jobs) at a
    time, so a folder of thousands of sessions is never all in memory.
    --json prints one line per source: {"input", "output", "session",
    "labels", "streams"} (the streams as inspect --json gives them).
    """
    from datasets.mcap_io import write_session_mcap

    # a folder that is not itself a session stands for the sessions inside it
    paths = session_paths(sources)
    single = len(paths) == 1 and len(sources) == 1 and Path(sources[0]) == paths[0]
    targets = output_targets(out, [source_name(p) for p in paths], single, paths)
    plan = OutputPlan(overwrite=overwrite, inputs=[*sources, *paths])
    for target in targets:
        plan.add(target)
    done: list[str] = []
    with plan:
        for (path, session), target in zip(
                stream_paths(_one_session, paths, workers, "Importing"), targets, strict=True):
            session = session.with_labels(labels)
            write_session_mcap(session, plan.stage(target))
            done.append(json_line({"input": str(path), "output": str(target),
                                   "session": session.name, **session.summary()})
                        if as_json else f"{path} -> {target}  {session!r}")
    for line in done:
        click.echo(line)


def _one_session(source: Source, _: None) -> Session:
    """The session of one source of ``import`` (a task: read in a worker)."""
    from datasets.loader import load_session

    return load_session(source.path, name=source.name)


# ------------------------------------------------------------------ inspect
@main.command()
@click.argument("inputs", nargs=-1, required=True, metavar="SESSION...", type=INPUT_PATH)
@json_option
@workers_option
@handle_errors
def inspect(inputs: tuple[str, ...], as_json: bool, workers: Workers) -> None:
    """Streams, samples, rates, durations and labels of sessions.

    SESSION: .mcap files, raw session folders, .traj files, Liberty logs or
    folders of them.
    """
    for path, summaries in map_paths(_summaries, session_paths(inputs), workers, "Reading"):
        for name, summary in summaries:
            _print_summary(path, name, summary, as_json)


def _summaries(source: Source, _: None) -> list[tuple[str, dict[str, Any]]]:
    """The name and summary of each session of one input (a task of ``inspect``)."""
    from datasets.loader import load_source

    return [(session.name, session.summary()) for session in load_source(source.path)]


def _print_summary(path: Path, name: str, summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        emit_json({"input": str(path), **summary})
    else:
        labels = ", ".join(f"{k}={v}" for k, v in sorted(summary["labels"].items()))
        click.echo(f"{path}  ({name})")
        click.echo(f"  labels: {labels or '-'}")
        click.echo(f"  {'stream':<8} {'samples':>8} {'rate':>11} {'duration':>10}  details")
        for stream, entry in summary["streams"].items():
            click.echo(f"  {stream:<8} {entry['samples']:>8} {_fmt_rate(entry['rate_hz']):>11} "
                       f"{entry['duration_s']:>9.3f}s  {_details(entry)}")


def _details(entry: dict[str, Any]) -> str:
    if "stations" in entry:
        return "stations " + ",".join(entry["stations"])
    if "sensors" in entry:
        return f"{entry['sensors']} sensors"
    if "rows" in entry:
        return f"{entry['rows']} x {entry['cols']} sensels"
    return ""


# ------------------------------------------------------------------ segment
@main.command()
@click.argument("inputs", nargs=-1, required=True, metavar="SESSION...", type=INPUT_PATH)
@click.option("-o", "--output", "out", type=click.Path(path_type=Path),
              help="Write each session with its /phases and /events: the .mcap file (one "
                   "session) or a folder of <name>.mcap.")
@overwrite_option
@json_option
@workers_option
@handle_errors
def segment(inputs: tuple[str, ...], out: Path | None, overwrite: bool, as_json: bool,
            workers: Workers) -> None:
    """Action phases (reach, load, lift, transport, release) and contact events of sessions.

    Times are seconds from the session start; event positions are the hand's
    [x, y, z] in metres, in the session frame (for .traj files the file's own
    frame, that of its .traj.res ground truth). With -o, every session is
    segmented before anything is written: one bad input leaves no output.
    """
    paths = session_paths(inputs)
    done = [(path, name, result) for path, segmented in
            map_paths(_segmentations, paths, workers, "Segmenting")
            for name, result in segmented]
    outputs: list[Path | None] = [None] * len(done)
    if out is not None:
        single = len(done) == 1 and len(inputs) == 1 and Path(inputs[0]) == paths[0]
        names = [source_name(p) if sum(q == p for q, _, _ in done) == 1 else name
                 for p, name, _ in done]
        outputs = list(output_targets(out, names, single, [p for p, _, _ in done]))
        plan = OutputPlan(overwrite=overwrite, inputs=[*inputs, *paths])
        for output in outputs:
            if output is not None:
                plan.add(output)
        _write_segmented(done, outputs, plan)
    for (path, name, result), output in zip(done, outputs, strict=True):
        _print_segmentation(path, name, result, as_json, output)


def _write_segmented(done: Sequence[tuple[Path, str, Any]],
                     outputs: Sequence[Path | None], plan: OutputPlan) -> None:
    """Each session again with its phases and events (all files or none); the
    sessions are read once more, one at a time, rather than held in memory."""
    from datasets.loader import load_source
    from prehension.results import camera_extras, write_results

    with plan:
        for (path, name, result), output in zip(done, outputs, strict=True):
            assert output is not None
            session = next(s for s in load_source(path) if s.name == name)
            images, camera_model = camera_extras(session, path)
            write_results(session, plan.stage(output), segmentation=result, images=images,
                          camera_model=camera_model)


def _segmentations(source: Source, _: None) -> list[tuple[str, Any]]:
    """The name and segmentation of each session of one input (a task of ``segment``)."""
    from datasets.loader import load_source
    from tasks.phases import segment_phases

    # The library's errors name the session: make it the input the user gave.
    return [(session.name, segment_phases(replace(session, name=source.name)))
            for session in load_source(source.path)]


def _print_segmentation(path: Path, name: str, result: Any, as_json: bool,
                        output: Path | None = None) -> None:
    """``segment``'s output for one session (JSON Lines or text)."""
    phases = [{"name": p.name, "start": p.start, "end": p.end} for p in result.phases]
    events = [{"name": e.name, "t": e.t,
               "position": None if e.position is None else list(e.position)}
              for e in result.events]
    if as_json:
        emit_json({"input": str(path), **({"output": str(output)} if output else {}),
                   "phases": phases, "events": events})
        return
    click.echo(f"{path}  ({name}, {result.method})" + (f" -> {output}" if output else ""))
    for p in result.phases:
        click.echo(f"  {p.name:<10} {p.start:8.3f} - {p.end:8.3f} s")
    for e in result.events:
        where = "" if e.position is None else "  at " + ", ".join(
            f"{v:.4f}" for v in e.position) + " m"
        click.echo(f"  {e.name:<10} {e.t:8.3f} s{where}")


# --------------------------------------------------------------- generalize
@main.command()
@click.argument("inputs", nargs=-1, required=True, metavar="DATA...", type=INPUT_PATH)
@click.option("--target", default="task", show_default=True,
              help="The label whose classes are generalised.")
@click.option("-o", "--output", "out", required=True, type=click.Path(path_type=Path),
              help="JSON file to write.")
@click.option("--points", "n_points", type=click.IntRange(min=3), default=50,
              show_default=True, help="Positions of each general trajectory.")
@overwrite_option
@json_option
@handle_errors
def generalize(inputs: tuple[str, ...], target: str, out: Path, n_points: int,
               overwrite: bool, as_json: bool) -> None:
    """The general trajectory of each class of TARGET, merged from its trials.

    The hand trajectories of the sessions of each label value are resampled
    by arc length and merged by their most frequent 3D curvature features.
    OUT holds {"target", "classes": {label: {"n_trials", "points" [[x, y, z],
    ...], "features", "support"}}}, in the sessions' frame and metres.
    """
    from prehension import pipeline

    plan = OutputPlan(overwrite=overwrite, inputs=inputs)
    plan.add(out)
    sessions = read_sessions(inputs, named_by_input=True)  # the messages name the file
    classes = {value: {"n_trials": g.n_trials, "points": g.points,
                       "features": list(g.label_names), "support": g.support}
               for value, g in pipeline.general_trajectories(sessions, target, n_points).items()}
    document = {"target": target, "classes": classes}
    text = json.dumps(plain(document), allow_nan=False) + "\n"
    with plan:
        plan.stage(out).write_text(text, encoding="utf-8")
    if as_json:
        emit_json({"input": list(inputs), "output": str(out), **document})
        return
    for value, entry in classes.items():
        click.echo(f"{value}: {entry['n_trials']} trials -> {n_points} points")
    click.echo(f"wrote {out}")


from prehension import _cli_camera, _cli_results, cli_recognise  # noqa: E402

_cli_camera.register(main)
cli_recognise.register(main)
_cli_results.register(main)
