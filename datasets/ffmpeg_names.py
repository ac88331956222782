"""File names FFmpeg can take, through OpenCV's video I/O or PyAV.

``cv2.VideoCapture`` and ``cv2.VideoWriter`` (and PyAV's ``av.open``) take a
``str`` and pass it to FFmpeg as UTF-8. A file name that is not UTF-8
(Latin-1 bytes from an old camera or share: Python holds them as surrogate
escapes, PEP 383) cannot be encoded so, and OpenCV then ends the process
with a segmentation fault. :func:`ffmpeg_name` gives such a file a UTF-8
name: a symbolic link to it in a temporary folder of this process, removed
when the process ends.
"""

from __future__ import annotations

import itertools
import os
import tempfile
from pathlib import Path

__all__ = ["ffmpeg_name"]

#: This process's folder of links, made on first need (None before).
_links: tempfile.TemporaryDirectory[str] | None = None
_count = itertools.count()


def ffmpeg_name(path: str | os.PathLike[str]) -> str:
    """``path`` as a string FFmpeg's readers and writers can open.

    The path itself when it encodes as UTF-8; otherwise a link to its absolute
    path (which need not exist yet: a writer creates the file through it),
    named ``video-N`` with the same suffix so that FFmpeg picks the same
    container.
    """
    global _links
    name = os.fspath(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        pass
    else:
        return name
    if _links is None:
        _links = tempfile.TemporaryDirectory(prefix="prehension-names-")
    suffix = os.fsencode(Path(name).suffix).decode("ascii", "replace").replace("\ufffd", "")
    link = Path(_links.name) / f"video-{next(_count)}{suffix}"
    os.symlink(os.path.abspath(name), link)
    return str(link)
