"""The run layer at the edge: it drives compiled learners and does all of a run's I/O.

- `seed_chunks`: `SeedChunks`, a learner vmapped over seeds, one compiled chunk of K updates
- `runner`: `train`, the chunk loop: logs, checkpoints, non-finite guard, resume, clean stop on
  signals, one line for a failed write (`write_errors`), divergence warnings (`divergence`)
- `checkpoints`: orbax checkpoints of the whole train state, last k plus the best
- `metrics_log`, `tensorboard`: per-seed chunk metrics to `metrics.jsonl` and TensorBoard
- `run_folder`, `config_io`: the run folder's files (and its lock) and the resolved config
- `run_config`: `RunConfig`, the run options (folder, cadence, display)
- `progress`, `stop_signal`: the progress display; Ctrl-C / SIGTERM handling
"""
