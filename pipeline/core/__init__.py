"""The HLP algorithm, pure and I/O-free: geometry, the task-space model, arm, segmentation,
learner examples, the planner and the similarity metric."""
