"""After the hand leaves the view, what the tracker finds by itself is not the hand.

The reviewer's scenes (review5 F8): static skin-hued clutter (a wooden door, a
board on the wall), the hand comes in, does a pick-and-place and leaves the
way it came, out of view for the last second. CAMShift's own search took a
sliver of the table's edge a frame after the hand had gone through the frame's
edge and grew onto a board: 29 / 41 / 46 of the last frames were reported as
the hand (main 87cfc40). A blob found by the tracker itself after the hand
was lost at the frame's edge, or away from where it was last seen, is
provisional like any blob taken for its skin alone.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from datasets._video_motion import MotionConfig, plan_motion
from datasets.synthetic_video import (
    VideoConfig,
    draw_look,
    object_template,
    render_video,
    stage,
)
from tracking.video import track_video

SHORT = MotionConfig(still_s=0.3, reach_s=0.7, load_s=0.15, transport_s=0.5, lift_s=0.35,
                     hold_s=0.1, release_s=0.15, withdraw_s=0.4, offscreen_s=1.0,
                     enter_s=0.5)


@pytest.mark.parametrize(("look_seed", "places", "clutter_seed"),
                         [(100, ("wall", "door"), 300), (501, ("door", "wall"), 602)])
def test_clutter_is_not_the_hand_once_it_has_left(
        tmp_path: Path, look_seed: int, places: tuple[str, ...], clutter_seed: int) -> None:
    config = draw_look(VideoConfig(variant="clutter", look="drawn"),
                       np.random.default_rng(look_seed))
    config = replace(config, clutter=places, clutter_seed=clutter_seed, motion=SHORT)
    motion = plan_motion("pick-and-place", "side", 1, 1, 9, config.motion, stage(config))
    # out the way it came in: the entry played backwards, then out of view
    lead = int(round((SHORT.offscreen_s + SHORT.enter_s) * config.fps))
    motion = replace(
        motion, hand_xy=np.concatenate([motion.hand_xy, motion.hand_xy[:lead][::-1]]),
        hand_angle=np.concatenate([motion.hand_angle, motion.hand_angle[:lead][::-1]]),
        opening=np.concatenate([motion.opening, motion.opening[:lead][::-1]]),
        cup_xy=np.concatenate([motion.cup_xy, np.tile(motion.cup_xy[-1], (lead, 1))]))
    path = tmp_path / "exit.mp4"
    truth = render_video(path, motion, config)
    result = track_video(path, template_bgr=object_template(config))
    away = ~np.isfinite(truth.palm_center).all(axis=1)
    reported = np.isfinite(result.camera.center).all(axis=1)
    last_in = int(np.flatnonzero(~away)[-1])
    assert away[last_in + 1:].sum() >= 20
    assert not reported[last_in + 1:].any(), int(reported[last_in + 1:].sum())
    # the task itself is still tracked
    error = np.hypot(*(result.camera.center - truth.palm_center).T)[~away]
    assert float(np.mean(np.nan_to_num(error, nan=np.inf) <= 20.0)) >= 0.8
    assert result.grasp_frame is not None and abs(result.grasp_frame - truth.grasp_frame) <= 6
