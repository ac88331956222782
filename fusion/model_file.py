"""The versioned JSON model file.

A model file is one JSON object::

    {"format": "prehension-model", "version": 3, "digest": "sha256:...", ...payload...}

The payload is whatever the trainer stores (configuration, learning tables,
fusion weights, the grasp types' glove prototypes); numpy arrays inside it are
written as nested lists. Writing is atomic, so a failed
save never leaves half a file; reading checks the format and the version (both
through :mod:`datasets.json_file`, the reader and writer of every versioned
JSON file), then the digest, and raises :class:`ModelMismatchError` naming the
file and what was expected.

``digest`` is the SHA-256 of the payload's canonical JSON (keys sorted, no
spaces; :func:`content_digest`): a file changed after it was written - by
hand, by a tool, by a bad disk - no longer matches it and is refused. The
payload's readers then check every field (:class:`datasets.fields.Fields`:
type, range, shape, agreement between fields), so that a file written by a bug
or edited with its digest recomputed is refused in one line too.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from datasets.json_file import read_json, write_json
from fusion.errors import ModelMismatchError

MODEL_FORMAT = "prehension-model"
"""Value of the ``format`` key of every model file."""

MODEL_VERSION = 4
"""Version this program writes, and the only one it reads: 1 had no digest, 2
neither the class counts the posterior is shrunk by nor the logistic state
model, which every later recogniser carries or says it left out, 3 not the
extent the training recordings had reached by each elapsed time (the input
check of smaller inputs, ``prehension.domain``)."""

DIGEST_KEY = "digest"
"""The header key holding the payload's content digest."""

_HEADER_KEYS = ("format", "version", DIGEST_KEY)


def _to_json(value: Any) -> Any:
    # json.dump calls this for objects it cannot serialise itself.
    if isinstance(value, np.ndarray):
        return value.tolist() if value.ndim else [value.item()]
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot store a {type(value).__name__} in a model file")


def content_digest(payload: Mapping[str, Any]) -> str:
    """``"sha256:<hex>"`` of the payload's canonical JSON (sorted keys, no spaces).

    numpy arrays and scalars are written as the lists and numbers they are
    saved as, so the digest of what is written equals the digest of what is
    read back (JSON writes every float so that it reads back exactly).

    Raises
    ------
    TypeError, ValueError
        As :func:`json.dumps`: a value JSON cannot hold, NaN or infinity.
    """
    text = json.dumps(payload, default=_to_json, sort_keys=True, separators=(",", ":"),
                      allow_nan=False)
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def save_model(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> None:
    """Write a model file atomically.

    Parameters
    ----------
    path : path-like
        Destination; its folder is created if needed.
    payload : mapping of str to JSON-able values
        Model content. numpy arrays and scalars are converted on the way out.
        Must not use the keys ``format``, ``version`` or ``digest``.

    Raises
    ------
    ModelMismatchError
        If the payload uses a reserved key.
    TypeError
        If the payload holds a value JSON cannot represent (nothing is written).
    ValueError
        If the payload holds NaN or infinity, which JSON has no spelling for
        (nothing is written).
    """
    reserved = [key for key in _HEADER_KEYS if key in payload]
    if reserved:
        raise ModelMismatchError(
            f"{path}: payload must not use the reserved key {reserved[0]!r}", path
        )
    write_json(path, {"format": MODEL_FORMAT, "version": MODEL_VERSION,
                      DIGEST_KEY: content_digest(payload), **payload}, default=_to_json)


def load_model(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a model file and check its format, version and digest.

    Parameters
    ----------
    path : path-like
        The model file.

    Returns
    -------
    dict
        The whole document, ``format`` and ``version`` included.

    Raises
    ------
    ModelMismatchError
        If the file cannot be read, is not JSON (or holds NaN or infinity), is
        of another format or version, or its content does not match its digest.
    """
    name = str(path)
    document = read_json(path, what="model file", file_format=MODEL_FORMAT,
                         version=MODEL_VERSION,
                         error=lambda message: ModelMismatchError(message, path))
    version = document["version"]
    if version < MODEL_VERSION:
        raise ModelMismatchError(
            f"{name}: model file version {version} was written by an earlier prehension; "
            f"train the model again with this one (it reads and writes version "
            f"{MODEL_VERSION})", path)
    digest = document.get(DIGEST_KEY)
    payload = {key: value for key, value in document.items() if key not in _HEADER_KEYS}
    if not isinstance(digest, str) or content_digest(payload) != digest:
        raise ModelMismatchError(
            f"{name}: field {DIGEST_KEY!r}: the content does not match its digest (the file "
            "was changed after it was written); restore it or train the model again", path)
    return document
