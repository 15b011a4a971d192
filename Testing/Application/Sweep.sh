#!/usr/bin/env bash
# `lenssim sweep` as a user runs it (Documentation/Studies.md):
#  1. a small study (two lenses x two scenes x two views, one scene a broken
#     model file, one view a head turn with its video) gives the same
#     results.csv and job folders, byte for byte, run
#     serially, with --jobs 2 and under mpirun -n 3 --oversubscribe; the
#     failing jobs are recorded (results.csv, failures.json) and the rest
#     complete (exit 4: finished, with failures);
#  2. --dry-run lists the tasks and writes nothing;
#  3. a sweep killed midway (SIGKILL to it and its tasks) and rerun with the
#     same arguments redoes only the unfinished jobs and ends with the
#     outputs of an uninterrupted run.
set -euo pipefail
lenssim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
# Open MPI refuses root unless told (CI runs as root); no single-copy
# mechanism: containers often forbid the ptrace it needs.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
fail() { echo "sweep test: $*" >&2; exit 1; }

printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n' > broken.obj
printf '# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg,eye_x_m,eye_y_m,eye_z_m\n0,0,0,0,0,0,0\n0.3,8,0,0,0,0,0\n' > turn.csv
cat > study.json <<'EOF'
{
  "format": "lenssim-study",
  "version": 1,
  "name": "tiny",
  "lenses": [
    { "name": "prog", "preset": "progressive", "add_D": [1, 2.5],
      "h_angles_deg": "-20,20", "v_angles_deg": "-20,20", "depths": "0.4,2" }
  ],
  "scenes": ["builtin:cubes", "broken.obj"],
  "views": [ { "name": "ahead" }, { "name": "turn", "path": "turn.csv", "fps": 10 } ],
  "sizes": ["64x48"],
  "outputs": ["blurred.png", "summary.json", "video.mp4"]
}
EOF

# 1. Serially, with two workers, under MPI.
set +e
"$lenssim" sweep study.json --out serial > serial.log 2>&1; rc_serial=$?
"$lenssim" sweep study.json --out two --jobs 2 > two.log 2>&1; rc_two=$?
mpirun -n 3 --oversubscribe "$lenssim" sweep study.json --out mpi > mpi.log 2>&1; rc_mpi=$?
set -e
for r in serial two mpi; do
  rc_var=rc_$r
  [ "${!rc_var}" -eq 4 ] || { cat $r.log; fail "$r: exit ${!rc_var}, expected 4 (finished, two jobs failed)"; }
done
grep -q "sweep: wrote serial/ .*4 of 8 jobs finished, 4 failed" serial.log || { cat serial.log; fail "serial: unexpected summary"; }
grep -q "3 MPI ranks" mpi.log || { cat mpi.log; fail "mpi: the sweep did not run on 3 ranks"; }
grep -q "on rank [12]" mpi.log || { cat mpi.log; fail "mpi: no task ran on ranks 1 or 2"; }
[ "$(wc -l < serial/results.csv)" -eq 9 ] || fail "results.csv: expected a header and 8 rows"
[ "$(grep -c ',ok,' serial/results.csv)" -eq 4 ] || fail "results.csv: expected 4 finished jobs"
grep ',failed,' serial/results.csv | grep -q "broken.obj" || fail "results.csv: the failed rows do not name the broken model"
grep -q '"message": ".*broken.obj' serial/failures.json || fail "failures.json does not name the broken model"
ls serial/jobs | grep -q '^prog_add_D-2.5__cubes__ahead-' || fail "no job folder for add 2.5 on cubes"
for f in blurred.png summary.json result.json; do
  ls serial/jobs/prog_add_D-1__cubes__ahead-*/$f >/dev/null || fail "job folder without $f"
done
[ -s serial/jobs/prog_add_D-1__cubes__turn-*/video.mp4 ] || fail "the head turn's job has no video"
[ ! -e serial/jobs/prog_add_D-1__cubes__ahead-*/video.mp4 ] || fail "a view without a path has a video"
for f in contact-sheet.png timings.csv plots/ssim-vs-add_D.png study.json; do
  [ -s "serial/$f" ] || fail "missing serial/$f"
done
# ssim is a number between 0 and 1 in the finished rows.
awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "ssim") c = i }
         $0 ~ /,ok,/ { if (!($c > 0 && $c <= 1)) bad = 1 } END { exit bad || !c }' serial/results.csv ||
  fail "results.csv: ssim missing or out of range"
for r in two mpi; do
  diff -r -x timings.csv -x .sweep serial "$r" > /dev/null || { diff -r -x timings.csv -x .sweep serial "$r" | head; fail "$r differs from the serial run"; }
done

# 2. A dry run writes nothing and knows what is finished.
before=$(find serial | sort | md5sum)
"$lenssim" sweep study.json --out serial --dry-run > dry.log
[ "$(find serial | sort | md5sum)" = "$before" ] || fail "--dry-run changed the sweep's folder"
grep -q "finished job .*prog_add_D-1__cubes__turn" dry.log || { cat dry.log; fail "--dry-run does not list the finished job"; }
grep -q "to do .*job .*broken" dry.log || { cat dry.log; fail "--dry-run does not list the failed job as to do"; }
"$lenssim" sweep study.json --out fresh --dry-run > /dev/null
[ ! -e fresh ] || fail "--dry-run created the output folder"

# 3. Killed midway, then resumed.
sed -e 's/"add_D": \[1, 2.5\]/"add_D": [1, 1.5, 2, 2.5]/' -e 's/"broken.obj"/"builtin:grid"/' -e '/"views"/d' -e 's/, "video.mp4"//' study.json > long.json
"$lenssim" sweep long.json --out whole > whole.log 2>&1 || { cat whole.log; fail "the uninterrupted run failed"; }
setsid "$lenssim" sweep long.json --out killed > killed.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  [ "$(ls killed/jobs 2>/dev/null | grep -vc '^\.' || true)" -ge 3 ] && break
  sleep 0.1
done
kill -9 -- "-$pid" 2>/dev/null || fail "the sweep finished before it could be killed; make the study longer"
wait "$pid" 2>/dev/null || true
done_before=$(ls killed/jobs | grep -v '^\.' | sort)
n_before=$(echo "$done_before" | wc -l)
[ "$n_before" -ge 3 ] && [ "$n_before" -lt 8 ] || fail "expected some but not all jobs finished at the kill, got $n_before"
stamp() { for d in $done_before; do stat -c '%i %Y' "killed/jobs/$d/result.json"; done; }
stamps=$(stamp)
"$lenssim" sweep long.json --out killed > resumed.log 2>&1 || { cat resumed.log; fail "the resumed run failed"; }
grep -q "$n_before jobs already finished, $((8 - n_before)) to do" resumed.log || { cat resumed.log; fail "the resumed run did not skip the finished jobs"; }
[ "$(stamp)" = "$stamps" ] || fail "the resumed run redid finished jobs"
ls -a killed/jobs killed/lenses killed/references | grep -q '\.tmp-' && fail "staging folders left behind"
diff -r -x timings.csv -x .sweep whole killed > /dev/null || { diff -r -x timings.csv -x .sweep whole killed | head; fail "the resumed run differs from an uninterrupted one"; }
echo "sweep: serial, --jobs 2 and mpirun -n 3 identical; failures recorded; dry run writes nothing; killed after $n_before of 8 jobs, resumed the rest, same outputs"
