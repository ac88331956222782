"""Draw the tracks on the video: hand window, forecast, object outline, phase, posteriors.

The overlay: the tracks (hand window, its centre, the Holt forecast, the
object outline), an information panel (frame, time, the current action phase
on every frame, the grasp), a legend of the marks, and, with a
classification, one probability bar per class with the most probable one
highlighted and the decision threshold marked. Text sits on a dark
background so that it reads on any scene.

The video is H.264 (``yuv420p``, ``+faststart``) in ``.mp4``, which
browsers, notebooks and editors play, when PyAV is installed (the optional
extra ``prehension[video]``; its wheels ship FFmpeg with libx264). Without
it, OpenCV writes MPEG-4 part 2 (``mp4v``), which desktop players read but
browsers do not; :func:`write_annotated` says which it wrote.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from datasets.ffmpeg_names import ffmpeg_name
from datasets.output import atomic_path
from datasets.session import Phase
from tracking.errors import VideoError
from tracking.video import FrameTrack, TrackResult

#: Codec names :func:`write_annotated` returns.
H264, MP4V = "h264", "mp4v"

BGR = tuple[int, int, int]


@dataclass(frozen=True)
class AnnotateStyle:
    """Colours (BGR), sizes and encoding of the overlay.

    Attributes
    ----------
    hand_bgr, lost_bgr, predicted_bgr, object_bgr, text_bgr : tuple of int
    panel_bgr : tuple of int, background of the text panels
    panel_alpha : float, opacity of the panels (0 transparent, 1 opaque)
    winner_bgr, bar_bgr : tuple of int, the most probable class's bar and the others'
    line_px : int, line thickness
    font_scale : float, OpenCV Hershey font scale
    bar_px : int, length of a probability bar at p = 1
    threshold : float, the decision threshold marked on the bars (docs/cli.md)
    crf : int, H.264 constant rate factor (lower: better and larger)
    """

    hand_bgr: BGR = (0, 220, 0)
    lost_bgr: BGR = (40, 40, 235)
    predicted_bgr: BGR = (230, 0, 230)
    object_bgr: BGR = (0, 220, 230)
    text_bgr: BGR = (255, 255, 255)
    panel_bgr: BGR = (25, 25, 25)
    panel_alpha: float = 0.65
    winner_bgr: BGR = (0, 200, 255)
    bar_bgr: BGR = (150, 150, 150)
    line_px: int = 2
    font_scale: float = 0.5
    bar_px: int = 110
    threshold: float = 0.7
    crf: int = 23


_FONT = cv2.FONT_HERSHEY_SIMPLEX
_PAD = 6


def phase_at(phases: Sequence[Phase], t: float) -> str | None:
    """The phase under way at ``t``: the last one started by then (so the
    last frame, at the end of the last phase, still has one); None before the first."""
    current = None
    for phase in sorted(phases, key=lambda p: p.start):
        if phase.start <= t:
            current = phase.name
    return current


def _probabilities_at(
    steps: Sequence[tuple[float, Mapping[str, float]]], t: float
) -> Mapping[str, float] | None:
    current = None
    for start, probabilities in steps:
        if start <= t:
            current = probabilities
    return current


def write_annotated(
    video_path: str | os.PathLike[str],
    result: TrackResult,
    out_path: str | os.PathLike[str],
    *,
    phases: Sequence[Phase] | None = None,
    probabilities: Sequence[tuple[float, Mapping[str, float]]] | None = None,
    style: AnnotateStyle = AnnotateStyle(),
) -> str:
    """Write ``video_path`` with ``result`` drawn on it to ``out_path`` (atomically).

    Parameters
    ----------
    video_path : path-like
        The video that was tracked.
    result : TrackResult
        Its tracks (frame ``i`` of the result is drawn on frame ``i``).
    out_path : path-like
        The annotated video (``.mp4``); written under a temporary name in the
        same folder and renamed, so a failure leaves nothing behind.
    phases : sequence of Phase, optional
        Action phases (seconds); the current one is written on every frame.
    probabilities : sequence of (t_start, {class: p}), optional
        Posteriors, each shown from ``t_start`` (s) on, as bars.
    style : AnnotateStyle

    Returns
    -------
    str
        ``"h264"``, or ``"mp4v"`` when no H.264 encoder is available.

    Raises
    ------
    VideoError
        The input cannot be read, or the output cannot be written.
    """
    source = str(video_path)
    capture = cv2.VideoCapture(ffmpeg_name(source))
    if not capture.isOpened():
        raise VideoError(source, "a video OpenCV can decode")
    target = Path(out_path)
    sink: _Sink | None = None
    try:
        with atomic_path(target) as tmp:
            sink = _open_sink(str(tmp), target, result.video_fps, result.image_size, style)
            written = _draw_frames(capture, sink, result, phases, probabilities, style)
            sink.close()
            _check_written(target, tmp, written)
            return sink.codec
    except BaseException:
        if sink is not None:
            sink.abort()
        raise
    finally:
        capture.release()


def _draw_frames(capture: cv2.VideoCapture, sink: _Sink, result: TrackResult,
                 phases: Sequence[Phase] | None,
                 probabilities: Sequence[tuple[float, Mapping[str, float]]] | None,
                 style: AnnotateStyle) -> int:
    """Every frame of ``capture`` with its overlay into ``sink``; returns how many."""
    written = 0
    for track in result.frames:
        ok, frame = capture.read()
        if not ok:
            break
        _draw(frame, track, style)
        lines = [f"frame {track.frame}  t = {track.t:.2f} s"]
        phase = phase_at(phases or (), track.t)
        if phase:
            lines.append(f"phase: {phase}")
        if result.grasp_frame is not None and track.frame >= result.grasp_frame:
            lines.append(f"grasp at frame {result.grasp_frame}")
        if track.hand is None:
            lines.append("hand lost")
        _text_panel(frame, lines, (8, 8), style)
        _legend(frame, style)
        probs = _probabilities_at(probabilities or (), track.t)
        if probs:
            _bars(frame, probs, style)
        sink.write(frame)
        written += 1
    return written


def _check_written(target: Path, tmp: Path, frames: int) -> None:
    """OpenCV's writer reports no error (a full disk leaves a truncated file):
    read the file back and count its frames."""
    capture = cv2.VideoCapture(ffmpeg_name(tmp))
    try:
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
    finally:
        capture.release()
    if count != frames:
        raise VideoError(target, f"a complete video of {frames} frames (the disk may be "
                                 f"full); it reads back {count}, nothing was written")


# -- encoding -------------------------------------------------------------------------
class _Sink:
    """Frames (BGR) into a video file with one codec."""

    codec: str

    def write(self, frame: np.ndarray) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


class _PyAvSink(_Sink):
    """H.264 through PyAV: yuv420p (even sizes: the frame is padded), faststart."""

    codec = H264

    def __init__(self, path: str, fps: float, size: tuple[int, int], crf: int) -> None:
        import av

        self._container = av.open(ffmpeg_name(path), mode="w", format="mp4",
                                  options={"movflags": "+faststart"})
        rate = Fraction(fps).limit_denominator(1001) if fps > 0 else Fraction(30)
        self._stream = self._container.add_stream("libx264", rate=rate)
        width, height = size
        self._pad = (width % 2, height % 2)
        self._stream.width, self._stream.height = width + self._pad[0], height + self._pad[1]
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": "veryfast"}
        self._av = av

    def write(self, frame: np.ndarray) -> None:
        if any(self._pad):
            frame = cv2.copyMakeBorder(frame, 0, self._pad[1], 0, self._pad[0],
                                       cv2.BORDER_REPLICATE)
        picture = self._av.VideoFrame.from_ndarray(frame, format="bgr24")
        for packet in self._stream.encode(picture):
            self._container.mux(packet)

    def close(self) -> None:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()

    def abort(self) -> None:
        with contextlib.suppress(Exception):
            self._container.close()


class _OpenCvSink(_Sink):
    """MPEG-4 part 2 through OpenCV's FFmpeg (no H.264 encoder in its wheels)."""

    codec = MP4V

    def __init__(self, path: str, target: Path, fps: float, size: tuple[int, int]) -> None:
        self._writer = cv2.VideoWriter(ffmpeg_name(path), cv2.VideoWriter.fourcc(*MP4V), fps, size)
        if not self._writer.isOpened():
            self._writer.release()
            raise VideoError(target, f"a path OpenCV can write {MP4V!r} video to")

    def write(self, frame: np.ndarray) -> None:
        self._writer.write(frame)

    def close(self) -> None:
        self._writer.release()


