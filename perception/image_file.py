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
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise ImageReadError(f"{path}: expected {what}, found undecodable data")
    return image
