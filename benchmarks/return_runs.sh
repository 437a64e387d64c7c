#!/usr/bin/env bash
# Sourced by gpu_setup.sh: run folders back from the device machine through $OUT, within what a
# call returns (8 files, 16 MiB each, 64 MiB in all).

# return_run FOLDER NAME: a run folder as $OUT/NAME.tgz with only its latest checkpoint (all a
# resume needs), split into NAME.tgz.part0, part1, ... where over the 16 MiB a returned file may
# have (8 files and 64 MiB in all come back). Here: `cat NAME.tgz* | tar xz` at the repository
# root, then carry the folder with .wheels (36 MB) to continue it: one GRU-512 door seed (24 MB)
# fits the 64 MiB a call carries, several do not.
return_run() {
  local folder=${1%/} name=$2 latest step
  local skip=()
  latest=$(ls "$folder/checkpoints" 2> /dev/null | grep -E '^[0-9]+$' | sort -n | tail -n 1)
  for step in "$folder"/checkpoints/*; do
    [ "$(basename "$step")" = "$latest" ] || skip+=(--exclude="$step")
  done
  tar czf "$OUT/$name.tgz" "${skip[@]}" "$folder"
  if [ "$(stat -c %s "$OUT/$name.tgz")" -ge 16000000 ]; then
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
