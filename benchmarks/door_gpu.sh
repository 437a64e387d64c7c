#!/usr/bin/env bash
# On the device machine: door-env figures time-boxed to DEADLINE seconds, as JSON lines in $OUT.
#   STEP=learn DEADLINE=560 bash benchmarks/door_gpu.sh    (carry .wheels)
#   STEP=bench DEPTHS="16" ENVS="256 4096" bash benchmarks/door_gpu.sh
# learn: benchmarks/door_learning_check.py, door-ppo then door-hrl4in, SECONDS_EACH apiece;
# bench: benchmarks/door_training.py over DEPTHS × ENVS (bare env and both presets).
set -u
DEADLINE=${DEADLINE:-560}
STEP=${STEP:-learn}
source benchmarks/gpu_setup.sh
echo "commit ${COMMIT:-unknown}" | tee -a "$OUT/setup.log"
left=$((DEADLINE - SECONDS - 20))
case "$STEP" in
  learn)
    each=${SECONDS_EACH:-$((left / 2 - 15))}
    timeout -s TERM -k 20 "$left" python benchmarks/door_learning_check.py --seconds "$each" \
      --runs /tmp/door_check > "$OUT/learning.jsonl" 2> "$OUT/learning.err"
    ;;
  bench)
    # shellcheck disable=SC2086
    (cd benchmarks && timeout -s TERM -k 20 "$left" python door_training.py --depths ${DEPTHS:-16} \
      --envs ${ENVS:-256 4096} --min-seconds "${MIN_SECONDS:-3}" ${BENCH_FLAGS:-}) \
      > "$OUT/bench.jsonl" 2> "$OUT/bench.err"
    ;;
esac
echo "exit $? at $SECONDS s"
tail -n 30 "$OUT"/*.jsonl
