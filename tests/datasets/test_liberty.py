"""Polhemus Liberty ASCII and binary logs: golden files, round trips, every error path."""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from datasets import _text
from datasets._liberty_binary import ITEMS
from datasets.errors import DatasetError, LogParseError, SessionFormatError
from datasets.liberty import (
    FIELD_WIDTHS,
    read_liberty_ascii,
    read_liberty_binary,
    write_liberty_ascii,
)
from datasets.rotations import canonical_quaternion, quaternion_to_matrix
from datasets.session import TrackerStream
from tests.datasets.liberty_files import suffix_stations, write_liberty_binary

INCH = 0.0254
H = np.sqrt(0.5)
ALL_ITEMS = ("frame", "timestamp", "position", "euler", "quaternion", "distortion")


def random_stream(rng: np.random.Generator, n: int = 40, stations: int = 3) -> TrackerStream:
    return TrackerStream(
        t=np.arange(n) / 240.0,
        positions=rng.uniform(-0.8, 0.8, size=(n, stations, 3)),
        orientations=canonical_quaternion(rng.normal(size=(n, stations, 4))),
        stations=tuple(f"station{i + 1}" for i in range(stations)),
    )


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    return bool(np.allclose(quaternion_to_matrix(a), quaternion_to_matrix(b), atol=atol))


# --- golden files -------------------------------------------------------------------------


def test_golden_frame_position_euler_inches_crlf_comments(test_data: Path) -> None:
    stream = read_liberty_ascii(
        test_data / "liberty" / "frame_position_euler_in.txt", stations={"1": "index"}
    )
    assert stream.stations == ("index", "station2")
    # The counter starts at 1000 and skips 1002: time follows the counter.
    np.testing.assert_allclose(stream.t, [0.0, 1 / 240, 3 / 240])
    # Polhemus (x fwd, y right, z down) inches -> session (x, -y, -z) metres.
    np.testing.assert_allclose(stream.positions[0, 0], [10 * INCH, 2.5 * INCH, -4 * INCH])
    np.testing.assert_allclose(stream.positions[2, 0], [11 * INCH, 2.5 * INCH, -4 * INCH])
    np.testing.assert_allclose(stream.positions[1, 1], [INCH, -2 * INCH, -3 * INCH])
    # Azimuth 90 about the down axis is -90 about the session's up axis.
    np.testing.assert_allclose(stream.orientations[0, 0], [H, 0, 0, -H], atol=1e-12)
    # Roll -90 about x (x is shared by both frames).
    np.testing.assert_allclose(stream.orientations[2, 0], [H, -H, 0, 0], atol=1e-12)
    # Elevation 30 about the right axis is -30 about the session's y.
    c, s = np.cos(np.radians(15)), np.sin(np.radians(15))
    np.testing.assert_allclose(stream.orientations[1, 1], [c, 0, -s, 0], atol=1e-12)
    np.testing.assert_allclose(stream.orientations[0, 1], [1, 0, 0, 0], atol=1e-12)
    assert same_rotation(stream.orientations[2, 1], np.array([0.0, 0, 0, 1]), 1e-12)


def test_golden_suffixed_stations_cm_quaternion_distortion(test_data: Path) -> None:
    stream = read_liberty_ascii(
        test_data / "liberty" / "timestamp_position_quaternion_distortion_cm.txt",
        fields=("timestamp", "position", "quaternion", "distortion"),
        units="cm",
        stations={"3": "object"},
    )
    # Tokens 01C and 03C: stations 1 and 3, ordered by number.
    assert stream.stations == ("station1", "object")
    # No frame item: time is record order / rate (the timestamp is not used).
    np.testing.assert_allclose(stream.t, [0.0, 1 / 240])
    np.testing.assert_allclose(stream.positions[0, 0], [0.01, -0.02, 0.03])
    np.testing.assert_allclose(stream.positions[1, 0], [0.015, -0.02, 0.03])
    np.testing.assert_allclose(stream.positions[1, 1], [-0.1, -0.0025, -0.5])
    np.testing.assert_allclose(stream.orientations[1, 0], [H, 0, 0, -H], atol=1e-7)
    assert same_rotation(stream.orientations[0, 1], np.array([0.0, 1, 0, 0]), 1e-12)
    assert same_rotation(stream.orientations[1, 1], np.array([0.0, 0, 1, 0]), 1e-12)


