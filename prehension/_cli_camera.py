"""The camera commands of ``prehension`` (docs/cli.md): ``calibrate`` and ``track`` (002).

They parse, call :mod:`perception` and :mod:`tracking` and print; no
algorithm lives here. :func:`register` adds them to the command group of
:mod:`prehension.cli`.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from datasets.output import OutputPlan
from prehension._cli_common import (
    Source,
    emit_json,
    hand_option,
    handle_errors,
    json_line,
    json_option,
    label_option,
    overwrite_option,
    progress_callback,
    skin_option,
    stream_paths,
    warn_nothing_seen,
    warn_outside,
    workers_option,
)
from prehension._cli_files import output_targets

if TYPE_CHECKING:
    from prehension import pipeline
    from prehension.parallel import Workers

# The pipeline, OpenCV and the camera path are imported by the commands that
# use them, so that `prehension --help` starts fast.


@click.command()
@click.argument("pairs", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out", required=True, type=click.Path(path_type=Path),
              help="Calibration file to write.")
@overwrite_option
@json_option
@handle_errors
def calibrate(pairs: Path, out: Path, overwrite: bool, as_json: bool) -> None:
    """Camera <-> tracker projection from corresponding points in PAIRS.

    PAIRS holds one pair per line, "x y z u v" (tracker metres, image
    pixels), at least 6 not all on one plane; "#" starts a comment. Prints
    the RMS reprojection error of the fitted projection, in pixels.
    """
    from perception.calibration import fit_projection, read_pairs

    plan = OutputPlan(overwrite=overwrite, inputs=[pairs])
    plan.add(out)
    tracker_points, image_points = read_pairs(pairs)
    calibration = fit_projection(tracker_points, image_points, source=pairs)
    with plan:
        calibration.save(plan.stage(out))
    error = calibration.reprojection_error_px
    if as_json:
        emit_json({"input": str(pairs), "output": str(out), "pairs": calibration.n_points,
                   "reprojection_error_px": error})
        return
    click.echo(f"{calibration.n_points} pairs, reprojection error {error:.2f} px (RMS); "
               f"wrote {out}")


@dataclass(frozen=True)
class _TrackJob:
    """What every video of one ``track`` run shares (sent once to each worker)."""

    object_image: Path | None
    skin: Any  # perception.skin.SkinModel or None
    model: pipeline.Model | None
    frame_progress: bool  # a per-frame bar: only when the videos run in this process
    hand: str = "auto"  # --hand


@dataclass(frozen=True)
class _Tracked:
    """One video's track, and its classification with ``--model``."""

    result: Any  # tracking.video.TrackResult
    classified: pipeline.Classification | None


@click.command()
@click.argument("videos", nargs=-1, required=True, metavar="VIDEO...",
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--object", "object_image", type=click.Path(exists=True, path_type=Path),
              help="Image of the object to locate (enables the grasp event).")
@click.option("-o", "--output", "out", type=click.Path(path_type=Path),
              help="OUT.mcap: write the camera track as an MCAP session (usable by train); "
                   "any other OUT is a folder of <video stem>.mcap (one per VIDEO).")
@click.option("--annotate", type=click.Path(path_type=Path),
              help="OUT.mp4 (or .avi, .mov, .mkv): write the video with the tracks drawn on "
                   "it; any other OUT is a folder of <video stem>.mp4 (one per VIDEO).")
@skin_option
@click.option("--model", "model_path",
              type=click.Path(exists=True, path_type=Path, dir_okay=False),
              help="A trained model: classify the track and draw the phase and the class "
                   "probabilities on the --annotate video.")
@click.option("--calib", "calib_path",
              type=click.Path(exists=True, path_type=Path, dir_okay=False),
              help="A camera calibration from `prehension calibrate`: written to -o as "
                   "/camera/calibration.")
@click.option("--image-stride", type=click.IntRange(min=0), default=None,
              help="Store every N-th frame in -o as a JPEG image (/camera/image); 1 keeps "
                   "every frame, 0 none.  [default: 3]")
