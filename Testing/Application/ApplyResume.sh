#!/usr/bin/env bash
# A sequence blurred in one process, killed midway (SIGKILL: no chance to
# clean up), then rerun with --skip-existing: only whole frames are left at
# the kill, the rerun blurs only the missing ones, and the outputs are those
# of an uninterrupted run, byte for byte.
set -euo pipefail
lenssim=$1
data=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
fail() { echo "apply-resume: $*" >&2; exit 1; }
mkdir frames
for i in $(seq -f '%04g' 1 24); do
  cp "$data/Images/testcard.png" "frames/color_$i.png"
  cp "$data/Images/testcard-depth.exr" "frames/depth_$i.exr"
done
# The same command line in two folders (outputs carry it in their metadata).
args=(apply --lens builtin:paper --fov-h 20 --method direct --skip-existing
  --color '../frames/color_%04d.png' --depth '../frames/depth_%04d.exr' --out 'out/blurred_%04d.png')
mkdir whole killed
(cd whole && "$lenssim" "${args[@]}") > whole.log || { cat whole.log; fail "the uninterrupted run failed"; }
grep -q "apply: 24 frames (24 blurred, 0 already there" whole.log || { cat whole.log; fail "unexpected summary"; }
(cd killed && exec "$lenssim" "${args[@]}") > killed.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  [ "$(ls killed/out 2>/dev/null | grep -c '^blurred_')" -ge 3 ] && break
  sleep 0.05
done
kill -9 "$pid" 2>/dev/null || fail "the run finished before it could be killed"
wait "$pid" 2>/dev/null || true
n=$(ls killed/out | grep -c '^blurred_')
[ "$n" -ge 3 ] && [ "$n" -lt 24 ] || fail "expected some but not all frames at the kill, got $n"
first=$(stat -c '%i %Y' killed/out/blurred_0001.png)
# Half-written frames stay under their temporary names, never as outputs.
(cd killed && "$lenssim" "${args[@]}") > resumed.log || { cat resumed.log; fail "the resumed run failed"; }
grep -q "apply: 24 frames ($((24 - n)) blurred, $n already there" resumed.log || { cat resumed.log; fail "the resumed run did not skip the finished frames"; }
[ "$(stat -c '%i %Y' killed/out/blurred_0001.png)" = "$first" ] || fail "the resumed run rewrote a finished frame"
[ "$(ls whole/out | grep -c '^blurred_')" -eq 24 ] && [ "$(ls -A killed/out | wc -l)" -eq 24 ] || fail "expected exactly the 24 frames in each output folder"
for f in whole/out/blurred_*.png; do
  cmp -s "$f" "killed/out/$(basename "$f")" || fail "$(basename "$f") differs from the uninterrupted run"
done
# One frame, not a sequence: a second run with --skip-existing leaves the
# output alone and says so (it used to crash reporting on the frame it had
# not blurred).
one=(apply --lens builtin:paper --fov-h 20 --method direct --skip-existing
  --color frames/color_0001.png --depth frames/depth_0001.exr --out one.png)
"$lenssim" "${one[@]}" > one.log || { cat one.log; fail "the single frame failed"; }
before=$(stat -c '%i %Y' one.png)
"$lenssim" "${one[@]}" > again.log 2>&1 || { cat again.log; fail "the single frame's rerun with --skip-existing failed"; }
grep -q "apply: one.png is already there, left alone (--skip-existing)" again.log || { cat again.log; fail "the rerun did not say it left the frame alone"; }
[ "$(stat -c '%i %Y' one.png)" = "$before" ] || fail "the rerun rewrote the single frame"
echo "apply-resume: killed after $n of 24 frames; the rerun blurred the other $((24 - n)); outputs identical to an uninterrupted run; a single frame's rerun left it alone"
