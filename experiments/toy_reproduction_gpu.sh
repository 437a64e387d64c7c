#!/usr/bin/env bash
# The 7 + 7-seed toy reproduction on the device machine, time-boxed to DEADLINE seconds:
#   DEADLINE=570 bash experiments/toy_reproduction_gpu.sh      (carry .wheels and runs/toy_gpu)
# HRL_PRESET picks the HRL4IN preset (default toy-hrl4in-decay, the committed table's).
# SIGTERM makes the trainer stop after its chunk with a checkpoint; the run folders come back as
# $OUT/runs_toy_gpu_<group>.tgz (one per group: a file comes back only under 16 MiB), so the next
# call (carrying runs/toy_gpu, after `tar xzf` of each) resumes where this one stopped.
set -u
DEADLINE=${DEADLINE:-570}
HRL_PRESET=${HRL_PRESET:-toy-hrl4in-decay}
source benchmarks/gpu_setup.sh
timeout -s TERM -k 40 $((DEADLINE - SECONDS - 60)) python experiments/toy_reproduction.py \
  --hrl-preset "$HRL_PRESET" --ppo-preset toy-quick --runs-dir runs/toy_gpu \
  --out experiments/results/toy > "$OUT/repro.log" 2>&1
echo "exit $? at $SECONDS s"
grep -v " steps/s " "$OUT/repro.log" | tail -30
tar czf "$OUT/results_toy.tgz" experiments/results/toy  # $OUT returns at most 8 files
for group in runs/toy_gpu/*/; do
  tar czf "$OUT/runs_toy_gpu_$(basename "$group").tgz" "$group"
done
