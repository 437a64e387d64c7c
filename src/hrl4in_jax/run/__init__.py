"""The run layer at the edge: checkpoints, logs, progress display, devices."""
