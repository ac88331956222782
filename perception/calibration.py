"""Camera <-> tracker calibration: the 3 x 4 projection from tracker metres to image pixels.

002 (§Cam-Pol Calibration) maps 3D Polhemus positions into the image so that
the kinematic constraints learned from the tracker can be used in the camera
path. Here the map is a general projective camera ``x ~ P X`` fitted to at
least six corresponding points by the normalised direct linear transform
(Hartley & Zisserman, Alg. 7.1), then refined by Levenberg-Marquardt on the
reprojection error in pixels. Intrinsics are not separated out: the tool only
ever needs tracker -> pixel projection, and the 11-parameter camera fits it
without assuming a lens model. The DLT needs points that are not coplanar; a
single chessboard pose is therefore rejected with a clear message.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from datasets.fields import Fields
from datasets.json_file import read_json, write_json
from perception.errors import CalibrationError

_FORMAT = "prehension.calibration"
_VERSION = 1
_SEPARATORS = re.compile(r"[\s,;]+")


#: Fewest point pairs accepted (11 unknowns, 2 equations per pair).
MIN_POINTS = 6
#: Points whose thinnest extent is below this fraction of their widest are
#: treated as coplanar (or collinear), which the DLT cannot solve.
FLATNESS_TOLERANCE = 1e-3
#: Starting Marquardt damping, relative to the diagonal of J'J.
INITIAL_DAMPING = 1e-3


@dataclass(frozen=True)
class CalibrationConfig:
    """Parameters of :func:`fit_projection`.

    Attributes
    ----------
    max_iterations : int
        Levenberg-Marquardt refinement steps; 0 keeps the linear DLT (50).
    """

    max_iterations: int = 50


@dataclass(frozen=True, eq=False)
class Calibration:
    """A fitted tracker -> image projection.

    Attributes
    ----------
    projection : ndarray, shape (3, 4)
        ``[u v 1]' ~ P [x y z 1]'``; scaled so that ``|P[2, :3]| = 1`` and the
        calibration points have positive depth.
    reprojection_error_px : float
        Root-mean-square distance between the image points and the projected
        tracker points, px.
    n_points : int
        Number of point pairs used.
    """

    projection: np.ndarray
    reprojection_error_px: float
    n_points: int

    def project(self, points_3d: np.ndarray) -> np.ndarray:
        """Image positions of tracker points.

        Parameters
        ----------
        points_3d : ndarray, shape (n, 3) or (3,), metres

        Returns
        -------
        ndarray, shape (n, 2) (or (2,)), px

        Raises
        ------
        CalibrationError
            The array has the wrong shape, or a point lies on the camera's
            focal plane (it projects to infinity).
        """
        points = np.asarray(points_3d, dtype=np.float64)
        single = points.ndim == 1
        points = np.atleast_2d(points)
        if points.ndim != 2 or points.shape[1] != 3:
            raise CalibrationError(f"points_3d: expected shape (n, 3), got {points.shape}")
        h = points @ self.projection[:, :3].T + self.projection[:, 3]
        if (np.abs(h[:, 2]) < 1e-12).any():
            raise CalibrationError("points_3d: a point lies on the camera's focal plane")
        uv = h[:, :2] / h[:, 2:]
        return uv[0] if single else uv

    def decompose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The camera behind the projection: ``P ~ K R [I | -C]`` (RQ decomposition).

        Returns
        -------
        intrinsic : ndarray, shape (3, 3), ``K`` with ``K[2, 2] = 1`` (px)
        rotation : ndarray, shape (3, 3), tracker frame to camera frame
        centre : ndarray, shape (3,), the camera centre in the tracker frame, metres
        """
        import cv2

        k, r, c = cv2.decomposeProjectionMatrix(self.projection)[:3]
        centre = (c[:3] / c[3]).ravel()
        return k / k[2, 2], r, centre

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return {"format": _FORMAT, "version": _VERSION,
                "projection": self.projection.tolist(),
                "reprojection_error_px": self.reprojection_error_px,
                "n_points": self.n_points}

    @classmethod
    def from_dict(cls, data: Any, source: str = "calibration") -> Calibration:
        """Rebuild from :meth:`to_dict` output (its format and version are checked
        by :meth:`load`).

        Raises
        ------
        CalibrationError
            A field is missing or wrong; the message names ``source`` and the field.
        """
        fields = Fields(data, source, error=CalibrationError)
        return cls(projection=fields.array("projection", (3, 4)),
                   reprojection_error_px=fields.number("reprojection_error_px", 0.0),
                   n_points=fields.integer("n_points", 0))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the calibration as JSON, atomically."""
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Calibration:
        """Read a file written by :meth:`save`.

        Raises
        ------
        CalibrationError
            The file cannot be read, is not JSON, or a field is wrong.
        """
        data = read_json(path, what="calibration file", file_format=_FORMAT, version=_VERSION,
                         error=CalibrationError)
        return cls.from_dict(data, source=str(path))


def _normaliser(points: np.ndarray) -> np.ndarray:
    """Similarity that centres points and scales their mean distance to sqrt(dim) (Hartley)."""
    dim = points.shape[1]
    centre = points.mean(axis=0)
    spread = np.linalg.norm(points - centre, axis=1).mean()
    s = math.sqrt(dim) / spread
    transform = np.eye(dim + 1)
    transform[:dim, :dim] *= s
    transform[:dim, dim] = -s * centre
    return transform


def _check_spread(points: np.ndarray, name: str, needed: int, tolerance: float) -> None:
    """Raise when points span fewer than ``needed`` dimensions (collinear, coplanar)."""
    singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if singular[0] == 0:
        raise CalibrationError(f"{name}: all points are the same; need points spread in "
                               f"{needed} dimensions")
    ratios = singular / singular[0]
    if needed >= 2 and ratios[1] < tolerance:
        raise CalibrationError(f"{name}: the points are collinear; need points spread in "
                               f"{needed} dimensions")
    if needed >= 3 and ratios[2] < tolerance:
        raise CalibrationError(f"{name}: the points are coplanar; the 3 x 4 projection needs "
                               f"points off one plane (e.g. several chessboard poses)")


def _reprojection(p: np.ndarray, xh: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Residuals projected - observed, shape (n, 2)."""
    h = xh @ p.reshape(3, 4).T
    return h[:, :2] / h[:, 2:] - uv


