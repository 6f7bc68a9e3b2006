"""Train stage: the five decision learners per mode and cross-participant fold."""
