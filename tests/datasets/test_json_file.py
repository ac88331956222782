"""datasets.json_file: the one reader and writer of the versioned JSON files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from datasets.errors import DatasetError
from datasets.json_file import read_json, write_json


def read(path):
    return read_json(path, what="thing file", file_format="prehension.thing", version=2,
                     error=DatasetError)


def test_round_trip_and_nothing_written_for_a_bad_value(tmp_path):
    path = tmp_path / "sub" / "t.json"
    document = {"format": "prehension.thing", "version": 2, "values": np.arange(3)}
    write_json(path, document, default=lambda value: value.tolist())
    assert read(path) == {"format": "prehension.thing", "version": 2, "values": [0, 1, 2]}
    assert path.read_text().endswith("}\n")
    with pytest.raises(ValueError, match="JSON compliant"):
        write_json(tmp_path / "nan.json", {"x": math.nan})
    with pytest.raises(TypeError):
        write_json(tmp_path / "obj.json", {"x": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"{not json", r"t.json:1: expected a JSON thing file \(Expecting"),
        (b"\xff\xfe\x00", r"t.json: expected a JSON thing file, found binary data"),
        (b"[1]", r"t.json: expected a JSON object at the top level"),
        (b'{"format": "prehension.thing", "version": 1, "x": NaN}',
         r"t.json: expected finite numbers, found NaN"),
        (b'{"format": "other", "version": 1}',
         r"t.json: field 'format': expected 'prehension.thing', found 'other'"),
        (b'{"format": "prehension.thing", "version": true}',
         r"t.json: field 'version': expected a positive integer, found True"),
        (b'{"format": "prehension.thing", "version": 3}',
         r"t.json: thing file version 3 is newer than this program reads \(up to 2\)"),
    ],
)
def test_every_damage_is_one_line_naming_the_file(tmp_path, content, message):
    path = tmp_path / "t.json"
    path.write_bytes(content)
    with pytest.raises(DatasetError, match=message):
        read(path)


def test_a_missing_file_names_it(tmp_path):
    with pytest.raises(DatasetError, match=r"gone.json: cannot read thing file \(No such file"):
        read(tmp_path / "gone.json")
