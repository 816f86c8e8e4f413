#!/bin/sh
# The full validation design run seed by seed, committing as it goes: pass N runs the plan's
# first N seeds (only seed N-1 is new; the stores hold the others), re-writes the outputs from
# every run finished so far, and commits the folder. Interrupted, it loses at most the seed in
# progress (its finished runs are in the stores); started again, it runs nothing twice.
#
#   sh experiments/validation/run_staged.sh [FIRST] [LAST] [OUT]
#   (defaults: 1 20 experiments/validation/reference20; run from the repository's root)
set -eu
first=${1:-1}
last=${2:-20}
out=${3:-experiments/validation/reference20}
for n in $(seq "$first" "$last"); do
    start=$(date +%s)
    nice -n 19 marsbullet reproduce validation --seeds "$n" --out "$out" --workers 2
    took=$(( $(date +%s) - start ))
    git add -- "$out"
    git commit -q -m "Validation study (20-seed design), pass $n: seeds 0-$((n - 1)) run, seed $((n - 1)) took ${took} s of wall on 2 workers; outputs re-written from every finished run" -- "$out"
done
