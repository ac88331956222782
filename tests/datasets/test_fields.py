"""Checked reading of a stored JSON object's fields (datasets/fields.py)."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.errors import DatasetError
from datasets.fields import Fields


def fields(**data: object) -> Fields:
    return Fields(data, "m.json", "part")


def test_values_that_are_what_was_written_are_read() -> None:
    f = fields(n=3, x=0.5, flag=True, name="top", names=["a", "b"], weights={"a": 0.2},
               array=[[1, 2], [3, 4.5]], labels=[0, 1, 1], empty=None)
    assert f.integer("n", 1) == 3 and f.number("x", 0, 1) == 0.5 and f.flag("flag") is True
    assert f.text("name", ("top", "side")) == "top" and f.names("names", 2) == ("a", "b")
    assert f.numbers("weights", ["a"], 0) == {"a": 0.2} and f.is_null("empty")
    np.testing.assert_array_equal(f.array("array", (2, None), 0), [[1, 2], [3, 4.5]])
    assert f.array("labels", (3,), 0, 1, integer=True).dtype == np.int64
    assert f.sub("weights").path("a") == "part.weights.a"


@pytest.mark.parametrize(("read", "message"), [
    (lambda f: f.number("text"), r"m.json: field 'part.text': expected a number, found '0.7'"),
    (lambda f: f.number("flag"), "expected a number, found True"),
    (lambda f: f.number("x", 0, 1), r"expected a number in \[0, 1\], found -1"),
    (lambda f: f.number("zero", 0, low_open=True), "expected a number > 0, found 0"),
    (lambda f: f.integer("real"), "expected an integer, found 3.0"),
    (lambda f: f.flag("x"), "expected true or false, found -1"),
    (lambda f: f.text("null"), "expected a non-empty text, found None"),
    (lambda f: f.text("text", ("a",)), "expected one of 'a', found '0.7'"),
    (lambda f: f.names("twice"), "expected distinct names"),
    (lambda f: f.names("mixed"), r"field 'part.mixed\[1\]': expected a non-empty text, found 2"),
    (lambda f: f.array("ragged", (None, None)), "expected a rectangular array of numbers"),
    (lambda f: f.array("holes", (None,)), "expected an array of numbers, found \\[1, None\\]"),
    (lambda f: f.array("flags", (None,)), "expected an array of numbers"),
    (lambda f: f.array("ragged", (2,)), "rectangular"),
    (lambda f: f.array("ok", (3,)), "expected an array of shape 3, found 'shape \\(2,\\)'"),
    (lambda f: f.array("ok", (None,), 0, 1), r"expected numbers in \[0, 1\], found 2.0"),
    (lambda f: f.array("ok", (None,), integer=True), "expected integers"),
    (lambda f: f.numbers("weights", ["a", "b"]), "expected an object with the keys a, b"),
    (lambda f: f.sub("x"), "field 'part.x': expected an object, found -1"),
    (lambda f: f.raw("absent"), "m.json: missing field 'part.absent'"),
])
def test_anything_else_is_refused_in_one_line(read, message) -> None:  # type: ignore[no-untyped-def]
    f = fields(text="0.7", flag=True, x=-1, zero=0, real=3.0, null=None, twice=["a", "a"],
               mixed=["a", 2], ragged=[[1], [1, 2]], holes=[1, None], flags=[1.5, True],
               ok=[1.5, 2], weights={"a": 1.0})
    with pytest.raises(DatasetError, match=message) as caught:
        read(f)
    assert "\n" not in str(caught.value)
