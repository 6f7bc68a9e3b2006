"""Segment stage: qualitative task-space model and state-action pairs (issue 3; not built yet)."""