def h264_available() -> bool:
    """Whether PyAV with an H.264 encoder (libx264) is installed."""
    try:
        import av
    except ImportError:
        return False
    try:
        av.codec.Codec("libx264", "w")
    except Exception:  # PyAV raises its own error types for an unknown codec
        return False
    return True


def _open_sink(path: str, target: Path, fps: float, size: tuple[int, int],
               style: AnnotateStyle) -> _Sink:
    if h264_available():
        try:
            return _PyAvSink(path, fps, size, style.crf)
        except OSError as exc:
            raise VideoError(target, f"a path PyAV can write H.264 video to ({exc})") from None
    return _OpenCvSink(path, target, fps, size)


# -- drawing --------------------------------------------------------------------------
def _blend_box(frame: np.ndarray, x0: int, y0: int, x1: int, y1: int,
               style: AnnotateStyle) -> None:
    """Darken ``frame[y0:y1, x0:x1]`` towards the panel colour."""
    h, w = frame.shape[:2]
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 <= x0 or y1 <= y0:
        return
    roi = frame[y0:y1, x0:x1]
    panel = np.empty_like(roi)
    panel[:] = style.panel_bgr
    cv2.addWeighted(panel, style.panel_alpha, roi, 1 - style.panel_alpha, 0, dst=roi)


