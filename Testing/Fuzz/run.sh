#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, ASan, UBSan) and runs each for
# SECONDS seconds (default 20) on its committed seed corpus. CI runs it with
# the default; for a long run: Testing/Fuzz/run.sh 3600.
set -euo pipefail
cd "$(dirname "$0")/../.."
SECONDS_EACH=${1:-20}
cmake -S Testing/Fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang >/dev/null
cmake --build build-fuzz -j "$(nproc)" >/dev/null
export LSAN_OPTIONS=suppressions=$PWD/Testing/Fuzz/lsan.supp
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
status=0
for pair in FuzzManifest:manifest FuzzZemax:zemax FuzzImage:image; do
  name=${pair%%:*}
  corpus=${pair##*:}
  work=build-fuzz/corpus-$corpus
  mkdir -p "$work"
  echo "fuzz: $name for ${SECONDS_EACH}s"
  # Full allocation stacks for the image fuzzer, so that the OpenImageIO
  # suppressions can match them (slower, hence not for the others).
  opts=""
  [ "$name" = FuzzImage ] && opts="fast_unwind_on_malloc=0"
  if ! (cd build-fuzz && ASAN_OPTIONS=$opts ./"$name" -max_total_time="$SECONDS_EACH" -rss_limit_mb=4096 -timeout=10 \
        "../$work" "../Testing/Fuzz/corpus/$corpus" > "$name.log" 2>&1); then
    echo "fuzz: $name FAILED; the end of its log:" >&2
    tail -40 "build-fuzz/$name.log" >&2
    status=1
  else
    grep -E "^Done" "build-fuzz/$name.log" || true
  fi
done
exit $status