def test_golden_every_item_quaternion_wins_over_euler(test_data: Path) -> None:
    stream = read_liberty_ascii(test_data / "liberty" / "all_items_in.txt", fields=ALL_ITEMS)
    assert stream.stations == ("station1",)
    np.testing.assert_allclose(stream.t, [0.0, 2 / 240])
    np.testing.assert_allclose(stream.positions[1, 0], [INCH, -2 * INCH, -3.5 * INCH])
    # The file's euler says azimuth 45 but its quaternion is the identity.
    np.testing.assert_allclose(stream.orientations[:, 0], [[1, 0, 0, 0]] * 2, atol=1e-12)


def test_position_only_gives_identity_orientation(tmp_path: Path) -> None:
    path = tmp_path / "p.txt"
    path.write_text("1 1 2 3\n2 4 5 6\n1 1 2 3.5\n2 4 5 6\n")
    stream = read_liberty_ascii(path, fields=("position",), rate_hz=120.0)
    np.testing.assert_allclose(stream.t, [0.0, 1 / 120])
    np.testing.assert_allclose(stream.orientations[..., 0], 1.0)
    np.testing.assert_allclose(stream.positions[1, 0, 2], -3.5 * INCH)


@pytest.mark.parametrize("token", ["1", "01", "1C", "01C", "01x"])
def test_station_token_variants(tmp_path: Path, token: str) -> None:
    path = tmp_path / "s.txt"
    second = token.replace("1", "2")
    records = [
        f"{station} {frame} 1 2 3 0 0 0\n" for frame in (5, 6) for station in (token, second)
    ]
    path.write_text("".join(records))
    stream = read_liberty_ascii(path)
    assert stream.stations == ("station1", "station2")
    assert stream.samples == 2


# --- round trips ----------------------------------------------------------------------------


@pytest.mark.parametrize("units", ["in", "cm"])
@pytest.mark.parametrize(
    "fields",
    [
        ("frame", "position", "euler"),
        ("timestamp", "position", "quaternion"),
        ("position", "distortion"),
        ALL_ITEMS,
    ],
)
def test_ascii_round_trip(tmp_path: Path, units: str, fields: tuple[str, ...]) -> None:
    rng = np.random.default_rng(3)
    stream = random_stream(rng)
    path = tmp_path / "log.txt"
    write_liberty_ascii(stream, path, fields=fields, units=units, first_frame=98765)
    suffix_stations(path, b"C")
    back = read_liberty_ascii(path, fields=fields, units=units)
    assert back.stations == stream.stations
    np.testing.assert_allclose(back.t, stream.t, atol=1e-12)
    np.testing.assert_allclose(back.positions, stream.positions, atol=1e-4 * INCH)
    if "euler" in fields or "quaternion" in fields:
        # 1e-3 degree in the rotation matrix entries.
        assert same_rotation(back.orientations, stream.orientations, np.radians(1e-3))


def test_ascii_writer_format(tmp_path: Path) -> None:
    stream = random_stream(np.random.default_rng(0), n=2, stations=2)
    path = tmp_path / "log.txt"
    write_liberty_ascii(stream, path, first_frame=7, station_numbers=[3, 5])
    suffix_stations(path, b"C")
    raw = path.read_bytes()
    lines = raw.split(b"\r\n")
    assert lines[-1] == b"" and len(lines) == 5
    assert [line.split()[:2] for line in lines[:4]] == [
        [b"03C", b"7"],
        [b"05C", b"7"],
        [b"03C", b"8"],
        [b"05C", b"8"],
    ]
    back = read_liberty_ascii(path, stations={"3": "thumb", "5": "index"})
    assert back.stations == ("thumb", "index")


@pytest.mark.parametrize("fields", [("frame", "position", "euler"), ALL_ITEMS])
def test_binary_round_trip(tmp_path: Path, fields: tuple[str, ...]) -> None:
    rng = np.random.default_rng(5)
    stream = random_stream(rng, n=25, stations=4)
    path = tmp_path / "log.bin"
    write_liberty_binary(stream, path, fields=fields, units="cm", first_frame=2**20)
    back = read_liberty_binary(path, fields=fields, units="cm")
    np.testing.assert_allclose(back.t, stream.t, atol=1e-12)
    # float32 resolution.
    np.testing.assert_allclose(back.positions, stream.positions, atol=1e-6)
    assert same_rotation(back.orientations, stream.orientations, 1e-5)


