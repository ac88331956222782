"""The versioned JSON model file: round trip, atomic writes, the digest, every rejection path."""

import json

import numpy as np
import pytest

from fusion.errors import ModelMismatchError
from fusion.model_file import (
    MODEL_FORMAT,
    MODEL_VERSION,
    content_digest,
    load_model,
    save_model,
)
from fusion.tables import LearningTable


def test_round_trip_with_arrays(tmp_path):
    rng = np.random.default_rng(21)
    counts = rng.integers(0, 5, size=(6, 5, 9)).astype(float)
    labels = ["pick-and-place", "pick-and-lift"] * 3
    table = LearningTable().fit(counts, labels)
    weights = np.array([0.61, 0.39])
    path = tmp_path / "m.json"
    save_model(
        path,
        {
            "target": "task",
            "classes": list(table.classes_),
            "weights": weights,
            "n": np.int64(6),
            "table": table.to_dict(),
        },
    )
    model = load_model(path)
    assert model["format"] == MODEL_FORMAT and model["version"] == MODEL_VERSION
    assert model["n"] == 6 and model["weights"] == [0.61, 0.39]  # arrays as lists
    np.testing.assert_allclose(model["weights"], weights)
    assert model["digest"] == content_digest({k: v for k, v in model.items()
                                              if k not in ("format", "version", "digest")})
    again = LearningTable.from_dict(model["table"], str(path))
    np.testing.assert_allclose(again.tables_, table.tables_)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_an_edited_file_no_longer_matches_its_digest(tmp_path):
    path = tmp_path / "m.json"
    save_model(path, {"target": "task", "threshold": 0.7})
    text = path.read_text()
    load_model(path)
    # the same content laid out differently still matches: the digest is of the content
    path.write_text(json.dumps(json.loads(text)))
    load_model(path)
    for edited in (text.replace("0.7", "0.75"), text.replace("0.7", '"0.7"'),
                   text.replace('"task"', '"grasp"'), text.replace("0.7", "NaN")):
        path.write_text(edited)
        with pytest.raises(ModelMismatchError, match=r"^.*m\.json: (field 'digest'|expected "
                                                     r"finite numbers)"):
            load_model(path)


def test_bad_payload_leaves_nothing(tmp_path):
    path = tmp_path / "m.json"
    with pytest.raises(TypeError, match="cannot store a object"):
        save_model(path, {"target": object()})
    with pytest.raises(ModelMismatchError, match="reserved key 'version'"):
        save_model(path, {"version": 3})
    assert list(tmp_path.iterdir()) == []


def write(path, content: str):
    path.write_text(content)
    return path


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("not json {", r"m.json:1: expected a JSON model file"),
        ("[1, 2]", r"m.json: expected a JSON object"),
        (
            '{"format": "other", "version": 1}',
            r"m.json: field 'format': expected 'prehension-model'",
        ),
        ('{"format": "prehension-model"}', r"m.json: field 'version': expected a positive integer"),
        ('{"format": "prehension-model", "version": 5}', r"m.json: model file version 5 is newer"),
        ('{"format": "prehension-model", "version": 1}',
         r"m.json: model file version 1 was written by an earlier prehension; train"),
        ('{"format": "prehension-model", "version": 2}',
         r"m.json: model file version 2 was written by an earlier prehension; train"),
        ('{"format": "prehension-model", "version": 3}',
         r"m.json: model file version 3 was written by an earlier prehension; train"),
        ('{"format": "prehension-model", "version": 4}', r"m.json: field 'digest'"),
    ],
)
def test_load_rejects(tmp_path, content, message):
    path = write(tmp_path / "m.json", content)
    with pytest.raises(ModelMismatchError, match=message) as caught:
        load_model(path)
    assert caught.value.path == str(path)


def test_load_missing_and_binary_files(tmp_path):
    with pytest.raises(ModelMismatchError, match="cannot read model file"):
        load_model(tmp_path / "absent.json")
    binary = tmp_path / "b.json"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(ModelMismatchError, match="binary data"):
        load_model(binary)


def test_nan_is_refused_before_writing(tmp_path):
    with pytest.raises(ValueError, match="not JSON compliant"):
        save_model(tmp_path / "m.json", {"weights": np.array([np.nan, 1.0])})
    assert list(tmp_path.iterdir()) == []
