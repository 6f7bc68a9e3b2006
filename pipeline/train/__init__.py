"""Train stage: the decision learners (issue 4; not built yet)."""
