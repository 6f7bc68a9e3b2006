"""Deploy stage: the MuJoCo robot evaluator (HLP, STO and the straight line; Tables II-III)."""
