"""Tekscan ASCII movie exports: golden file, every unit, round trips, error paths."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from datasets.errors import DatasetError, LogParseError
from datasets.session import TactileStream
from datasets.tekscan import read_tekscan
from tests.datasets.tekscan_files import write_tekscan_in

AREA_M2 = 25e-6  # SENSEL_AREA 25.0 mm2 of the golden file
FRAME_5 = [[10, 20, np.nan], [0, 5, 5]]
FRAME_7 = [[1, 2, 3], [4, 5, 6]]


def test_golden_kpa(test_data: Path) -> None:
    stream = read_tekscan(test_data / "tekscan" / "grip_kpa.csv")
    assert stream.sensel_area_m2 == pytest.approx(AREA_M2)
    # Frames 5 and 7 at 0.01 s per frame.
    np.testing.assert_allclose(stream.t, [0.0, 0.02])
    np.testing.assert_allclose(stream.pressure_kpa, np.array([FRAME_5, FRAME_7]))
    # 40 kPa over 25 mm2 sensels is 1 N; 21 kPa is 0.525 N; B cells carry no force.
    np.testing.assert_allclose(stream.total_force_n, [1.0, 0.525])


def test_blank_and_exponent_in_lower_case(test_data: Path, tmp_path: Path) -> None:
    text = (test_data / "tekscan" / "grip_kpa.csv").read_text()
    path = tmp_path / "lower.csv"
    path.write_text(text.replace("B", "b").replace("10,20", "1e1,2E1"))
    stream = read_tekscan(path)
    np.testing.assert_allclose(stream.pressure_kpa, np.array([FRAME_5, FRAME_7]))


def variant(test_data: Path, tmp_path: Path, **replace: str) -> Path:
    text = (test_data / "tekscan" / "grip_kpa.csv").read_text()
    for old, new in replace.items():
        key = old.upper()
        start = text.index(key + " ")
        end = text.index("\n", start)
        text = text[:start] + f"{key} {new}" + text[end:]
    path = tmp_path / "grip.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("units", "kpa_per_unit"),
    [
        ("kPa", 1.0),
        ("N/cm^2", 10.0),
        ("N/cm2", 10.0),
        ("MPa", 1000.0),
        ("PSI", 6.894757293168361),
        ("N", 1.0 / AREA_M2 / 1000.0),  # per-sensel force
        ("lbf", 4.4482216152605 / AREA_M2 / 1000.0),
    ],
)
def test_every_unit(test_data: Path, tmp_path: Path, units: str, kpa_per_unit: float) -> None:
    stream = read_tekscan(variant(test_data, tmp_path, units=f"{units},,,"))
    np.testing.assert_allclose(stream.pressure_kpa, np.array([FRAME_5, FRAME_7]) * kpa_per_unit)
    np.testing.assert_allclose(stream.total_force_n, np.array([1.0, 0.525]) * kpa_per_unit)


def test_raw_counts_use_scale_factor_and_exponent(test_data: Path, tmp_path: Path) -> None:
    path = variant(test_data, tmp_path, units="Raw", scale_factor="2.5", exponent="-1")
    stream = read_tekscan(path)
    np.testing.assert_allclose(stream.pressure_kpa, np.array([FRAME_5, FRAME_7]) * 0.25)


@pytest.mark.parametrize(
    ("area", "m2"),
    [
        ("0.25 cm2", 25e-6),
        ("0.25 cm^2", 25e-6),
        ("25", 25e-6),
        ("0.01 in2", 6.4516e-6),
        ("2.5e-5 m2", 25e-6),
    ],
)
def test_sensel_area_units(test_data: Path, tmp_path: Path, area: str, m2: float) -> None:
    stream = read_tekscan(variant(test_data, tmp_path, sensel_area=area))
    assert stream.sensel_area_m2 == pytest.approx(m2)
    np.testing.assert_allclose(stream.total_force_n[0], 40e3 * m2)


@pytest.mark.parametrize("units", ["kPa", "N/cm^2", "MPa", "psi", "N", "lbf"])
def test_round_trip(tmp_path: Path, units: str) -> None:
    rng = np.random.default_rng(2)
    pressure = rng.uniform(0, 400, size=(12, 4, 5))
    pressure[:, 0, :2] = np.nan
    area = 2.32e-6
    stream = TactileStream(
        t=np.arange(12) / 50.0,
        pressure_kpa=pressure,
        total_force_n=np.nansum(pressure, axis=(1, 2)) * 1000 * area,
        sensel_area_m2=area,
    )
    path = tmp_path / "movie.csv"
    write_tekscan_in(stream, path, units)
    back = read_tekscan(path)
    np.testing.assert_allclose(back.t, stream.t, atol=1e-9)
    np.testing.assert_allclose(back.pressure_kpa, pressure, rtol=1e-7)
    np.testing.assert_allclose(back.total_force_n, stream.total_force_n, rtol=1e-7)
    assert back.sensel_area_m2 == pytest.approx(area)


def test_raw_round_trip_is_within_one_count(tmp_path: Path) -> None:
    pressure = np.random.default_rng(4).uniform(0, 255, size=(3, 2, 2))
    stream = TactileStream(np.arange(3) / 10.0, pressure, np.zeros(3), 1e-6)
    write_tekscan_in(stream, tmp_path / "raw.csv", "Raw")
    back = read_tekscan(tmp_path / "raw.csv")
    step = pressure.max() / 255
    assert np.abs(back.pressure_kpa - pressure).max() <= step / 2 + 1e-9


def lines_of(test_data: Path) -> list[str]:
    return (test_data / "tekscan" / "grip_kpa.csv").read_text().splitlines()


@pytest.mark.parametrize(
    ("edit", "line", "match"),
    [
        (lambda ls: ls.__setitem__(14, "UNITS bar,,,"), 15, "UNITS one of Raw, kPa"),
        (lambda ls: ls.__setitem__(7, "SENSEL_AREA 25 furlong2"), 8, "SENSEL_AREA unit"),
        (lambda ls: ls.__setitem__(3, "ROWS two"), 4, r"ROWS > 0"),
        (lambda ls: ls.__setitem__(3, "ROWS 2.5"), 4, "whole number"),
        (lambda ls: ls.__setitem__(9, "SECONDS_PER_FRAME 0"), 10, "SECONDS_PER_FRAME > 0"),
        (lambda ls: ls.__setitem__(19, "0,5"), 20, "3 comma separated values"),
        (lambda ls: ls.__setitem__(19, "0,,5"), 20, "3 comma separated values"),
        (lambda ls: ls.__setitem__(18, "10,2x,B"), 19, "a number or B, found '2x'"),
        (lambda ls: ls.__setitem__(18, "10,zz,b"), 19, "a number or B, found 'zz'"),
        (lambda ls: ls.__setitem__(22, "1,2,3,4"), 23, "3 comma separated values"),
        (lambda ls: ls.__delitem__(23), 24, "row 2 of 2 of frame 7"),  # truncated last frame
        (lambda ls: ls.__setitem__(21, "Frame 5"), 22, "frame number above 5"),
        (lambda ls: ls.__setitem__(20, "garbage"), 21, "a line 'Frame <n>'"),
    ],
)
def test_errors_name_the_line(
    test_data: Path, tmp_path: Path, edit: Callable[[list[str]], None], line: int, match: str
) -> None:
    lines = lines_of(test_data)
    edit(lines)
    path = tmp_path / "bad.csv"
    path.write_text("\r\n".join(lines) + "\r\n")
    with pytest.raises(LogParseError, match=match) as info:
        read_tekscan(path)
    assert info.value.line == line and str(path) in str(info.value)


def test_missing_header_key_no_frames_missing_file(test_data: Path, tmp_path: Path) -> None:
    lines = [line for line in lines_of(test_data) if not line.startswith("SECONDS_PER_FRAME")]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines))
    with pytest.raises(LogParseError, match="a header line 'SECONDS_PER_FRAME <value>'"):
        read_tekscan(path)
    path.write_text("\n".join(lines_of(test_data)[:17]))
    with pytest.raises(LogParseError, match="at least one 'Frame <n>' block"):
        read_tekscan(path)
    raw = variant(test_data, tmp_path, units="Raw")
    text = raw.read_text().replace("SCALE_FACTOR 1,,,\n", "")
    raw.write_text(text)
    with pytest.raises(LogParseError, match="SCALE_FACTOR"):
        read_tekscan(raw)
    path.write_text("")
    with pytest.raises(LogParseError):
        read_tekscan(path)
    with pytest.raises(DatasetError, match="no such file"):
        read_tekscan(tmp_path / "none.csv")


def test_comma_separated_header_reads_like_spaces(test_data: Path, tmp_path: Path) -> None:
    # a CSV export writes every header cell apart: ROWS,16,,, and SENSEL_AREA,1.6129,cm2,,
    lines = (test_data / "tekscan" / "grip_kpa.csv").read_text().splitlines()
    header = [line.rstrip(",").replace(" ", ",") + ",," if not line.startswith(("Frame", ","))
              and line[:1].isalpha() else line for line in lines[:16]]
    assert header[3] == "ROWS,2,," and header[7] == "SENSEL_AREA,25.0,mm2,,"
    path = tmp_path / "commas.csv"
    path.write_text("\n".join(header + lines[16:]) + "\n")
    spaced = read_tekscan(test_data / "tekscan" / "grip_kpa.csv")
    commas = read_tekscan(path)
    np.testing.assert_array_equal(commas.pressure_kpa, spaced.pressure_kpa)
    np.testing.assert_array_equal(commas.t, spaced.t)
    assert commas.sensel_area_m2 == spaced.sensel_area_m2
    # the unit in the next cell counts: cm2, not the default mm2
    path.write_text(path.read_text().replace("SENSEL_AREA,25.0,mm2", "SENSEL_AREA,1.6129,cm2"))
    assert read_tekscan(path).sensel_area_m2 == pytest.approx(1.6129e-4)
    path.write_text(path.read_text().replace("ROWS,2,,", "ROWS,,,"))
    with pytest.raises(LogParseError, match=r"commas.csv:4: expected ROWS > 0"):
        read_tekscan(path)
