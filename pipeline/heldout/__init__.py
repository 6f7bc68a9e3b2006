"""The scene-held-out protocol: the planner on scenes nobody in its training did."""
