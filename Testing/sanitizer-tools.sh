# Sourced by Testing/Fuzz/run.sh and `./bootstrap.sh sanitize`: what the
# sanitizer runs rely on, checked up front, and the check that the leak
# suppressions still match what they are meant to match.
#
# Why a symbolizer at all: LeakSanitizer matches a suppression such as
# `leak:OpenImageIO_v2_4::PNGInput::PngReadCallback` against function names,
# which it only knows through llvm-symbolizer (without one every frame reads
# `libOpenImageIO.so.2.4+0x50dabf` and the suppression silently matches
# nothing). Module-level entries (`leak:libOpenImageIO.so`) would not need it,
# but they would also hide a real leak of lenssim's own that passes through the
# library (an ImageInput never closed is allocated inside OpenImageIO too), so
# the function-level entries stay and the symbolizer is required.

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

# Runs COMMAND... (a sanitizer build reading a known-leaky input) with
# print_suppressions=1 and fails unless LeakSanitizer's "Suppressions used"
# table names every PATTERN with a count above zero, and no leak was reported.
# A lost symbolizer, a renamed function in a library update or a changed
# suppression file then fails here, at once, with the reason, instead of
# turning CI red at random (or hiding a leak).
#   lenssim_check_suppressions "pattern1|pattern2" expected_exit command...
lenssim_check_suppressions() {
  local patterns=$1 expected=$2
  shift 2
  local log rc
  log=$(mktemp)
  set +e
  LSAN_OPTIONS="${LSAN_OPTIONS:+$LSAN_OPTIONS:}print_suppressions=1" ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=1" "$@" >"$log" 2>&1
  rc=$?
  set -e
  local ok=1 p
  if grep -q "ERROR: LeakSanitizer" "$log"; then
    echo "suppression check: '$*' leaked past the suppressions:" >&2
    ok=0
  fi
  if [ "$rc" != "$expected" ]; then
    echo "suppression check: '$*' exited $rc, expected $expected:" >&2
    ok=0
  fi
  IFS='|' read -r -a plist <<<"$patterns"
  for p in "${plist[@]}"; do
    # A table row: "   <count>   <bytes> <pattern>".
    if ! sed -n '/Suppressions used:/,$p' "$log" | grep -q -E "^ *[1-9][0-9]* +[0-9]+ +$p\$"; then
      echo "suppression check: the suppression '$p' matched nothing on a known-leaky input ('$*')" >&2
      ok=0
    fi
  done
  if [ "$ok" = 0 ]; then
    tail -40 "$log" >&2
    rm -f "$log"
    return 1
  fi
  echo "suppression check: ${plist[*]} matched (symbolizer $ASAN_SYMBOLIZER_PATH)"
  rm -f "$log"
}