def _refine(p: np.ndarray, xh: np.ndarray, uv: np.ndarray,
            config: CalibrationConfig) -> np.ndarray:
    """Levenberg-Marquardt on the 12 entries of P (normalised coordinates).

    The overall scale of P is a free direction of the cost; Marquardt's
    diagonal damping keeps the step finite and P is renormalised after each step.
    """
    residual = _reprojection(p, xh, uv).ravel()
    cost = float(residual @ residual)
    damping = INITIAL_DAMPING
    n = len(xh)
    for _ in range(config.max_iterations):
        h = xh @ p.reshape(3, 4).T
        a, b, c = h[:, 0:1], h[:, 1:2], h[:, 2:3]
        blocks = np.zeros((n, 2, 12))
        # u = a / c:  du/dP1 = X / c,  du/dP3 = -a X / c^2  (likewise v with b, P2)
        blocks[:, 0, 0:4] = xh / c
        blocks[:, 0, 8:12] = -a * xh / c**2
        blocks[:, 1, 4:8] = xh / c
        blocks[:, 1, 8:12] = -b * xh / c**2
        jac = blocks.reshape(2 * n, 12)
        normal = jac.T @ jac
        gradient = jac.T @ residual
        improved = False
        while damping < 1e12:
            step = np.linalg.solve(normal + damping * np.diag(np.diag(normal) + 1e-12),
                                   -gradient)
            trial = p + step
            trial /= np.linalg.norm(trial)
            trial_residual = _reprojection(trial, xh, uv).ravel()
            trial_cost = float(trial_residual @ trial_residual)
            if trial_cost < cost:
                improved = cost - trial_cost > 1e-12 * max(cost, 1e-300)
                p, residual, cost = trial, trial_residual, trial_cost
                damping = max(damping / 10.0, 1e-12)
                break
            damping *= 10.0
        if not improved:
            break
    return p


def fit_projection(points_3d: np.ndarray, points_2d: np.ndarray,
                   config: CalibrationConfig = CalibrationConfig(), *,
                   source: str | os.PathLike[str] | None = None) -> Calibration:
    """Fit the tracker -> image projection to corresponding points.

    Parameters
    ----------
    points_3d : ndarray, shape (n, 3), metres
        Tracker positions (not all on one plane).
    points_2d : ndarray, shape (n, 2), px
        Where the same points appear in the image.
    config : CalibrationConfig
    source : path-like, optional
        The file the points came from, named first in every error message.

    Returns
    -------
    Calibration

    Raises
    ------
    CalibrationError
        Shapes disagree, fewer than :data:`MIN_POINTS` pairs, non-finite
        values, or a degenerate configuration (coincident, collinear or
        coplanar tracker points, collinear image points).
    """
    try:
        return _fit_projection(points_3d, points_2d, config)
    except CalibrationError as error:
        if source is None:
            raise
        raise CalibrationError(f"{source}: {error}") from None


