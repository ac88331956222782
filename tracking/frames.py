"""The video's frames as images for the session file (``track -o``: ``/camera/image``).

Every ``stride``-th frame is encoded as JPEG, stamped with the time the
tracker gave that frame, so that Foxglove's Image panel shows the picture
under the ``/camera/annotations`` drawn for it.
"""

from __future__ import annotations

import os

import numpy as np

from datasets.derived import CameraFrames
from datasets.ffmpeg_names import ffmpeg_name
from tracking.errors import VideoError

#: Default stride: every 3rd frame (10 images a second of a 30 fps video).
DEFAULT_STRIDE = 3
#: JPEG quality (OpenCV's 0-100 scale).
JPEG_QUALITY = 80


def encode_frames(video_path: str | os.PathLike[str], times: np.ndarray,
                  stride: int = DEFAULT_STRIDE) -> CameraFrames:
    """JPEG images of every ``stride``-th frame of a video.

    Parameters
    ----------
    video_path : path-like
    times : ndarray, shape (n,), seconds
        The time of each tracked frame (``TrackResult.camera.t``); frames
        beyond ``n`` are not read.
    stride : int, >= 1

    Returns
    -------
    CameraFrames

    Raises
    ------
    VideoError
        The video cannot be read.
    ValueError
        ``stride`` below 1.
    """
    import cv2  # here, not at import: the CLI reads DEFAULT_STRIDE at start-up

    if stride < 1:
        raise ValueError(f"stride: expected at least 1, got {stride}")
    source = str(video_path)
    capture = cv2.VideoCapture(ffmpeg_name(source))
    if not capture.isOpened():
        raise VideoError(source, "a video OpenCV can decode")
    kept_t: list[float] = []
    data: list[bytes] = []
    try:
        for index in range(len(times)):
            if index % stride:
                if not capture.grab():
                    break
                continue
            ok, frame = capture.read()
            if not ok:
                break
            ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if not ok:
                raise VideoError(source, "frames OpenCV can encode as JPEG")
            kept_t.append(float(times[index]))
            data.append(jpeg.tobytes())
    finally:
        capture.release()
    return CameraFrames(np.asarray(kept_t), data, "jpeg", stride)
