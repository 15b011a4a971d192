# Sourced by Testing/Fuzz/run.sh and `./bootstrap.sh sanitize`: what the
# sanitizer runs rely on, checked up front, and the checks that a leak-prone
# input leaks nothing (lenssim_check_no_leak).
#
# Why a symbolizer at all: LeakSanitizer matches a function-level suppression
# (`leak:Some::function`) against function names, and names the frames of
# any report, only through llvm-symbolizer (without one every frame reads
# `libfoo.so+0x50dabf`). Module-level entries (`leak:libOpenImageIO.so`) would
# not need it, but they would also hide a real leak of lenssim's own that
# passes through the library, so suppressions name functions where they can
# and the symbolizer is required.

# The package that brings a missing tool, for the message.
lenssim_require_tool() { # tool package why
  if ! command -v "$1" >/dev/null 2>&1; then
    echo "${0##*/}: '$1' is missing (Debian package '$2'): $3" >&2
    echo "${0##*/}: ./bootstrap.sh test installs it; or: apt-get install $2" >&2
    exit 1
  fi
}

lenssim_require_symbolizer() {
  lenssim_require_tool llvm-symbolizer llvm "LeakSanitizer needs it to name the functions its suppressions match"
  # Both the GCC (libasan) and the clang runtimes look for it on PATH; naming
  # it explicitly also makes a symbolizer that fails to start an error, not a
  # silent fallback to raw addresses.
  export ASAN_SYMBOLIZER_PATH
  ASAN_SYMBOLIZER_PATH=$(command -v llvm-symbolizer)
}

lenssim_require_fuzzer_runtime() {
  lenssim_require_tool clang clang "the fuzzers are built with clang's libFuzzer"
  local lib
  lib=$(clang -print-file-name=libclang_rt.fuzzer-x86_64.a 2>/dev/null || true)
  if [ ! -f "$lib" ]; then
    echo "${0##*/}: clang's libFuzzer runtime (libclang_rt.fuzzer-x86_64.a) is missing (Debian package 'libclang-rt-14-dev')" >&2
    echo "${0##*/}: ./bootstrap.sh test installs it; or: apt-get install libclang-rt-14-dev" >&2
    exit 1
  fi
}

# Runs COMMAND... (a sanitizer build reading an input that once leaked) with
# leak detection on (the suppressions of LSAN_OPTIONS name other libraries
# only): fails unless it exits
# EXPECTED and LeakSanitizer reports nothing.
#   lenssim_check_no_leak expected_exit command...
lenssim_check_no_leak() {
  local expected=$1
  shift
  local log rc
  log=$(mktemp)
  set +e
  ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=1" "$@" >"$log" 2>&1
  rc=$?
  set -e
  if grep -q "ERROR: LeakSanitizer" "$log" || [ "$rc" != "$expected" ]; then
    echo "leak check: '$*' exited $rc (expected $expected) or leaked:" >&2
    tail -40 "$log" >&2
    rm -f "$log"
    return 1
  fi
  echo "leak check: '$*' exited $rc, no leak"
  rm -f "$log"
}

