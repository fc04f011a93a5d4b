#!/usr/bin/env bash
# Two engine_bench builds on one mesh, in alternating rounds, so that this VM's drift hits both
# alike: each round runs each build once (CPU backend, warm median of REPEAT jobs, total ms).
# usage: bench/side_by_side.sh MESH RES ROUNDS PREVIOUS_ENGINE_BENCH [THIS_ENGINE_BENCH]
#   e.g. bench/side_by_side.sh ../shared/data/meshes/bun_zipper.obj 256 5 /tmp/base/build/bench/engine_bench
# Prints each build's per-round figures, their median and the median ratio this / previous.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=$1 res=$2 rounds=$3 previous=$4 this=${5:-./build/bench/engine_bench}
repeat=${REPEAT:-20}
run() {
  "$1" "$mesh" -r "$res" --backend cpu --repeat "$repeat" --json |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["median_ms"]["total"])'
}
a=() b=()
for _ in $(seq "$rounds"); do
  a+=("$(run "$previous")")
  b+=("$(run "$this")")
done
python3 - "${a[*]}" "${b[*]}" <<'PY'
import statistics, sys
a = [float(x) for x in sys.argv[1].split()]
b = [float(x) for x in sys.argv[2].split()]
print("previous ms:", " ".join("%.1f" % x for x in a), " median %.1f" % statistics.median(a))
print("this ms:    ", " ".join("%.1f" % x for x in b), " median %.1f" % statistics.median(b))
print("median ratio this / previous: %.2f" % (statistics.median(b) / statistics.median(a)))
PY
