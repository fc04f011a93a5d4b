#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) in build-fuzz/ and runs each for
# FUZZ_SECONDS (default 60) from a seed corpus of real files: the test meshes' Draco files, Draco
# encodings of the OBJ test meshes (draco_encoder), requests and RLE runs written by
# tests/fuzz/make_seeds.py.
# Any crash, leak, timeout or sanitizer report fails the script; the reproducer is left in
# build-fuzz/artifacts/. Figures (executions, time) are printed per target. FUZZ_SEED (default
# 1) fixes libFuzzer's seed, so a run can be repeated (as far as timing allows).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --fuzz
seconds=${FUZZ_SECONDS:-60}
build=build-fuzz
CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVOXEL_FUZZ=ON > /dev/null
cmake --build "$build" -j "${JOBS:-$(nproc)}" --target mesh_decoding_fuzzer request_options_fuzzer rle_decoding_fuzzer
corpus=$build/corpus
mkdir -p "$corpus/mesh" "$corpus/request" "$corpus/rle" "$build/artifacts"
cp tests/data/*.drc "$corpus/mesh/"
# Both of Draco's mesh codings (sequential at level 0, edgebreaker at 10) and a point cloud
# (which validation must refuse) of each OBJ test mesh.
for obj in tests/data/*.obj; do
  name=$(basename "$obj" .obj)
  draco_encoder -i "$obj" -o "$corpus/mesh/$name-sequential.drc" -cl 0 > /dev/null
  draco_encoder -i "$obj" -o "$corpus/mesh/$name-edgebreaker.drc" -cl 10 > /dev/null
  draco_encoder -i "$obj" -o "$corpus/mesh/$name-points.drc" -point_cloud > /dev/null
done
"${PYTHON:-/usr/bin/python3}" tests/fuzz/make_seeds.py "$corpus/request" "$corpus/rle"
status=0
for target in mesh_decoding request_options rle_decoding; do
  case $target in
    mesh_decoding) dir=$corpus/mesh ;;
    request_options) dir=$corpus/request ;;
    rle_decoding) dir=$corpus/rle ;;
  esac
  log=$build/$target.log
  if "$build/tests/fuzz/${target}_fuzzer" "$dir" -max_total_time="$seconds" -seed="${FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2048 \
       -max_len=65536 -artifact_prefix="$build/artifacts/$target-" -print_final_stats=1 > "$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz: $target: ${seconds} s, $runs executions, no crash"
  else
    echo "fuzz: $target FAILED (log $log, reproducer in $build/artifacts/):"
    grep -E 'ERROR|SUMMARY|deadly|Test unit written' "$log" | head -10
    status=1
  fi
done
exit $status
