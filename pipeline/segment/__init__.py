"""Segment stage: the qualitative task-space model and each learner's state-action pairs."""