def binary_record(
    station: int, frame: int, xyz: tuple[float, float, float], euler: tuple[float, float, float]
) -> bytes:
    """One F1 record (frame, position, euler) packed by hand."""
    payload = struct.pack("<I3f3f", frame, *xyz, *euler)
    return b"LY" + struct.pack("<BBBBH", station, ord("C"), 0, 0, len(payload)) + payload


def test_binary_golden_struct(tmp_path: Path) -> None:
    path = tmp_path / "golden.bin"
    path.write_bytes(
        binary_record(1, 500, (1.0, 2.0, 3.0), (90.0, 0.0, 0.0))
        + binary_record(2, 500, (-1.0, 0.5, 0.25), (0.0, 0.0, 0.0))
        + binary_record(1, 502, (2.0, 2.0, 3.0), (90.0, 0.0, 0.0))
        + binary_record(2, 502, (-1.0, 0.5, 0.25), (0.0, 0.0, 0.0))
    )
    stream = read_liberty_binary(path, stations={"1": "wrist"})
    assert stream.stations == ("wrist", "station2")
    np.testing.assert_allclose(stream.t, [0.0, 2 / 240])
    np.testing.assert_allclose(stream.positions[1, 0], [2 * INCH, -2 * INCH, -3 * INCH], rtol=1e-6)
    np.testing.assert_allclose(stream.orientations[0, 0], [H, 0, 0, -H], atol=1e-7)


# --- errors -----------------------------------------------------------------------------------


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.txt"
    path.write_bytes(text.encode())
    return path


GOOD = "01 10 1 2 3 0 0 0\r\n02 10 1 2 3 0 0 0\r\n"


@pytest.mark.parametrize(
    ("text", "line", "match"),
    [
        (GOOD + "01 11 1 2 x 0 0 0\r\n02 11 1 2 3 0 0 0\r\n", 3, "expected a number, found 'x'"),
        (GOOD + "01 11 1 2 3.0.1 0 0 0\r\n", 3, "found '3.0.1'"),
        (GOOD + "01 11 1 2 3 0 0\r\n02 11 1 2 3 0 0 0\r\n", 3, r"8 numbers, not 7"),
        ("# header\r\n" + GOOD + "01 11 1 2 3 0 0 0 9\r\n", 4, r"not 9"),
        (GOOD + "01 11 1 2 3 0 0 0\r\n02 11 1 2", 4, r"not 4"),  # short last line
        (GOOD + "01 11 1 2 3 0 0 0\r\n", 3, "ends after station 1"),  # truncated last frame
        (GOOD + "02 11 1 2 3 0 0 0\r\n01 11 1 2 3 0 0 0\r\n", 3, "station 1"),
        (GOOD + "01 11 1 2 3 0 0 0\r\n02 12 1 2 3 0 0 0\r\n", 4, "frame counter"),
        (GOOD + "01 11 1 2 3 0 0 0\r\n01 12 1 2 3 0 0 0\r\n", 4, "a record of station 2"),
        (GOOD + "01 9 1 2 3 0 0 0\r\n02 9 1 2 3 0 0 0\r\n", 3, "frame counter"),
        (GOOD + "17 11 1 2 3 0 0 0\r\n", 3, r"station number 1\.\.16"),
        (GOOD + "01 11.5 1 2 3 0 0 0\r\n02 11.5 1 2 3 0 0 0\r\n", 3, "integer frame"),
        (GOOD + "01 11 1 2 3 0 0 nan\r\n", 3, "found 'nan'"),
        ("1 2 3 4 5 6 7 8\n# a comment\n1_0 1 2 3 4 5 6 7\n", 3, "found '1_0'"),
        ("01CC 1 2 3 4 5 6 7\n", 1, "found '01CC'"),
        ("01 1C 2 3 4 5 6 7\n", 1, "found '1C'"),
    ],
)
def test_ascii_errors_name_the_first_bad_line(
    tmp_path: Path, text: str, line: int, match: str
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(LogParseError, match=match) as info:
        read_liberty_ascii(path)
    assert info.value.line == line
    assert str(path) in str(info.value)


def test_distortion_out_of_range(tmp_path: Path) -> None:
    path = write(tmp_path, "01 1 2 3 3\n")
    with pytest.raises(LogParseError, match=r"integer distortion in 0\.\.2") as info:
        read_liberty_ascii(path, fields=("position", "distortion"))
    assert info.value.line == 1


@pytest.mark.parametrize("text", ["", "# only a comment\r\n\r\n"])
def test_empty_log(tmp_path: Path, text: str) -> None:
    with pytest.raises(LogParseError, match="empty log"):
        read_liberty_ascii(write(tmp_path, text))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="nope.txt: no such file"):
        read_liberty_ascii(tmp_path / "nope.txt")
    with pytest.raises(DatasetError, match="nope.bin: no such file"):
        read_liberty_binary(tmp_path / "nope.bin")


