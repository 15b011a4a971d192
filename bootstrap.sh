#!/usr/bin/env bash
# lenssim's one entry point for a fresh Debian 12 machine:
#   ./bootstrap.sh run    install what is missing, build (Release), run the main job
#   ./bootstrap.sh test   install what is missing, build, pass the whole test suite
#   ./bootstrap.sh build  install what is missing, build
#   ./bootstrap.sh sanitize  the whole suite under ASan and UBSan (slow)
# Needs root (or sudo) only when Debian packages are missing.
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(cmake g++ make pkg-config libvtk9-dev libopenimageio-dev libopenexr-dev libpng-dev libdeflate-dev libglm-dev libfftw3-dev libeigen3-dev
  nlohmann-json3-dev libcli11-dev libtbb-dev libgtest-dev libbenchmark-dev libx11-dev xvfb xauth
  libavcodec-dev libavformat-dev libswscale-dev libavutil-dev libassimp-dev
  openmpi-bin libopenmpi-dev)
# Only the test suite needs these: real models to import, clang and its
# libFuzzer runtime for the fuzzers, llvm-symbolizer (package llvm) so that
# LeakSanitizer can name the functions its suppressions match, and
# scikit-image (Debian's Python), the independent reference of the study
# figures' similarity index. Every other tool the test command runs
# (xvfb-run, xauth, ctest, mpirun) is in PACKAGES above.
TEST_PACKAGES=(assimp-testmodels clang libclang-rt-14-dev llvm python3-skimage)
BUILD_DIR=${LENSSIM_BUILD_DIR:-build}
JOBS=${LENSSIM_JOBS:-$(nproc)}

install_missing() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "bootstrap: installing Debian packages: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

build() { # [target]: everything by default
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD_DIR" -j "$JOBS" ${1:+--target "$1"}
}

case "${1:-run}" in
  build)
    install_missing "${PACKAGES[@]}"
    build
    ;;
  run)
    install_missing "${PACKAGES[@]}"
    # The main job needs lenssim alone, not the tests and benchmarks.
    build lenssim
    shift || true
    # The main job: the built-in optometry scene through the built-in
    # progressive lens, into ./lenssim-out/ (a private Xvfb if no display).
    "$BUILD_DIR/Application/lenssim" "$@"
    ;;
  test)
    install_missing "${PACKAGES[@]}" "${TEST_PACKAGES[@]}"
    build
    log="$BUILD_DIR/ctest-output.log"
    # Render tests need an X display; CI has none, so the suite runs under a
    # private Xvfb. A test that still skipped (exit 125) fails the run.
    set +e
    if [ -z "${DISPLAY:-}" ] && command -v xvfb-run >/dev/null; then
      xvfb-run -a -s "-screen 0 1600x1200x24 -noreset" ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" 2>&1 | tee "$log"
    else
      ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" 2>&1 | tee "$log"
    fi
    rc=${PIPESTATUS[0]}
    set -e
    if grep -q -E "\*\*\*Skipped|Not Run" "$log"; then
      echo "bootstrap: some tests were skipped (no display?); that counts as a failure" >&2
      exit 1
    fi
    [ "$rc" -eq 0 ] || exit "$rc"
    # The libFuzzer harnesses (clang, ASan, UBSan): a fixed seed and number
    # of inputs each (about 20 s), the same every run.
    Testing/Fuzz/run.sh
    # The whole suite once more under ASan and UBSan (about 8 minutes from a
    # clean clone); LENSSIM_SKIP_SANITIZE=1 leaves it out of a quick local run.
    if [ "${LENSSIM_SKIP_SANITIZE:-0}" != 1 ]; then
      "$0" sanitize
    fi
    ;;
  sanitize)
    # The whole test suite built with AddressSanitizer and
    # UndefinedBehaviorSanitizer (GCC), under Xvfb; Mesa and X11 leaks are
    # suppressed (Testing/sanitizer-suppressions.txt says why).
    install_missing "${PACKAGES[@]}" "${TEST_PACKAGES[@]}"
    . Testing/sanitizer-tools.sh
    lenssim_require_symbolizer
    lenssim_require_tool xvfb-run xvfb "the sanitizer run renders under a private X server"
    cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer" \
      -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
    cmake --build build-asan -j "$JOBS"
    export LSAN_OPTIONS="suppressions=$PWD/Testing/sanitizer-suppressions.txt:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$PWD/Testing/sanitizer-suppressions-ubsan.txt"
    # (fast_unwind_on_malloc=0 would deadlock in libgcc when llvmpipe JIT-registers
    # its frames, so the default fast unwinder it is.) Executables that render
    # keep libraries loaded (Application/SanitizerDlcloseShim.h) so that Mesa's
    # leaks can be named and suppressed; all 197 tests pass with leak
    # detection on (LENSSIM_LEAKS_IN_RENDER_TESTS=1). By default the tests
    # that render run with it off: LeakSanitizer's own tracer crashed once
    # (signal 11) at the exit of a render in a clean-clone run, and CI must
    # not turn red at random. ASan and UBSan check them either way.
    # lenssim refusing a truncated PNG (the fuzzers' canary without its first
    # byte, which only picks the fuzzer's file extension; OpenImageIO's reader
    # leaked on it) exits 1 and leaks nothing: its PNG reader leaves libpng by
    # longjmp (Documentation/Robustness.md).
    leaky=$(mktemp --suffix=.png)
    tail -c +2 Testing/Fuzz/canary/png-read-callback-leak >"$leaky"
    lenssim_check_no_leak 1 \
      build-asan/Application/lenssim apply --lens Data/Lenses/paper --color "$leaky" \
      --depth Data/Images/testcard-depth.exr --fov-h 20 --out "$leaky.out.png"
    rm -f "$leaky" "$leaky.out.png"
    set +e
    # allocator_may_return_null: a model importer's failed malloc returns
    # null to assimp (which reports it) instead of ending the import child
    # with a report (Documentation/Robustness.md).
    ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1" xvfb-run -a -s "-screen 0 1600x1200x24 -noreset" \
      ctest --test-dir build-asan --output-on-failure -j "$JOBS" -E "^Bench" -LE "display|cli"
    rc1=$?
    ASAN_OPTIONS="detect_leaks=${LENSSIM_LEAKS_IN_RENDER_TESTS:-0}:allocator_may_return_null=1" xvfb-run -a -s "-screen 0 1600x1200x24 -noreset" \
      ctest --test-dir build-asan --output-on-failure -j "$JOBS" -L "display|cli"
    rc2=$?
    set -e
    [ "$rc1" -eq 0 ] && [ "$rc2" -eq 0 ]
    ;;
  *)
    echo "usage: $0 [run|test|build|sanitize]" >&2
    exit 2
    ;;
esac
