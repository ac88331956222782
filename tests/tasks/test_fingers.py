"""Tests of tasks.fingers: the grip aperture."""

from __future__ import annotations

import numpy as np
import pytest

from tasks.errors import TaskError
from tasks.fingers import grip_aperture


def test_grip_aperture_is_the_thumb_index_distance() -> None:
    t = np.linspace(0.0, 1.0, 11)
    opening = 0.02 + 0.08 * np.sin(np.pi * t)  # widest at t = 0.5
    thumb = np.zeros((11, 3))
    index = np.column_stack([opening * 0.6, opening * 0.8, np.zeros(11)])
    np.testing.assert_allclose(grip_aperture(thumb, index), opening)
    with pytest.raises(TaskError, match="thumb, index: expected equal shapes"):
        grip_aperture(thumb, index[:5])
