"""Tests of camera <-> tracker calibration against a known pinhole camera."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.calibration import (
    Calibration,
    CalibrationConfig,
    fit_projection,
    read_pairs,
)
from perception.errors import CalibrationError, PerceptionError


def true_camera() -> np.ndarray:
    """A 640 x 480 webcam, f = 800 px, 1 m in front of and above the table, looking at it."""
    k = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
    tilt = np.radians(134.0)  # optical axis tipped down towards the table (z up)
    r = np.array([[1.0, 0.0, 0.0],
                  [0.0, np.cos(tilt), -np.sin(tilt)],
                  [0.0, np.sin(tilt), np.cos(tilt)]])
    centre = np.array([0.0, -0.75, 0.85])
    return k @ np.column_stack([r, -r @ centre])


def project(p: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    h = np.column_stack([xyz, np.ones(len(xyz))]) @ p.T
    return h[:, :2] / h[:, 2:]


def workspace(rng: np.random.Generator, n: int) -> np.ndarray:
    """Tracker points over the table: 0.4 x 0.3 m, 0-0.25 m above it."""
    return rng.uniform([-0.2, -0.15, 0.0], [0.2, 0.15, 0.25], (n, 3))


def test_recovers_an_exact_projection():
    rng = np.random.default_rng(0)
    xyz = workspace(rng, 8)
    calibration = fit_projection(xyz, project(true_camera(), xyz))
    assert calibration.n_points == 8 and calibration.reprojection_error_px < 1e-6
    fresh = workspace(rng, 50)
    np.testing.assert_allclose(calibration.project(fresh), project(true_camera(), fresh),
                               atol=1e-6)
    p = true_camera() / np.linalg.norm(true_camera()[2, :3])
    np.testing.assert_allclose(calibration.projection, p, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_noisy_pairs_give_error_near_the_noise(sigma):
    rng = np.random.default_rng(int(sigma * 10))
    xyz = workspace(rng, 30)
    uv = project(true_camera(), xyz) + rng.normal(0, sigma, (30, 2))
    refined = fit_projection(xyz, uv)
    linear = fit_projection(xyz, uv, CalibrationConfig(max_iterations=0))
    # RMS of 2D residuals after fitting 11 parameters: sigma * sqrt(2 - 11/n).
    expected = sigma * np.sqrt(2 - 11 / 30)
    assert 0.7 * expected < refined.reprojection_error_px < 1.2 * expected
    assert refined.reprojection_error_px <= linear.reprojection_error_px + 1e-9
    fresh = workspace(rng, 200)
    error = np.linalg.norm(refined.project(fresh) - project(true_camera(), fresh), axis=1)
    assert np.sqrt(np.mean(error**2)) < 1.5 * sigma


def test_project_single_point_and_bad_shape():
    rng = np.random.default_rng(1)
    xyz = workspace(rng, 10)
    calibration = fit_projection(xyz, project(true_camera(), xyz))
    assert calibration.project(xyz[0]).shape == (2,)
    with pytest.raises(CalibrationError, match=r"expected shape \(n, 3\)"):
        calibration.project(np.zeros((4, 2)))


def test_too_few_and_degenerate_points_raise():
    rng = np.random.default_rng(2)
    xyz = workspace(rng, 10)
    uv = project(true_camera(), xyz)
    with pytest.raises(CalibrationError, match="need at least 6 point pairs, found 4"):
        fit_projection(xyz[:4], uv[:4])
    flat = xyz.copy()
    flat[:, 2] = 0.05
    with pytest.raises(CalibrationError, match="coplanar"):
        fit_projection(flat, project(true_camera(), flat))
    line = np.outer(np.linspace(0, 1, 8), [0.1, 0.2, 0.05])
    with pytest.raises(CalibrationError, match="collinear"):
        fit_projection(line, project(true_camera(), line))
    with pytest.raises(CalibrationError, match="same"):
        fit_projection(np.ones((7, 3)), uv[:7])
    with pytest.raises(CalibrationError, match=r"got \(10, 3\) and \(9, 2\)"):
        fit_projection(xyz, uv[:9])
    bad = uv.copy()
    bad[3, 0] = np.nan
    with pytest.raises(PerceptionError, match="finite"):
        fit_projection(xyz, bad)


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    xyz = workspace(rng, 12)
    calibration = fit_projection(xyz, project(true_camera(), xyz) + rng.normal(0, 1, (12, 2)))
    calibration.save(tmp_path / "calib.json")
    loaded = Calibration.load(tmp_path / "calib.json")
    np.testing.assert_array_equal(loaded.projection, calibration.projection)
    assert loaded.reprojection_error_px == calibration.reprojection_error_px
    assert loaded.n_points == 12


def test_damaged_calibration_file_names_file_and_field(tmp_path):
    path = tmp_path / "calib.json"
    path.write_text("{not json")
    with pytest.raises(CalibrationError, match=r"calib\.json:1: expected a JSON calibration file"):
        Calibration.load(path)
    good = fit_projection(workspace(np.random.default_rng(4), 8),
                          project(true_camera(), workspace(np.random.default_rng(4), 8)))
    data = good.to_dict()
    data["projection"] = [[1, 2, 3]]
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError,
                       match=r"calib\.json: field 'projection': expected an array of shape 3 x 4"):
        Calibration.load(path)
    with pytest.raises(CalibrationError, match="missing field 'reprojection_error_px'"):
        Calibration.from_dict({"projection": np.eye(3, 4).tolist()})


def test_read_pairs_accepts_header_comments_and_commas(tmp_path):
    rng = np.random.default_rng(5)
    xyz = workspace(rng, 7)
    uv = project(true_camera(), xyz)
    lines = ["# webcam <-> Liberty, session 3", "x, y, z, u, v"]
    lines += [", ".join(f"{v:.9g}" for v in row) + "  # marker" for row in np.hstack([xyz, uv])]
    lines.insert(4, "")
    path = tmp_path / "pairs.csv"
    path.write_text("\n".join(lines) + "\n")
    got_xyz, got_uv = read_pairs(path)
    np.testing.assert_allclose(got_xyz, xyz, rtol=1e-8)
    np.testing.assert_allclose(got_uv, uv, rtol=1e-8)
    assert fit_projection(got_xyz, got_uv).reprojection_error_px < 1e-4


def test_read_pairs_errors_name_file_and_line(tmp_path):
    path = tmp_path / "pairs.txt"
    path.write_text("x y z u v\n0 0 0 1 1\n0.1 0.2 abc 3 4\n")
    with pytest.raises(CalibrationError, match=r"pairs\.txt:3: expected 5 numbers x y z u v"):
        read_pairs(path)
    path.write_text("0 0 0 1 1\n0 0 0 1\n")
    with pytest.raises(CalibrationError, match=r"pairs\.txt:2: expected 5 numbers"):
        read_pairs(path)
    path.write_text("0 0 0 1 1\nx y z u v\n")
    with pytest.raises(CalibrationError, match=r"pairs\.txt:2:"):
        read_pairs(path)
    path.write_text("".join(f"{i} {i} {i * i} {i} {2 * i}\n" for i in range(4)))
    with pytest.raises(CalibrationError, match=r"pairs\.txt: need at least 6 point pairs, found 4"):
        read_pairs(path)
    with pytest.raises(CalibrationError, match=r"missing\.txt: cannot read"):
        read_pairs(tmp_path / "missing.txt")