@pytest.mark.parametrize("reader", [read_liberty_ascii, read_liberty_binary])
def test_unknown_units_and_fields(tmp_path: Path, reader: Callable[..., TrackerStream]) -> None:
    path = write(tmp_path, GOOD)
    with pytest.raises(
        SessionFormatError, match=r"bad\.txt: field 'units': expected one of in, cm, not 'mm'"
    ):
        reader(path, units="mm")
    with pytest.raises(SessionFormatError, match=r"field 'fields'.*not 'speed'"):
        reader(path, fields=("position", "speed"))
    with pytest.raises(SessionFormatError, match="each output item once"):
        reader(path, fields=("position", "position"))
    with pytest.raises(SessionFormatError, match="includes 'position'"):
        reader(path, fields=("euler",))
    with pytest.raises(SessionFormatError, match="field 'rate_hz'"):
        reader(path, rate_hz=0.0)


def test_writer_rejects_bad_station_numbers(tmp_path: Path) -> None:
    stream = random_stream(np.random.default_rng(1), n=2, stations=2)
    with pytest.raises(SessionFormatError, match="station_numbers"):
        write_liberty_ascii(stream, tmp_path / "x.txt", station_numbers=[1])
    with pytest.raises(SessionFormatError, match="station_numbers"):
        write_liberty_binary(stream, tmp_path / "x.bin", station_numbers=[1, 17])
    assert not list(tmp_path.iterdir())  # nothing half written


def test_binary_errors(tmp_path: Path) -> None:
    good = binary_record(1, 1, (1, 2, 3), (0, 0, 0)) + binary_record(1, 2, (1, 2, 3), (0, 0, 0))
    size = len(good) // 2
    path = tmp_path / "b.bin"

    path.write_bytes(good[: size + 10])
    with pytest.raises(
        LogParseError, match=f"complete {size}-byte record 2 at byte {size}"
    ) as info:
        read_liberty_binary(path)
    assert info.value.line is None

    path.write_bytes(good[:size] + b"XY" + good[size + 2 :])
    with pytest.raises(LogParseError, match=f"sync bytes 'LY' in record 2 at byte {size}"):
        read_liberty_binary(path)

    with pytest.raises(
        LogParseError, match="payload size 32 for frame, position, quaternion.*found '28'"
    ):
        path.write_bytes(good)
        read_liberty_binary(path, fields=("frame", "position", "quaternion"))

    path.write_bytes(b"")
    with pytest.raises(LogParseError, match="empty log"):
        read_liberty_binary(path)

    path.write_bytes(good + binary_record(2, 2, (1, 2, 3), (0, 0, 0)))
    with pytest.raises(LogParseError, match="record 2 at byte"):
        read_liberty_binary(path)


def test_field_widths_match_the_spec() -> None:
    assert FIELD_WIDTHS == {
        "frame": 1,
        "timestamp": 1,
        "position": 3,
        "euler": 3,
        "quaternion": 4,
        "distortion": 1,
    }
    # The binary layout counts the same numbers per item.
    assert {name: count for name, (_, count) in ITEMS.items()} == FIELD_WIDTHS


def test_number_parsing_matches_float_exactly() -> None:
    """Both paths behind every text reader (loadtxt, and the line-by-line
    scan that names a bad line) give float()'s exact value."""
    rng = np.random.default_rng(42)
    texts = []
    for _ in range(3000):
        digits = "".join(rng.choice(list("0123456789"), size=int(rng.integers(1, 16))))
        cut = int(rng.integers(0, len(digits) + 1))
        sign = str(rng.choice(["", "-", "+"]))
        texts.append(sign + (digits[:cut] + "." + digits[cut:] if rng.random() < 0.7 else digits))
    texts += ["1e-5", "-2.5E+03", "12345678901234567890", "0", "-0.0", ".5", "7."]
    expected = np.array([float(t) for t in texts])
    fast = _text.read_table("t.txt", "\n".join(texts), 1, "a number").values[:, 0]
    slow = _text._scan("t.txt", texts, 1, "a number", station=False, blank=None)[:, 0]
    for values in (fast, slow):
        assert np.array_equal(values, expected)
        assert np.array_equal(np.signbit(values), np.signbit(expected))