def _line_height(style: AnnotateStyle) -> int:
    (_, h), base = cv2.getTextSize("Ag", _FONT, style.font_scale, 1)
    return h + base + 4


def _text_panel(frame: np.ndarray, lines: Sequence[str], corner: tuple[int, int],
                style: AnnotateStyle) -> None:
    """Lines of text on a dark panel, top-left corner at ``corner``."""
    step = _line_height(style)
    width = max(cv2.getTextSize(t, _FONT, style.font_scale, 1)[0][0] for t in lines)
    x, y = corner
    _blend_box(frame, x, y, x + width + 2 * _PAD, y + step * len(lines) + _PAD, style)
    for i, text in enumerate(lines):
        cv2.putText(frame, text, (x + _PAD, y + step * (i + 1)), _FONT, style.font_scale,
                    style.text_bgr, 1, cv2.LINE_AA)


def _legend(frame: np.ndarray, style: AnnotateStyle) -> None:
    """What the marks mean, bottom left."""
    entries = [("hand window", style.hand_bgr, "box"), ("forecast", style.predicted_bgr, "cross"),
               ("object", style.object_bgr, "box")]
    step = _line_height(style)
    width = max(cv2.getTextSize(t, _FONT, style.font_scale, 1)[0][0] for t, _, _ in entries)
    h = frame.shape[0]
    x0, y0 = 8, h - 8 - step * len(entries) - _PAD
    _blend_box(frame, x0, y0, x0 + width + 3 * _PAD + 16, h - 8, style)
    for i, (text, color, mark) in enumerate(entries):
        cy = y0 + step * i + step // 2 + _PAD // 2
        cx = x0 + _PAD + 8
        if mark == "box":
            cv2.rectangle(frame, (cx - 7, cy - 5), (cx + 7, cy + 5), color, style.line_px)
        else:
            cv2.drawMarker(frame, (cx, cy), color, cv2.MARKER_CROSS, 12, style.line_px)
        cv2.putText(frame, text, (cx + 14, cy + step // 3), _FONT, style.font_scale,
                    style.text_bgr, 1, cv2.LINE_AA)


def _bars(frame: np.ndarray, probabilities: Mapping[str, float], style: AnnotateStyle) -> None:
    """One bar per class, top right; the most probable one highlighted, the threshold
    marked."""
    names = list(probabilities)
    top = max(probabilities.values())
    # the most probable class, highlighted only when it leads (not in a tie)
    leaders = [n for n in names if probabilities[n] == top]
    winner = leaders[0] if len(leaders) == 1 else None
    step = _line_height(style) + 4
    label_w = max(cv2.getTextSize(n, _FONT, style.font_scale, 1)[0][0] for n in names)
    value_w = cv2.getTextSize("0.00", _FONT, style.font_scale, 1)[0][0]
    width = label_w + style.bar_px + value_w + 4 * _PAD
    w = frame.shape[1]
    x0, y0 = w - 8 - width, 8
    _blend_box(frame, x0, y0, w - 8, y0 + step * len(names) + _PAD, style)
    for i, name in enumerate(names):
        p = float(probabilities[name])
        top = y0 + _PAD + step * i
        base = top + step - 6
        best = name == winner
        color = style.winner_bgr if best else style.bar_bgr
        thickness = 2 if best else 1
        cv2.putText(frame, name, (x0 + _PAD, base), _FONT, style.font_scale,
                    style.winner_bgr if best else style.text_bgr, thickness, cv2.LINE_AA)
        bx = x0 + 2 * _PAD + label_w
        cv2.rectangle(frame, (bx, top + 3), (bx + style.bar_px, base), (70, 70, 70), -1)
        cv2.rectangle(frame, (bx, top + 3), (bx + int(round(style.bar_px * p)), base), color, -1)
        mark = bx + int(round(style.bar_px * style.threshold))
        cv2.line(frame, (mark, top), (mark, base + 2), style.text_bgr, 1)
        cv2.putText(frame, f"{p:.2f}", (bx + style.bar_px + _PAD, base), _FONT,
                    style.font_scale, color if best else style.text_bgr, thickness, cv2.LINE_AA)


def _draw(frame: np.ndarray, track: FrameTrack, style: AnnotateStyle) -> None:
    if track.object_corners is not None:
        outline = np.round(track.object_corners).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(frame, [outline], True, style.object_bgr, style.line_px)
    px, py = (int(round(v)) for v in track.predicted)
    cv2.drawMarker(frame, (px, py), style.predicted_bgr, cv2.MARKER_CROSS, 14, style.line_px)
    if track.hand is not None:
        x, y, w, h = track.hand
        cv2.rectangle(frame, (x, y), (x + w, y + h), style.hand_bgr, style.line_px)
        if track.hand_center is not None:
            cx, cy = (int(round(v)) for v in track.hand_center)
            cv2.circle(frame, (cx, cy), 4, style.hand_bgr, -1)
    else:
        cv2.drawMarker(frame, (px, py), style.lost_bgr, cv2.MARKER_TILTED_CROSS, 18,
                       style.line_px)