def _fit_projection(points_3d: np.ndarray, points_2d: np.ndarray,
                    config: CalibrationConfig) -> Calibration:
    xyz = np.asarray(points_3d, dtype=np.float64)
    uv = np.asarray(points_2d, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or uv.ndim != 2 or uv.shape[1] != 2 \
            or len(xyz) != len(uv):
        raise CalibrationError(f"points: expected (n, 3) tracker and (n, 2) image points, "
                               f"got {xyz.shape} and {uv.shape}")
    n = len(xyz)
    if n < MIN_POINTS:
        raise CalibrationError(f"points: need at least {MIN_POINTS} point pairs, "
                               f"found {n}")
    if not (np.isfinite(xyz).all() and np.isfinite(uv).all()):
        raise CalibrationError("points: expected finite numbers, found NaN or infinity")
    _check_spread(xyz, "points_3d", 3, FLATNESS_TOLERANCE)
    _check_spread(uv, "points_2d", 2, FLATNESS_TOLERANCE)
    t3, t2 = _normaliser(xyz), _normaliser(uv)
    xh = np.column_stack([xyz, np.ones(n)]) @ t3.T
    uvn = (np.column_stack([uv, np.ones(n)]) @ t2.T)[:, :2]
    # DLT: each pair gives  [X', 0, -u X'] p = 0  and  [0, X', -v X'] p = 0.
    design = np.zeros((2 * n, 12))
    design[0::2, 0:4] = xh
    design[0::2, 8:12] = -uvn[:, :1] * xh
    design[1::2, 4:8] = xh
    design[1::2, 8:12] = -uvn[:, 1:] * xh
    _, singular, vt = np.linalg.svd(design)
    if singular[-2] < 1e-9 * singular[0]:
        raise CalibrationError("points: the pairs do not determine a unique projection "
                               "(degenerate configuration)")
    p = vt[-1]
    if config.max_iterations > 0:
        p = _refine(p, xh, uvn, config)
    projection = np.linalg.inv(t2) @ p.reshape(3, 4) @ t3
    projection /= np.linalg.norm(projection[2, :3])
    depth = np.column_stack([xyz, np.ones(n)]) @ projection[2]
    if np.median(depth) < 0:
        projection = -projection
    residual = _reprojection(projection.ravel(), np.column_stack([xyz, np.ones(n)]), uv)
    rms = float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))
    return Calibration(projection=projection, reprojection_error_px=rms, n_points=n)


def _number(token: str) -> float | None:
    """The token as a float, or None when it is not a number."""
    try:
        return float(token)
    except ValueError:
        return None


def read_pairs(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read the corresponding points of ``prehension calibrate PAIRS``.

    One pair per line: ``x y z u v`` (tracker metres, image pixels),
    separated by whitespace, commas or semicolons; ``#`` starts a comment; the
    first non-comment line may be a header of column names.

    Returns
    -------
    points_3d : ndarray, shape (n, 3), metres
    points_2d : ndarray, shape (n, 2), px

    Raises
    ------
    CalibrationError
        The file cannot be read, a line is not five finite numbers (the
        message gives ``path:line``), or it holds fewer than 6 pairs.
    """
    file = Path(path)
    try:
        text = file.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{file}: cannot read the point pairs file ({exc})") from exc
    rows: list[list[float]] = []
    seen_content = False
    for number, line in enumerate(text.splitlines(), start=1):
        tokens = [t for t in _SEPARATORS.split(line.split("#", 1)[0].strip()) if t]
        if not tokens:
            continue
        values = [_number(token) for token in tokens]
        if not seen_content and all(v is None for v in values):
            seen_content = True  # a header of column names
            continue
        seen_content = True
        if len(values) != 5 or not all(v is not None and math.isfinite(v) for v in values):
            shown = line.strip()
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            raise CalibrationError(f"{file}:{number}: expected 5 numbers x y z u v, "
                                   f"found {shown!r}")
        rows.append([float(v) for v in values if v is not None])
    if len(rows) < MIN_POINTS:
        raise CalibrationError(f"{file}: need at least {MIN_POINTS} point pairs, found {len(rows)}")
    table = np.array(rows, dtype=np.float64)
    return table[:, :3], table[:, 3:]
