#!/usr/bin/env bash
# The GPU measurements of RESULTS.md in one time-boxed call on the device machine:
#   DEADLINE=480 [PARTS="1 2 3 4"] bash benchmarks/gpu_sweep.sh   (carry .wheels; results in $OUT)
# Each benchmark is capped by what is left of DEADLINE seconds, most-wanted first, so a short
# call still returns the headline figures; JSON lines go to $OUT/bench.jsonl.
set -u
DEADLINE=${DEADLINE:-480}
source benchmarks/gpu_setup.sh
J="$OUT/bench.jsonl"
T=benchmarks/train_throughput.py
SGD=(--num-steps 128 --updates-per-call 1 --peak-tflops 495)

capped() {  # capped SECONDS CMD...: runs CMD for at most SECONDS, or what DEADLINE leaves
  local t=$1; shift
  local left=$((DEADLINE - SECONDS))
  [ "$t" -gt "$left" ] && t=$left
  if [ "$t" -lt 15 ]; then echo "== skipped: $*" >&2; return; fi
  echo "== $SECONDS s (cap $t s): $*" >&2
  timeout -s TERM -k 10 "$t" "$@"
}
bench() {  # JSON lines only into $J (mujoco-mjx prints its optional-import notices to stdout)
  capped "$1" python "${@:2}" 2>>"$OUT/err.log" | grep --line-buffered '^{' | tee -a "$J"
}

# Four parts (PARTS="1 2 3 4" by default; a short call runs one, e.g. PARTS=1): 1 = the door
# env's small-batch points (batch 1, 64 and 1024 at every depth; 16x16 and 32x32 at 4096 and
# 65536); 2 = the door env at 16384 at every depth, and the depth caster alone; 3 = HRL4IN at
# 16384 envs in 4 minibatches with 4 and 1 epochs (the two split an update into rollout and SGD),
# and 32768 envs in 8 minibatches; 4 = HRL4IN in 2 minibatches (8192-row GRU matmuls), the GRU
# scan unrolled, flat PPO at 1024 and 16384 envs. RESULTS.md's door ablations are
# `benchmarks/door_env.py --batches 16384 --ablations`.
PARTS=${PARTS:-1 2 3 4}
for part in $PARTS; do
  case $part in
  1)
    bench 280 benchmarks/door_env.py --batches 1 64 1024 --depths 0 16 32 64 --steps 20
    bench 100 benchmarks/door_env.py --batches 4096 65536 --depths 16 32 --steps 20
    ;;
  2)
    bench 110 benchmarks/door_env.py --batches 16384 --depths 0 16 32 64 --steps 20
    bench 45 benchmarks/depth_raycast.py --resolutions 16 64 --batch 16384
    ;;
  3)
    bench 50 $T --algo hrl4in --envs 16384 --gru 512 --minibatches 4 "${SGD[@]}" --min-seconds 3
    bench 50 $T --algo hrl4in --envs 16384 --gru 512 --minibatches 4 "${SGD[@]}" --epochs 1 \
      --min-seconds 3
    bench 60 $T --algo hrl4in --envs 32768 --gru 512 --minibatches 8 "${SGD[@]}" --min-seconds 3
    ;;
  4)
    bench 50 $T --algo hrl4in --envs 16384 --gru 512 --minibatches 2 "${SGD[@]}" --min-seconds 3
    bench 50 $T --algo hrl4in --envs 16384 --gru 512 --minibatches 4 --gru-unroll 4 "${SGD[@]}" \
      --min-seconds 3
    bench 60 $T --algo hrl4in --envs 32768 --gru 512 --minibatches 8 --gru-unroll 4 "${SGD[@]}" \
      --min-seconds 3
    bench 60 $T --algo ppo --envs 1024 16384 --gru 512 --minibatches 8 "${SGD[@]}" --min-seconds 1
    ;;
  esac
done
echo "== done at $SECONDS s" >&2
