#!/usr/bin/env bash
# One unit of the door reproduction on the device machine, time-boxed to DEADLINE seconds:
#   ROWS="hrl4in" FIRST_SEED=0 NUM_SEEDS=5 DEADLINE=570 bash experiments/door_reproduction_gpu.sh
# (carry .wheels, and runs/door_gpu to resume). ROWS are experiments/door_reproduction.py's row
# names. SIGTERM makes the trainer stop after its chunk with a checkpoint. What comes back:
# $OUT/results.tgz (the evaluated units and their figures, untar at the repository root; the
# table is made from them with --report-only) and, per unfinished unit, its run folder with its
# latest checkpoint as $OUT/runs_<row>_<unit>.tgz, split into .tgz.part0, part1, ... over 16 MiB
# (benchmarks/gpu_setup.sh, return_run) where it fits a carry beside .wheels. A unit needs more than
# one call (one seed of 50M env steps at 4096 envs takes about 11 minutes on an H100): the next
# call on the same machine finds runs/door_gpu still there; on a new one, `cat
# runs_<row>_<unit>.tgz* | tar xz` here first and carry runs/door_gpu. At the presets' 4096 envs a
# seed's checkpoint (about 84 MB compressed for door-hrl4in, most of it the MJX env states and
# both levels' Adam moments) is over what a call carries, so a door unit is not returned and must
# finish on the machine that holds it: run NUM_SEEDS=1 units in calls chained on one machine.
set -u
DEADLINE=${DEADLINE:-570}
source benchmarks/gpu_setup.sh
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl  # the MP4 of each unit's best seed
# shellcheck disable=SC2086
timeout -s TERM -k 40 $((DEADLINE - SECONDS - 60)) python experiments/door_reproduction.py \
  --rows ${ROWS:-hrl4in} --first-seed "${FIRST_SEED:-0}" --num-seeds "${NUM_SEEDS:-5}" \
  ${ARGS:-} --runs-dir runs/door_gpu --out experiments/results/door > "$OUT/repro.log" 2>&1
echo "exit $? at $SECONDS s"
grep -v " steps/s " "$OUT/repro.log" | tail -30
tar czf "$OUT/results.tgz" experiments/results/door 2> /dev/null
return_unfinished_units runs/door_gpu
