"""Video to trajectory: the camera path of 002 from a file to per-frame tracks.

The object is located with SIFT in the first frame; then for each frame
(:class:`tracking.frame_tracker.FrameTracker`) the acting hand is told from
resting skin, tracked with CAMShift and a Holt (or Kalman) forecast, and the
object is followed (SIFT costs tens of ms a frame, so it runs again only when
needed, :mod:`tracking._object_watch`). The grasp is where the hand arrives
at the object, :func:`tasks.grasp_event.grasp_frame` over the whole track.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from itertools import chain
from typing import Any

import cv2
import numpy as np

from datasets.ffmpeg_names import ffmpeg_name
from datasets.session import CameraStream
from perception.constraints import Box, KinematicConstraints
from perception.skin import SkinModel, find_faces
from tasks.grasp_event import grasp_frame
from tracking._object_watch import Locator, ObjectWatch
from tracking.errors import VideoError
from tracking.frame_tracker import FrameTrack, FrameTracker, TrackConfig

__all__ = ["FrameTrack", "TrackConfig", "TrackResult", "camera_stream", "track_video"]



#: Smallest frame side the camera path reads, pixels: its whole-frame maps keep
#: one pixel in 4 x 4 (:class:`tracking.hand_choice.HandChoiceConfig`), and a
#: hand cannot be told from the scene in fewer than a few of them.
MIN_FRAME_PX = 32

@dataclass(frozen=True, eq=False)
class TrackResult:
    """The tracks of a whole video.

    Attributes
    ----------
    frames : tuple of FrameTrack
    grasp_frame : int or None
        The frame where the hand arrives at the object
        (:func:`tasks.grasp_event.grasp_frame`).
    fps : float
        Frames processed per second of wall time (docs/cli.md ``track --json``).
    image_size : (width, height), px
    camera : CameraStream
        The same tracks as arrays, for a :class:`datasets.session.Session`.
    video_fps : float
        The video's own frame rate, Hz.
    face_box : (x, y, w, h) or None
        The face the skin model and the constraints used.
    object_found : bool or None
        Whether the object was located in any frame (None: no object template).
    """

    frames: tuple[FrameTrack, ...]
    grasp_frame: int | None
    fps: float
    image_size: tuple[int, int]
    camera: CameraStream
    video_fps: float = 30.0
    face_box: Box | None = None
    object_found: bool | None = None

    @property
    def grasp_from(self) -> str | None:
        """What the grasp was seen from: ``"object"`` (the hand arriving at
        it, or it starting to move), ``"hand"`` (the object was never
        located: where the hand stops on its reach), or None (no grasp)."""
        if self.grasp_frame is None:
            return None
        return "object" if self.object_found else "hand"

    def to_dict(self) -> dict[str, Any]:
        """The ``track --json`` object of docs/cli.md."""
        return {
            "frames": [f.to_dict() for f in self.frames],
            "grasp_frame": self.grasp_frame,
            "grasp_from": self.grasp_from,
            "fps": round(self.fps, 2),
        }

    def __repr__(self) -> str:
        lost = sum(f.lost for f in self.frames)
        return (f"TrackResult({len(self.frames)} frames, {lost} lost, "
                f"grasp_frame={self.grasp_frame}, processed at {self.fps:.0f} frames/s)")


def track_video(
    path: str | os.PathLike[str],
    *,
    template_bgr: np.ndarray | None = None,
    skin: SkinModel | None = None,
    constraints: KinematicConstraints | None = None,
    config: TrackConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
    locator: Locator | None = None,
) -> TrackResult:
    """Track the hand and the object through a video (002 camera path).

    Parameters
    ----------
    path : path-like
        A video file OpenCV can decode.
    template_bgr : ndarray, shape (h, w, 3), uint8, optional
        Image of the object (``--object IMAGE``); without it (and without
        ``locator``) no object is tracked and there is no grasp frame.
    skin : SkinModel, optional
        A fitted skin model; learned from the faces of the first frames when None.
    constraints : KinematicConstraints, optional
        Face/hand priors; :meth:`KinematicConstraints.default` when None.
    config : TrackConfig, optional
        ``TrackConfig()`` when None.
    progress : callable(frame_index, total), optional
        Called after every frame (``total`` is 0 when the container does not say).
    locator : object with ``locate(frame, roi=None)``, optional
        Object locator to use instead of ``perception.sift.ObjectLocator(template_bgr)``.

    Returns
    -------
    TrackResult

    Raises
    ------
    VideoError
        The file cannot be opened or holds no frames.
    NoFaceFound
        ``skin`` is None and no face is found in the first frames.
    """
    config = config if config is not None else TrackConfig()
    source = str(path)
    if not os.path.isfile(source):
        raise VideoError(source, "an existing video file")
    # one decoding thread: _read_ahead's thread is the one that overlaps
    # decoding with tracking; FFmpeg's own frame threads would only contend
    capture = cv2.VideoCapture(ffmpeg_name(source), cv2.CAP_ANY, [cv2.CAP_PROP_N_THREADS, 1])
    if not capture.isOpened():
        raise VideoError(source, "a video OpenCV can decode")
    started = time.perf_counter()
    try:
        total = max(int(capture.get(cv2.CAP_PROP_FRAME_COUNT)), 0)
        video_fps = float(capture.get(cv2.CAP_PROP_FPS)) or 30.0
        first: list[np.ndarray] = []
        while len(first) < config.skin.face_frames:
            ok, frame = capture.read()
            if not ok:
                break
            first.append(frame)
        if not first:
            raise VideoError(source, "at least one decodable frame")
        height, width = first[0].shape[:2]
        if min(width, height) < MIN_FRAME_PX:
            raise VideoError(source, f"frames of at least {MIN_FRAME_PX} x {MIN_FRAME_PX} "
                             f"pixels, found {width} x {height}")
        if _grayscale(first):
            raise VideoError(source, "a colour video (the hand is found by its skin colour), "
                             "found grayscale frames")
        frame_size = (width, height)
        constraints = constraints if constraints is not None else KinematicConstraints.default()
        # faces are searched only where the prior allows one: the cascade spends
        # most of its time on the textured table otherwise (3-4x the cost)
        face_region = constraints.face_search_region(frame_size)
        if skin is None:
            skin = SkinModel(config.skin).fit_faces(
                first, source=source, accept=constraints.plausible_face, region=face_region
            )
            faces = skin.face_boxes_
        else:
            faces = [f for f in find_faces(first[0], config.skin, face_region)
                     if constraints.plausible_face(f, frame_size)][:1]
        face: Box | None = None
        if faces:
            x, y, w, h = (int(v) for v in np.median(np.asarray(faces), axis=0))
            face = (x, y, w, h)
        if locator is None and template_bgr is not None:
            from perception.sift import ObjectLocator

            locator = ObjectLocator(template_bgr)
        watch = None if locator is None else ObjectWatch(locator, frame_size, face=face)
        loop = FrameTracker(config, skin, constraints, face, frame_size, video_fps, source,
                            watch, background=first[0])
        # a second thread only where OpenCV may use more than one: not in a
        # --jobs worker, which has one core of its own (prehension.parallel)
        with _read_ahead(capture, enabled=cv2.getNumThreads() > 1) as rest:
            for index, frame in enumerate(chain(first, rest)):
                loop.track(index, frame)
                if progress is not None:
                    progress(index, total)
    finally:
        capture.release()
    tracks = loop.finish()
    camera = camera_stream(tracks, frame_size)
    grasp = None
    if watch is not None:
        # one grasp rule for live and stored tracks (tasks.grasp_event)
        grasp = grasp_frame(camera.center, camera.box, camera.object_corners, config.grasp)
    elapsed = time.perf_counter() - started
    return TrackResult(
        frames=tuple(tracks),
        grasp_frame=grasp,
        fps=len(tracks) / elapsed if elapsed > 0 else 0.0,
        image_size=frame_size,
        camera=camera,
        video_fps=video_fps,
        face_box=face,
        object_found=None if watch is None else watch.found_ever,
    )


class _read_ahead:  # noqa: N801 - used as a context manager, like open()
    """The video's frames decoded by a second thread while the first tracks.

    ``capture.read()`` releases the GIL, so on a machine with a free core
    decoding (a third of ``track``'s time on the 16 s video) overlaps the
    tracking; ``benchmarks/bench_track.py process`` measures what it pays
    (benchmarks/RESULTS.md). At most ``depth`` frames wait; leaving the block
    early (an error) stops the thread before the capture is released; an
    error in decoding is raised in the caller, as it is without the thread.
    Not ``enabled``: the frames are read in the caller's thread.
    """

    def __init__(self, capture: cv2.VideoCapture, depth: int = 4, enabled: bool = True) -> None:
        self._capture, self._enabled = capture, enabled
        self._frames: queue.Queue[np.ndarray | None] = queue.Queue(depth)
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._decode, name="prehension-decode",
                                        daemon=True)

    def _put(self, item: np.ndarray | None) -> bool:
        """Queue ``item`` unless the reader left the block first."""
        while not self._stop.is_set():
            try:
                self._frames.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _decode(self) -> None:
        try:
            while (got := self._capture.read())[0] and self._put(got[1]):
                pass
        except BaseException as error:  # noqa: BLE001 - re-raised in the caller
            self._error = error
        finally:
            self._put(None)  # the end, also when decoding failed

    def _iterate(self) -> Iterator[np.ndarray]:
        while (frame := self._frames.get()) is not None:
            yield frame
        if self._error is not None:
            raise self._error

    def _read(self) -> Iterator[np.ndarray]:
        while (got := self._capture.read())[0]:
            yield got[1]

    def __enter__(self) -> Iterator[np.ndarray]:
        if not self._enabled:
            return self._read()
        self._thread.start()
        return self._iterate()

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()


def camera_stream(tracks: list[FrameTrack], image_size: tuple[int, int]) -> CameraStream:
    """The tracks as a :class:`datasets.session.CameraStream` (NaN where missing)."""
    n = len(tracks)
    nan2 = np.full((n, 2), np.nan)
    center, predicted, obj = nan2.copy(), nan2.copy(), nan2.copy()
    box = np.full((n, 4), np.nan)
    corners = np.full((n, 4, 2), np.nan)
    for i, f in enumerate(tracks):
        predicted[i] = f.predicted
        if f.hand is not None and f.hand_center is not None:
            center[i], box[i] = f.hand_center, f.hand
        if f.object is not None:
            obj[i] = f.object
        if f.object_corners is not None:
            corners[i] = f.object_corners
    return CameraStream(
        t=np.array([f.t for f in tracks], dtype=np.float64),
        center=center,
        box=box,
        predicted=predicted,
        lost=np.array([f.lost for f in tracks], dtype=bool),
        object_center=obj,
        object_corners=corners,
        object_inliers=np.array([f.object_inliers for f in tracks], dtype=np.int64),
        image_size=image_size,
    )


#: Largest spread between a pixel's channels in a grayscale video: it decodes
#: as BGR with B = G = R up to the codec's rounding (a grey wall through mp4v
#: reads 86, 89, 87). Skin needs far more: saturation 60 of 255 at value 32 is
#: a spread of 8 (:class:`perception.skin.SkinConfig`).
GRAY_SPREAD = 6


def _grayscale(frames: list[np.ndarray]) -> bool:
    """Whether no frame has a pixel with colour enough to be skin."""
    for frame in frames:
        if frame.ndim != 3 or frame.shape[2] < 3:
            continue
        spread = cv2.subtract(frame.max(axis=2), frame.min(axis=2))
        if int(spread.max()) > GRAY_SPREAD:
            return False
    return True
