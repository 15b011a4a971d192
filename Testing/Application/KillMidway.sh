#!/usr/bin/env bash
# An interrupted run leaves the old output or the new one, never half of one:
# kill `lenssim render` (SIGKILL, no chance to clean up) while it works, and
# the old output folder must be there, whole; then let a run finish and the
# new one must be there, whole.
set -euo pipefail
lenssim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
mkdir out
echo old > out/marker.txt
"$lenssim" render --scene builtin:cubes --lens builtin:paper --size 128x128 --frames 2000 --out out >/dev/null 2>&1 &
pid=$!
sleep 2
kill -9 "$pid" 2>/dev/null || { echo "the render finished before it could be killed; make it longer" >&2; exit 1; }
wait "$pid" 2>/dev/null || true
[ "$(cat out/marker.txt)" = old ] || { echo "the old output was damaged" >&2; exit 1; }
[ ! -e out/blurred.png ] || { echo "a half-written new output appeared" >&2; exit 1; }
"$lenssim" render --scene builtin:cubes --lens builtin:paper --size 64x64 --out out >/dev/null
for f in original.png blurred.png blurred.exr depth.exr depth-bands.png psf-slices.png summary.json; do
  [ -s "out/$f" ] || { echo "missing out/$f after a complete run" >&2; exit 1; }
done
[ ! -e out/marker.txt ] || { echo "the new output did not replace the old one whole" >&2; exit 1; }
echo "kill-midway: old output intact after SIGKILL, new output whole after a complete run"
