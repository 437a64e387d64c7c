#!/usr/bin/env bash
# Sourced by gpu_setup.sh: run folders back from the device machine through $OUT, within what a
# call returns (8 files, 16 MiB each, 64 MiB in all) and can carry back (64 MiB with .wheels).

# return_run FOLDER NAME: a run folder as $OUT/NAME.tgz with only its latest checkpoint (all a
# resume needs), split into NAME.tgz.part0, part1, ... where over the 16 MiB a returned file may
# have. Here: `cat NAME.tgz* | tar xz` at the repository root, then carry the folder with .wheels
# to continue it. An archive over RETURN_LIMIT bytes (by default what a call can carry beside
# .wheels and the working tree: 64 MiB - .wheels - 4 MB) is not returned, since it could not be
# carried back and its parts would crowd out the call's other files; a line on stderr names it,
# and the run continues only on the machine that holds it (a door run at 4096 envs: a door-hrl4in
# seed's checkpoint is about 84 MB compressed).
return_run() {
  local folder=${1%/} name=$2 latest step size wheels limit
  local skip=()
  latest=$(ls "$folder/checkpoints" 2> /dev/null | grep -E '^[0-9]+$' | sort -n | tail -n 1)
  for step in "$folder"/checkpoints/*; do
    [ "$(basename "$step")" = "$latest" ] || skip+=(--exclude="$step")
  done
  tar czf "$OUT/$name.tgz" "${skip[@]}" "$folder"
  size=$(stat -c %s "$OUT/$name.tgz")
  wheels=$(du -sb .wheels 2> /dev/null | cut -f1)
  limit=${RETURN_LIMIT:-$((64 * 2 ** 20 - ${wheels:-0} - 4000000))}
  if [ "$size" -gt "$limit" ]; then
    rm "$OUT/$name.tgz"
    echo "return_run: $folder not returned: $size bytes compressed, over the $limit that can be carried back; it continues only on this machine" >&2
  elif [ "$size" -ge 16000000 ]; then
    split -b 15000000 -d -a 1 "$OUT/$name.tgz" "$OUT/$name.tgz.part" && rm "$OUT/$name.tgz"
  fi
}

# run_complete FOLDER: whether the run in FOLDER finished (its summary says "complete").
run_complete() {
  grep -qs '"complete"' "$1/summary.json"
}

# return_unfinished_units RUNS: each unfinished unit folder RUNS/<row>/<unit>/ of a reproduction
# through return_run, as runs_<row>_<unit>.
return_unfinished_units() {
  local unit
  for unit in "$1"/*/*/; do
    run_complete "$unit" && continue
    return_run "$unit" "runs_$(basename "$(dirname "$unit")")_$(basename "$unit")"
  done
}
