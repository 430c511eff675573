#!/usr/bin/env bash
# Bit-identity fingerprints of the figures a user reads: `ftw evaluate --json` of every
# example robot and `result.json` of the quick example design jobs, with the fields that
# measure time (and nothing else) removed. Run it with the binary before and after a
# change that must not move any figure, then compare the two digest lists:
#
#   tests/fingerprint/run.sh OLD_BIN out/fp-old
#   tests/fingerprint/run.sh NEW_BIN out/fp-new
#   diff out/fp-old/digests.txt out/fp-new/digests.txt     # empty: every figure identical
#
# FTW_FP_QUICK=1 skips the two slow ones (arm7-general 66 s, case4 design 145 s on two
# cores). About 6 minutes on the 2-core machine otherwise. arm8-general is evaluated at
# grid 0.5 and 2 orientations (its defaults take hours).
set -euo pipefail
bin=${1:?usage: run.sh FTW_BINARY OUT_DIR}
out=${2:?usage: run.sh FTW_BINARY OUT_DIR}
cd "$(dirname "$0")/../.."
bin=$(realpath "$bin")
mkdir -p "$out"
out=$(realpath "$out")
quick=${FTW_FP_QUICK:-0}

# Drops the wall-clock fields: "seconds" at any depth (evaluate --json, --cost) and the
# timing keys of a result.
strip() {
  python3 -c '
import json, sys
TIME = {"seconds", "wall_seconds", "cpu_seconds", "elapsed_seconds", "timings"}
def clean(v):
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items() if k not in TIME}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v
print(json.dumps(clean(json.load(sys.stdin)), sort_keys=True, indent=1))
'
}

: > "$out/digests.txt"
for robot in examples/*.toml; do
  name=$(basename "$robot" .toml)
  if [ "$quick" = 1 ] && [ "$name" = arm7-general ]; then continue; fi
  # arm8-general at the defaults takes hours (BENCHMARKS.md): a coarse grid.
  extra=()
  if [ "$name" = arm8-general ]; then extra=(--grid 0.5 --orientations 2); fi
  "$bin" evaluate "$robot" --json "${extra[@]}" | strip > "$out/evaluate-$name.json"
  echo "evaluate $name $(sha256sum < "$out/evaluate-$name.json" | cut -c1-16)" | tee -a "$out/digests.txt"
done
for job in examples/jobs/planar3-limits.toml examples/jobs/e2e.toml tests/jobs/farm.toml \
           examples/jobs/case1-planar3.toml examples/jobs/case4-planar4-pose.toml; do
  name=$(basename "$job" .toml)
  if [ "$quick" = 1 ] && [ "$name" = case4-planar4-pose ]; then continue; fi
  rm -rf "$out/design-$name"
  "$bin" design "$job" --out "$out/design-$name" > /dev/null 2>&1
  strip < "$out/design-$name/result.json" > "$out/design-$name.json"
  for f in best.toml best.urdf; do
    echo "design $name $f $(sha256sum < "$out/design-$name/$f" | cut -c1-16)" | tee -a "$out/digests.txt"
  done
  echo "design $name result.json $(sha256sum < "$out/design-$name.json" | cut -c1-16)" | tee -a "$out/digests.txt"
done
