#!/usr/bin/env bash
# One unit of the toy reproduction on the device machine, time-boxed to DEADLINE seconds:
#   ROWS="authors" FIRST_SEED=0 NUM_SEEDS=7 DEADLINE=570 bash experiments/toy_reproduction_gpu.sh
# (carry .wheels, and runs/toy_gpu to resume). ROWS are experiments/toy_reproduction.py's row
# names. SIGTERM makes the trainer stop after its chunk with a checkpoint. What comes back:
# $OUT/evals.tgz (the evaluated units, untar at the repository root; the table is made from
# them with --report-only) and, per unfinished unit, its run folder with its latest checkpoint as
# $OUT/runs_<row>_<unit>.tgz (split into .tgz.part0, ... over 16 MiB: `cat runs_*.tgz* | tar xz`
# here, then carry runs/toy_gpu; benchmarks/gpu_setup.sh, return_run) where it fits a carry
# beside .wheels (about 26 MB): a toy-hrl4in seed's train state is 30 MB raw (GRU 512 at both
# levels with their Adam moments), so a unit of its 7 seeds comes back only finished and must
# otherwise finish on the machine that holds it, in calls chained there.
set -u
DEADLINE=${DEADLINE:-570}
source benchmarks/gpu_setup.sh
# shellcheck disable=SC2086
timeout -s TERM -k 40 $((DEADLINE - SECONDS - 60)) python experiments/toy_reproduction.py \
  --rows ${ROWS:-authors} --first-seed "${FIRST_SEED:-0}" --num-seeds "${NUM_SEEDS:-7}" \
  --runs-dir runs/toy_gpu --out experiments/results/toy_like_for_like > "$OUT/repro.log" 2>&1
echo "exit $? at $SECONDS s"
grep -v " steps/s " "$OUT/repro.log" | tail -30
tar czf "$OUT/evals.tgz" experiments/results/toy_like_for_like/evals 2> /dev/null
return_unfinished_units runs/toy_gpu
