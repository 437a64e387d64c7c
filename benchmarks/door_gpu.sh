#!/usr/bin/env bash
# On the device machine: door-env figures time-boxed to DEADLINE seconds, as JSON lines in $OUT.
#   STEPS="bench learn" DEPTHS="16" ENVS="4096" DEADLINE=560 bash benchmarks/door_gpu.sh
# (carry .wheels). bench: benchmarks/door_training.py over DEPTHS × ENVS (the bare env and both
# presets) into $OUT/bench.jsonl; learn: benchmarks/door_learning_check.py, door-ppo then
# door-hrl4in, splitting the time left, into $OUT/learning.jsonl.
set -u
DEADLINE=${DEADLINE:-560}
source benchmarks/gpu_setup.sh
echo "commit ${COMMIT:-unknown}" | tee -a "$OUT/setup.log"
for step in ${STEPS:-bench learn}; do
  left=$((DEADLINE - SECONDS - 20))
  case "$step" in
    bench)
      # shellcheck disable=SC2086
      (cd benchmarks && timeout -s TERM -k 20 "$left" python door_training.py \
        --depths ${DEPTHS:-16} --envs ${ENVS:-4096} --min-seconds "${MIN_SECONDS:-3}" \
        ${BENCH_FLAGS:-}) > "$OUT/bench.jsonl" 2> "$OUT/bench.err"
      ;;
    learn)
      each=$((left / 2 - 15))
      timeout -s TERM -k 20 "$left" python benchmarks/door_learning_check.py --seconds "$each" \
        --runs /tmp/door_check > "$OUT/learning.jsonl" 2> "$OUT/learning.err"
      ;;
  esac
  echo "$step: exit $? at $SECONDS s"
done
tail -n 12 "$OUT"/*.jsonl
