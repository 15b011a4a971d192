#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, ASan, UBSan) and runs each on its
# committed seed corpus. Without an argument (CI): a fixed seed and a fixed
# number of inputs each, about 20 s, the same inputs every time, so that a
# green run stays green. With SECONDS: random seeds for that long each, for
# hunting: Testing/Fuzz/run.sh 3600.
set -euo pipefail
cd "$(dirname "$0")/../.."
SECONDS_EACH=${1:-}
. Testing/sanitizer-tools.sh
# What the run relies on, checked before a twelve-minute run finds it missing.
lenssim_require_fuzzer_runtime
lenssim_require_symbolizer
cmake -S Testing/Fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang >/dev/null
cmake --build build-fuzz -j "$(nproc)" >/dev/null
export LSAN_OPTIONS=suppressions=$PWD/Testing/Fuzz/lsan.supp
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# A PNG cut short inside its pixels, on which OpenImageIO's reader leaked
# when libpng's read callback left by longjmp: lenssim's own reader (libpng
# directly, LensIO/ImageFormats.cxx) also leaves libpng by longjmp and must
# free everything, with no suppression to hide behind.
lenssim_check_no_leak 0 build-fuzz/FuzzImage Testing/Fuzz/canary/png-read-callback-leak
status=0
for pair in FuzzManifest:manifest FuzzZemax:zemax FuzzImage:image; do
  name=${pair%%:*}
  corpus=${pair##*:}
  work=build-fuzz/corpus-$corpus
  mkdir -p "$work"
  if [ -n "$SECONDS_EACH" ]; then
    limits="-max_total_time=$SECONDS_EACH"
    echo "fuzz: $name for ${SECONDS_EACH}s"
  else
    case $name in
      FuzzManifest) runs=200000 ;;
      FuzzZemax) runs=4000 ;;
      *) runs=300 ;;
    esac
    limits="-seed=1 -runs=$runs"
    # Fresh working corpus each time: only the committed seeds, so the run is
    # reproducible.
    rm -rf "$work"
    mkdir -p "$work"
    echo "fuzz: $name, $runs inputs from seed 1"
  fi
  # Full allocation stacks for the image fuzzer, so that the OpenImageIO
  # suppressions can match them (slower, hence not for the others).
  opts=""
  [ "$name" = FuzzImage ] && opts="fast_unwind_on_malloc=0"
  if ! (cd build-fuzz && ASAN_OPTIONS=$opts ./"$name" $limits -rss_limit_mb=4096 -timeout=10 \
        "../$work" "../Testing/Fuzz/corpus/$corpus" > "$name.log" 2>&1); then
    echo "fuzz: $name FAILED; the end of its log:" >&2
    tail -40 "build-fuzz/$name.log" >&2
    status=1
  else
    grep -E "^Done" "build-fuzz/$name.log" || true
  fi
done
exit $status
