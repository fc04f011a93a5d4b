#!/usr/bin/env bash
# The test command: installs the Debian packages, builds, and runs every test (ctest).
# On a machine without a GPU the GL tests run on Mesa's llvmpipe through headless EGL.
# SANITIZE=1: ASan+UBSan build in build-asan/, every test, leaks checked (Mesa's suppressed).
# SANITIZE=thread: TSan build in build-tsan/ of the tests labelled tsan only (gl_tests,
# engine_tests, server_tests: the context pool, the engine, GL vs CPU, the server and its
# queue), with tests/server/tsan_grpc.supp: Mesa's races, and every report with a frame in
# Debian's gRPC, protobuf or Abseil, which are not instrumented (TSan cannot see their locks;
# see that file for what this leaves unchecked).
# Then (normal builds only) deploy/container-test.sh: the image is built and run for real with
# podman or docker. CONTAINER_TEST=0 leaves it out.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
if [ "${SANITIZE:-0}" = thread ]; then
  TARGETS=${TARGETS:-engine_tests gl_tests server_tests} bash scripts/build.sh
else
  bash scripts/build.sh
fi
build_dir=${BUILD_DIR:-build}
case "${SANITIZE:-0}" in
  1)
    build_dir=${BUILD_DIR:-build-asan}
    # Options given in the environment already come last and win.
    export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
    export LSAN_OPTIONS="suppressions=$PWD/tests/lsan_mesa.supp:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
    ;;
  thread)
    build_dir=${BUILD_DIR:-build-tsan}
    # history_size=7 (the most): TSan then still has the stack of an earlier access made deep in
    # a gRPC thread (a reply being serialized), so the suppressions below can see its gRPC frames;
    # with the default, such a report came with "failed to restore the stack" and no frame to
    # match (FaultInjectionTest.ClientKilledMidStreamGivesBackItsSlotAndMemory, 3 runs in 8).
    export TSAN_OPTIONS="suppressions=$PWD/tests/server/tsan_grpc.supp:halt_on_error=1:second_deadlock_stack=1:history_size=7${TSAN_OPTIONS:+:$TSAN_OPTIONS}"
    ;;
esac
ctest_args=()
[ "${SANITIZE:-0}" = thread ] && ctest_args=(-L tsan)
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! ctest --test-dir "$build_dir" --output-on-failure -j "${JOBS:-2}" --timeout 600 "${ctest_args[@]}" \
    2>&1 | tee "$log"; then
  # LeakSanitizer's stop-the-world tracer itself sometimes segfaults at exit while threads wind
  # down (google/sanitizers#1353): the test has passed and no leak is reported. Such tests, and
  # only when every failure shows that crash, run once more; anything else fails at once.
  failed=$(wc -l < "$build_dir/Testing/Temporary/LastTestsFailed.log")
  tracer_crashes=$(grep -c 'LeakSanitizer has encountered a fatal error' "$log" || true)
  if [ "${SANITIZE:-0}" != 1 ] || [ "$tracer_crashes" -lt "$failed" ]; then
    exit 1
  fi
  echo "=== $failed test(s) failed only by LeakSanitizer's tracer crash; running them again"
  ctest --test-dir "$build_dir" --output-on-failure --timeout 600 --rerun-failed
fi
if [ "${SANITIZE:-0}" = 0 ] && [ "${CONTAINER_TEST:-1}" != 0 ]; then
  bash deploy/container-test.sh
fi
