#!/usr/bin/env bash
# Write the error-map programs map<N>_<mode>.nc from cl/map<N>.csv with
# pivot post (the DPP programs are the postprocessor's work, as on a real
# shop floor; the other three modes use the controller's kinematics).
# Usage: programs/errormap/post_all.sh [path/to/pivot]
# R of the probing cycle = sphere radius 12.7 + calibrated stylus radius 2.99.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
pivot="${1:-$here/../../build/tools/pivot}"
modes=(dpp rtdfo rtcp tw)
for m in 1 2 3 4; do
  for k in 0 1 2 3; do
    mode=${modes[$k]}
    "$pivot" post "$here/cl/map$m.csv" --machine bc-trunnion --mode "$mode" \
      --probe 9810 --probe-radius 15.69 --probe-clearance 3 --probe-feed 200 \
      --program-number $((100 + 10 * m + k)) --title "ERROR MAP $m - $mode" \
      -o "$here/map${m}_${mode}.nc"
  done
done