@hand_option
@label_option
@overwrite_option
@json_option
@workers_option
@handle_errors
def track(videos: tuple[Path, ...], object_image: Path | None, out: Path | None,
          annotate: Path | None, skin_image: Path | None, model_path: Path | None,
          calib_path: Path | None, image_stride: int | None, hand: str,
          labels: dict[str, str], overwrite: bool, as_json: bool, workers: Workers) -> None:
    """Camera path: hand and object tracks through each VIDEO and the grasp frame.

    --json prints one line per video: {"input", "frames": [{"frame", "t",
    "hand": {"x", "y", "w", "h"} | null, "predicted": {"x", "y"}, "object":
    {"x", "y"} | null}], "grasp_frame", "grasp_from", "fps"}. Every video is
    tracked before anything is printed or written: one bad video stops the run
    with one line. An object never found leaves the hand tracked, with a
    warning, and the grasp where the hand stops on its reach ("grasp_from":
    "hand").

    -o writes the track as a camera session: every --image-stride-th frame
    as JPEG, the hand window, forecast and object outline as Foxglove image
    annotations, reach / manipulation phases and the grasp event, and with
    --model the posterior after each step; --annotate an H.264 .mp4 when
    PyAV is installed (else mp4v, with a note).
    """
    from datasets.loader import VIDEO_SUFFIXES
    from perception.skin import SkinModel
    from prehension import pipeline
    from tracking.frames import DEFAULT_STRIDE

    outs = _outputs(videos, out, (".mcap",), "-o")
    annotated = _outputs(videos, annotate, (".mp4", *VIDEO_SUFFIXES), "--annotate")
    plan = OutputPlan(overwrite=overwrite, inputs=[
        p for p in (*videos, object_image, skin_image, model_path, calib_path) if p is not None])
    for target in (*outs, *annotated):
        if target is not None:
            plan.add(target)
    stride = DEFAULT_STRIDE if image_stride is None else image_stride
    calibration = None
    if calib_path is not None:
        from perception.calibration import Calibration

        calibration = Calibration.load(calib_path)  # a bad file stops the run now
    if object_image is not None:
        from perception.sift import ObjectLocator

        ObjectLocator.from_image_file(object_image)  # a bad template stops the run now
    job = _TrackJob(
        object_image=None if object_image is None else workers.worker_path(object_image),
        skin=SkinModel.from_file(skin_image) if skin_image is not None else None,
        model=pipeline.Model.load(model_path) if model_path is not None else None,
        frame_progress=workers.in_process,
        hand=hand,
    )
    lines: list[str] = []
    tracked = stream_paths(_track_one, list(videos), workers,
                           None if workers.in_process else "Tracking", shared=job,
                           preload=("tracking.video", "perception.sift"))
    with plan:
        for (video, done), target, drawn in zip(tracked, outs, annotated, strict=True):
            result, classified = done.result, done.classified
            if drawn is not None:
                from tracking.annotate import H264

                codec = pipeline.annotate_video(video, result, plan.stage(drawn), classified)
                if codec != H264:
                    click.echo(f"prehension: note: {drawn} is {codec} video (browsers do not "
                               "play it); install PyAV for H.264: pip install "
                               "'prehension[video]'", err=True)
            if target is not None:
                _write_camera_session(video, result, labels, classified, plan.stage(target),
                                      stride, calibration)
            if classified is not None:
                warn_outside(classified.input, classified.outside)
                warn_nothing_seen(classified.input, classified.nothing_seen)
            if result.object_found is False:
                click.echo(f"prehension: warning: {object_image}: the object was not found in "
                           f"{video}; the hand is tracked, the grasp is where it stops on its "
                           "reach", err=True)
            lines.extend(_track_lines(video, done, as_json, (drawn, target)))
    for line in lines:
        click.echo(line)


def _write_camera_session(video: Path, result: Any, labels: dict[str, str],
                          classified: pipeline.Classification | None, target: Path,
                          image_stride: int, calibration: Any) -> None:
    """``track -o``: the camera session with its frames, phases, grasp and posterior."""
    from prehension import pipeline
    from prehension.results import write_results
    from tasks.phases import segment_phases
    from tracking.frames import encode_frames

    session = pipeline.camera_session(video, result, labels)
    images = encode_frames(video, result.camera.t, image_stride) if image_stride else None
    camera = None if calibration is None else pipeline.camera_model(calibration,
                                                                     result.image_size)
    segmentation = segment_phases(session) if result.frames else None
    write_results(session, target, segmentation=segmentation,
                  recognition=classified.recognition if classified else None,
                  images=images, camera_model=camera)


def _outputs(videos: tuple[Path, ...], out: Path | None, suffixes: tuple[str, ...],
             option: str) -> list[Path | None]:
    """Where each video's ``-o`` / ``--annotate`` output goes: the rule of
    ``import`` (:func:`prehension._cli_files.output_targets`), named after the
    video's stem."""
    if out is None:
        return [None] * len(videos)
    return list(output_targets(out, [video.stem for video in videos], len(videos) == 1,
                               videos, suffixes=suffixes, option=option))


def _track_one(source: Source, job: _TrackJob) -> _Tracked:
    """Track one video and classify it with ``--model`` (a task of ``track``)."""
    from prehension import pipeline

    label = f"Tracking {Path(source.name).name}"
    with (progress_callback(label) if job.frame_progress else nullcontext()) as advance:
        result = pipeline.track(source.path, object_image=job.object_image, skin=job.skin,
                                hand=job.hand, progress=advance)
    classified = None
    if job.model is not None:
        session = pipeline.camera_session(source.path, result)
        classified = pipeline.classify(job.model, session, name=source.name)
    return _Tracked(result, classified)


def _track_lines(video: Path, tracked: _Tracked, as_json: bool,
                 written: tuple[Path | None, ...]) -> list[str]:
    """What ``track`` prints for one video: its JSON line, or its text lines."""
    result, classified = tracked.result, tracked.classified
    if as_json:
        payload = {"input": str(video), **result.to_dict()}
        if classified is not None:
            payload["classification"] = classified.to_dict()
        return [json_line(payload)]
    lines = []
    if classified is not None:
        r = classified.recognition
        lines.append(f"{video}: {r.target} = {r.label} ({100 * r.confidence:.1f} %)")
    lost = sum(f.lost for f in result.frames)
    grasp = "no grasp found" if result.grasp_frame is None else (
        f"grasp at frame {result.grasp_frame} "
        f"({result.frames[result.grasp_frame].t:.2f} s)")
    # the processing speed against the video's own rate: "240 fps" beside a 30 fps
    # video read as the video's rate
    lines.append(f"{video}: {len(result.frames)} frames, hand lost in {lost}, {grasp}, "
                 f"processed at {result.fps / result.video_fps:.1f}x real time")
    lines.extend(f"wrote {path}" for path in written if path is not None)
    return lines


def register(group: click.Group) -> None:
    """Add the camera commands to ``group``."""
    for command in (calibrate, track):
        group.add_command(command)
