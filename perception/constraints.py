"""Kinematic constraints: priors on where faces and hands are and how big (002).

002 ("Learning Stage: Kinematics Constraints"): from samples of people in
front of the camera, the mean and STD of face and hand positions and sizes
are learned; they place the first search window and reject skin blobs larger
than a face or a hand could be. Positions and sizes of the hand are kept
relative to the face (its centre and width), so the prior transfers between
camera distances; the face itself is kept relative to the frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.errors import PerceptionError

Box = tuple[int, int, int, int]


def _check_boxes(name: str, boxes: np.ndarray | list[Box]) -> np.ndarray:
    array = np.asarray(boxes, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 4 or len(array) == 0:
        raise ValueError(f"{name}: expected an (n, 4) array of x, y, w, h boxes, got {array.shape}")
    if (array[:, 2:] <= 0).any():
        raise ValueError(f"{name}: expected positive box widths and heights")
    return array


def _center(box: np.ndarray | Box) -> np.ndarray:
    x, y, w, h = (float(v) for v in box)
    return np.array([x + w / 2.0, y + h / 2.0])


@dataclass(frozen=True)
class HandLimits:
    """Plausible hand sizes for one face, px.

    Attributes
    ----------
    mean_size : ndarray, shape (2,), typical hand window ``(w, h)``
    max_size : ndarray, shape (2,), largest plausible ``(w, h)``
    min_size : ndarray, shape (2,), smallest plausible ``(w, h)``
    """

    mean_size: np.ndarray
    max_size: np.ndarray
    min_size: np.ndarray


class KinematicConstraints:
    """Learned mean/STD priors on face and hand placement (002).

    Parameters
    ----------
    n_std : float
        A hand is plausible within this many STDs of the learned mean.
    min_std : float
        Floor on every learned STD, in the unit of its quantity (face widths or
        frame fractions), so that a few near-identical samples do not make the
        prior reject everything else.

    Attributes
    ----------
    face_center_mean_, face_center_std_ : ndarray, shape (2,)
        Face centre as a fraction of the frame ``(width, height)``.
    face_width_mean_, face_width_std_ : float
        Face width as a fraction of the frame width.
    hand_offset_mean_, hand_offset_std_ : ndarray, shape (2,)
        Hand centre minus face centre, in face widths.
    hand_size_mean_, hand_size_std_ : ndarray, shape (2,)
        Hand window ``(w, h)``, in face widths.
    """

    def __init__(self, n_std: float = 3.0, min_std: float = 0.05) -> None:
        self.n_std = float(n_std)
        self.min_std = float(min_std)
        self.face_center_mean_: np.ndarray | None = None
        self.face_center_std_: np.ndarray | None = None
        self.face_width_mean_: float | None = None
        self.face_width_std_: float | None = None
        self.hand_offset_mean_: np.ndarray | None = None
        self.hand_offset_std_: np.ndarray | None = None
        self.hand_size_mean_: np.ndarray | None = None
        self.hand_size_std_: np.ndarray | None = None

    @classmethod
    def default(cls) -> KinematicConstraints:
        """A broad prior for a webcam facing a seated person across a table.

        Face in the upper middle of the frame, about a tenth of its width;
        the hand window (hand with spread fingers, nearer the camera than the
        face) about 1.4 face widths, up to 2.6, anywhere on the table from
        beside the face to the bottom edge.
        """
        prior = cls()
        prior.face_center_mean_ = np.array([0.5, 0.2])
        prior.face_center_std_ = np.array([0.15, 0.1])
        prior.face_width_mean_ = 0.12
        prior.face_width_std_ = 0.05
        prior.hand_offset_mean_ = np.array([0.0, 4.5])
        prior.hand_offset_std_ = np.array([3.0, 2.0])
        prior.hand_size_mean_ = np.array([1.4, 1.4])
        prior.hand_size_std_ = np.array([0.4, 0.4])
        return prior

    def fit(
        self,
        face_boxes: np.ndarray | list[Box],
        hand_boxes: np.ndarray | list[Box],
        frame_size: tuple[int, int],
    ) -> KinematicConstraints:
        """Learn the priors from paired samples of face and hand boxes.

        Parameters
        ----------
        face_boxes, hand_boxes : array-like, shape (n, 4), px ``(x, y, w, h)``
            Row ``i`` of each comes from the same frame.
        frame_size : (width, height), px

        Raises
        ------
        ValueError
            When the boxes are not (n, 4) with positive sizes or do not pair up.
        """
        faces = _check_boxes("face_boxes", face_boxes)
        hands = _check_boxes("hand_boxes", hand_boxes)
        if len(faces) != len(hands):
            raise ValueError(
                f"hand_boxes: expected {len(faces)} rows (one per face box), got {len(hands)}"
            )
        width, height = (float(v) for v in frame_size)
        face_c = faces[:, :2] + faces[:, 2:] / 2.0
        hand_c = hands[:, :2] + hands[:, 2:] / 2.0
        face_w = faces[:, 2:3]
        floor = self.min_std
        self.face_center_mean_ = (face_c / [width, height]).mean(axis=0)
        self.face_center_std_ = np.maximum((face_c / [width, height]).std(axis=0), floor)
        self.face_width_mean_ = float((face_w / width).mean())
        self.face_width_std_ = max(float((face_w / width).std()), floor / 4.0)
        offset = (hand_c - face_c) / face_w
        size = hands[:, 2:] / face_w
        self.hand_offset_mean_ = offset.mean(axis=0)
        self.hand_offset_std_ = np.maximum(offset.std(axis=0), floor)
        self.hand_size_mean_ = size.mean(axis=0)
        self.hand_size_std_ = np.maximum(size.std(axis=0), floor)
        return self

    # --------------------------------------------------------------- queries
    def _checked(self) -> None:
        if self.hand_size_mean_ is None:
            raise PerceptionError(
                "KinematicConstraints: not fitted; call fit, load or KinematicConstraints.default()"
            )

    def face_or_prior(self, face_box: Box | None, frame_size: tuple[int, int]) -> Box:
        """``face_box``, or the prior's mean face for that frame size when None."""
        self._checked()
        if face_box is not None:
            return face_box
        assert self.face_center_mean_ is not None and self.face_width_mean_ is not None
        width, height = frame_size
        side = self.face_width_mean_ * width
        cx, cy = self.face_center_mean_ * [width, height]
        return (int(cx - side / 2), int(cy - side / 2), int(side), int(side))

    def hand_limits(self, face_box: Box | None, frame_size: tuple[int, int]) -> HandLimits:
        """Typical, largest and smallest plausible hand window for this face, px."""
        face = self.face_or_prior(face_box, frame_size)
        assert self.hand_size_mean_ is not None and self.hand_size_std_ is not None
        fw = float(face[2])
        spread = self.n_std * self.hand_size_std_
        return HandLimits(
            mean_size=self.hand_size_mean_ * fw,
            max_size=(self.hand_size_mean_ + spread) * fw,
            min_size=np.maximum(self.hand_size_mean_ - spread, 0.25 * self.hand_size_mean_) * fw,
        )

    def initial_window(self, face_box: Box | None, frame_size: tuple[int, int]) -> Box:
        """Where to place the first search window: the mean hand box, px.

        Parameters
        ----------
        face_box : (x, y, w, h) or None
            The detected face; the prior's mean face when None.
        frame_size : (width, height), px

        Returns
        -------
        (x, y, w, h), clipped to the frame
        """
        face = self.face_or_prior(face_box, frame_size)
        assert self.hand_offset_mean_ is not None and self.hand_size_mean_ is not None
        fw = float(face[2])
        cx, cy = _center(face) + self.hand_offset_mean_ * fw
        w, h = self.hand_size_mean_ * fw
        return clip_box((cx - w / 2, cy - h / 2, w, h), frame_size)

    def plausible_face(self, box: Box, frame_size: tuple[int, int]) -> bool:
        """Whether a detected face is where and as big as faces were seen (not,
        e.g., a Haar false positive on the hand).

        Parameters
        ----------
        box : (x, y, w, h), px
        frame_size : (width, height), px
        """
        self._checked()
        assert self.face_center_mean_ is not None and self.face_center_std_ is not None
        assert self.face_width_mean_ is not None and self.face_width_std_ is not None
        width, height = frame_size
        center = _center(box) / [float(width), float(height)]
        z_center = np.abs(center - self.face_center_mean_) / self.face_center_std_
        z_width = abs(box[2] / float(width) - self.face_width_mean_) / self.face_width_std_
        return bool((z_center <= self.n_std).all() and z_width <= self.n_std)

    def face_search_region(self, frame_size: tuple[int, int]) -> Box:
        """The part of the frame every plausible face lies in, px.

        Face centres within ``n_std`` STDs of the mean, grown by half the
        widest plausible face: :meth:`plausible_face` rejects any face found
        elsewhere, so the (costly) face search need not look there.

        Parameters
        ----------
        frame_size : (width, height), px

        Returns
        -------
        (x, y, w, h), clipped to the frame
        """
        self._checked()
        assert self.face_center_mean_ is not None and self.face_center_std_ is not None
        assert self.face_width_mean_ is not None and self.face_width_std_ is not None
        width, height = (float(v) for v in frame_size)
        half = 0.5 * (self.face_width_mean_ + self.n_std * self.face_width_std_) * width
        low = (self.face_center_mean_ - self.n_std * self.face_center_std_) * [width, height]
        high = (self.face_center_mean_ + self.n_std * self.face_center_std_) * [width, height]
        x0, y0 = low - half
        x1, y1 = high + half
        return clip_box((x0, y0, x1 - x0, y1 - y0), frame_size)

    def plausible_hand(
        self, box: Box, face_box: Box | None, frame_size: tuple[int, int] = (640, 480)
    ) -> bool:
        """Whether a skin blob could be the hand: not larger than a hand could be
        and not further from the face than the learned spread of positions.

        Parameters
        ----------
        box : (x, y, w, h), px, the blob's window
        face_box : (x, y, w, h) or None
        frame_size : (width, height), px, used only when ``face_box`` is None
        """
        face = self.face_or_prior(face_box, frame_size)
        assert self.hand_offset_mean_ is not None and self.hand_offset_std_ is not None
        limits = self.hand_limits(face, frame_size)
        if box[2] > limits.max_size[0] or box[3] > limits.max_size[1]:
            return False
        offset = (_center(box) - _center(face)) / float(face[2])
        z = np.abs(offset - self.hand_offset_mean_) / self.hand_offset_std_
        return bool((z <= self.n_std).all())


def clip_box(box: tuple[float, float, float, float], frame_size: tuple[int, int]) -> Box:
    """Round a box to whole pixels and clip it to the frame (at least 1 px), px."""
    width, height = frame_size
    x, y, w, h = box
    x, y, w, h = float(x), float(y), float(w), float(h)
    # plain min/max (numpy's clip costs ~50 us a call on scalars) and round()
    # of a float, already an int: this runs about ten times a frame
    x0 = min(max(round(x), 0), width - 1)
    y0 = min(max(round(y), 0), height - 1)
    x1 = min(max(round(x + w), x0 + 1), width)
    y1 = min(max(round(y + h), y0 + 1), height)
    return (x0, y0, x1 - x0, y1 - y0)
