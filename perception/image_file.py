"""Reading an image file (an object template, an image of skin) with a one-line error."""

from __future__ import annotations

import os

import cv2
import numpy as np

from perception.errors import ImageReadError


def read_image(path: str | os.PathLike[str], what: str) -> np.ndarray:
    """The colour image in ``path``.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should hold, for the message
        (``"an object template image (PNG, JPEG, ...)"``).

    Returns
    -------
    ndarray, shape (h, w, 3), uint8
        BGR, as OpenCV decodes it.

    Raises
    ------
    ImageReadError
        When the file cannot be read or does not decode as an image.
    """
    try:
        data = np.fromfile(path, np.uint8)
    except OSError as exc:
        raise ImageReadError(f"{path}: expected {what}, cannot read it ({exc.strerror})") from exc
    image = _decode(data) if data.size else None
    if image is None:
        raise ImageReadError(f"{path}: expected {what}, found undecodable data")
    return image


def _decode(data: np.ndarray) -> np.ndarray | None:
    """``cv2.imdecode`` with OpenCV's own log silenced: a damaged file is one
    line of ours, not a decoder's WARN lines before it ("PNG input buffer is
    incomplete")."""
    logging = cv2.utils.logging
    level = logging.getLogLevel()
    logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    try:
        return cv2.imdecode(data, cv2.IMREAD_COLOR)
    finally:
        logging.setLogLevel(level)
