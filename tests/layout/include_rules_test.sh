#!/usr/bin/env bash
# The include-rule check passes on this tree, and fails on copies of it that each break one rule
# (so the check can fail, and names the file).
# usage: include_rules_test.sh SOURCE_ROOT
set -euo pipefail
root=$1
check="python3 $root/tests/layout/check_include_rules.py"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

$check "$root" || { echo "FAIL: the tree breaks an include rule"; exit 1; }

# Each case: the file to break, the include to add to it.
cases=(
  "server/service.cc|client/lib/voxelizer_client.h"
  "gpu/voxelizer.cc|grpcpp/grpcpp.h"
  "gpu/pass_plan.h|server/job_queue.h"
  "common/grid.cc|gpu/voxelizer.h"
  "common/mesh.h|io/mesh_loading.h"
  "gpu/cpu/cpu_slice_backend.cc|gpu/gl/gl_objects.h"
  "io/mesh_loading.cc|client/lib/upload_encoding.h"
  "client/lib/voxelizer_client.cc|client/cli/cli_options.h"
)
for case in "${cases[@]}"; do
  file=${case%%|*}
  include=${case#*|}
  copy="$work/tree"
  rm -rf "$copy"
  mkdir -p "$copy"
  for folder in common io rpc gpu client server; do cp -r "$root/$folder" "$copy/"; done
  echo "#include \"$include\"" >> "$copy/$file"
  if out=$($check "$copy" 2>&1); then
    echo "FAIL: $file including $include was not caught"
    failures=$((failures + 1))
  elif ! grep -q "^$file:[0-9]*: includes $include" <<< "$out"; then
    echo "FAIL: $file including $include: the report does not name it:"
    echo "$out"
    failures=$((failures + 1))
  else
    echo "ok: $(grep "^$file" <<< "$out")"
  fi
done
echo "$(( ${#cases[@]} - failures )) passed, $failures failed"
[ "$failures" -eq 0 ]
