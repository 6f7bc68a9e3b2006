"""Evaluate stage: HLP planner on held-out participants and Table I (issue 4; not built yet)."""
