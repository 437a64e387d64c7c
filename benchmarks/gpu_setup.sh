#!/usr/bin/env bash
# Source on the GPU machine: installs the wheels carried in .wheels/ (mujoco, mjx, tyro, ...)
# into a temporary target and puts it and the project on PYTHONPATH. The GPU image has jax+CUDA,
# flax, optax, chex and orbax but no registry access; download the wheels here first with
#   pip download --only-binary=:all: --python-version 3.12 --platform manylinux_2_28_x86_64 \
#     --no-deps -d .wheels mujoco==3.17.0 mujoco-mjx==3.17.0 trimesh tyro docstring_parser \
#     typeguard shtab typing_extensions tensorboardX rich markdown-it-py mdurl pygments mediapy
# (36 MB; leave out imageio-ffmpeg: its 68 MB wheel alone passes the 64 MiB carry limit, and
# nothing run on the GPU writes video).
# Logs go to $OUT/setup.log (OUT defaults to gpu_out/); the device line is also printed.
OUT=${OUT:-gpu_out}
mkdir -p "$OUT"
target="$(mktemp -d)"
pip install -q --no-index --no-deps --target "$target" .wheels/*.whl > "$OUT/setup.log" 2>&1
mkdir -p "$target/hrl4in_jax"
# Mirror the package layout of an installed wheel (src/hrl4in_jax + envs + mjcf).
cp -r src/hrl4in_jax/. "$target/hrl4in_jax/"
cp -r envs "$target/hrl4in_jax/envs"
cp -r mjcf "$target/hrl4in_jax/mjcf"
export PYTHONPATH="$target${PYTHONPATH:+:$PYTHONPATH}"
export XLA_PYTHON_CLIENT_PREALLOCATE=false  # allocate what a run needs, not 75 % up front
# Compiled programs persist in .jax_cache (ignored, so kept between calls on one held machine), so
# a resumed run need not compile again (a door-hrl4in update takes about 65 s); a cached program
# is the executable compiled before, so its numbers are the same.
export JAX_COMPILATION_CACHE_DIR="$PWD/.jax_cache"
python -c "import jax, sys; print('python', sys.version.split()[0], 'jax', jax.__version__, jax.devices())" 2>&1 | tee -a "$OUT/setup.log"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2>&1 | tee -a "$OUT/setup.log"

source "$(dirname "${BASH_SOURCE[0]}")/return_runs.sh"  # return_run, run_complete, return_unfinished_units
