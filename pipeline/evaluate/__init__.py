"""Evaluate stage: the HLP planner on held-out participants, s_HLP and Table I; `hlp plan`."""
