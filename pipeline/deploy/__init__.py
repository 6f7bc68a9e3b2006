"""Deploy stage: MuJoCo robot evaluator, HLP vs STO (issue 5; scenes and world so far)."""
