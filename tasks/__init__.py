"""Trajectories to meaning: preprocessing, slicing, features, action phases, task
generalisation, and the steps of online classification."""

from tasks.errors import TaskError, TrajectoryTooShort
from tasks.phases import segment_phases
from tasks.steps import StepConfig, StepFeatures, extract_steps

__all__ = [
    "StepConfig", "StepFeatures", "TaskError", "TrajectoryTooShort",
    "extract_steps", "segment_phases",
]
