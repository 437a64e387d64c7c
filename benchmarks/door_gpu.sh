#!/usr/bin/env bash
# On the device machine: door-env figures time-boxed to DEADLINE seconds, as JSON lines in $OUT.
#   STEPS="bench learn" DEPTHS="16" ENVS="4096" DEADLINE=560 bash benchmarks/door_gpu.sh
# (carry .wheels). bench: benchmarks/door_training.py over DEPTHS × ENVS (the bare env and both
# presets) into $OUT/bench.jsonl; learn: benchmarks/door_learning_check.py, the runs of RUNS
# (';'-separated `PRESET` or `LABEL=PRESET FLAGS...`; door-ppo and door-hrl4in by default) side
# by side for the time left, into $OUT/learning.jsonl, their folders in runs/door_check; a second
# call continues them: on the same machine, or on a new one after `cat check_<run>.tgz* | tar xz`
# here with runs/door_check carried beside .wheels (each unfinished run comes back as
# $OUT/check_<run>.tgz[.partN], its latest checkpoint only, where it fits a carry: at the
# presets' 4096 envs none does, a door-hrl4in checkpoint being about 84 MB compressed, so such a
# run continues only on the machine that holds it). eval: each run folder of the learning check
# on EPISODES (500) sampled and greedy episodes, into $OUT/eval_<run>.json and
# $OUT/eval_<run>_greedy.json, and its policy file (seed 0, about 13 MB for door-hrl4in, for
# `hrl4in_jax.load_policy` here) into $OUT/policy_<run>.npz.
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
      rc=$?
      ;;
    learn)
      # the check itself waits up to 120 s after its SIGTERMs for each run's last chunk
      IFS=';' read -r -a runs <<< "${RUNS:-door-ppo;door-hrl4in}"
      timeout -s TERM -k 20 "$left" python benchmarks/door_learning_check.py \
        --seconds $((left - 130)) --runs runs/door_check "${runs[@]}" \
        > "$OUT/learning.jsonl" 2> "$OUT/learning.err"
      rc=$?
      for run in runs/door_check/*/; do
        run_complete "$run" || return_run "$run" "check_$(basename "$run")"
      done
      ;;
    eval)
      for run in runs/door_check/*/; do
        label=$(basename "$run")
        for mode in sampled greedy; do
          out="$OUT/eval_${label}$([ $mode = greedy ] && echo _greedy).json"
          # shellcheck disable=SC2046
          timeout -s TERM -k 20 $((DEADLINE - SECONDS - 20)) python -m hrl4in_jax.evaluate \
            "$run" --episodes "${EPISODES:-500}" --seed-index 0 --out "$out" \
            $([ $mode = greedy ] && echo --greedy || echo --policy-out "$OUT/policy_$label.npz") \
            2>> "$OUT/eval.err" | tail -n 3
          rc=${PIPESTATUS[0]}
        done
      done
      ;;
  esac
  echo "$step: exit ${rc:-?} at $SECONDS s"
done
tail -n 12 "$OUT"/*.jsonl 2> /dev/null
