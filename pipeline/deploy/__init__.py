"""Deploy stage: MuJoCo robot evaluator, HLP vs STO (issue 5; not built yet)."""
