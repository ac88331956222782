"""The thresholds that define the action phases, read by both sides of a measurement.

The detector (:mod:`tasks.phases`) finds lift-off and the end
of the release with them, and the simulator (:mod:`datasets.synthetic`)
places its ground-truth phase boundaries with the same numbers, so that a
simulated session's truth is what the detector is asked to find
(docs/design.md#methods).
"""

from __future__ import annotations

#: Lift-off: the object has risen more than this above its resting height
#: (docs/design.md#methods: 3 mm), m.
LIFT_OFF_M = 0.003
#: The release ends when the grip force is back within this of its baseline
#: (docs/design.md#methods: 5 g ~ 0.05 N), N.
RELEASE_FORCE_N = 0.05

__all__ = ["LIFT_OFF_M", "RELEASE_FORCE_N"]
