"""The planning harness the select, curve, heldout and evaluate stages share: demos as
planned, their scoring and baselines, a selector's training rows, and `hlp plan`'s scene
files."""
