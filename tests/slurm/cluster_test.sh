#!/usr/bin/env bash
# Contract: a polytap sweep runs on a real Slurm: `polytap slurm --submit` submits a job array
# (here 4 tasks of the tiny preset, 150 particles each) and a dependent collect job; every
# task is forced through at least one segment boundary by a 1-second --max-wall, stops with
# a checkpoint, is resubmitted by the collect job and resumed; when all are done the collect
# job merges figures and summary — and the merged outputs (every run's taps.csv, levels.csv,
# checkpoint.bin, the figures' CSVs, summary.json) are byte-identical to the same sweep run
# locally with `polytap reproduce --jobs 2`. A refused submission is a clear error that loses
# nothing. The Slurm daemons are stopped at the end, also when the test fails.
#
# Needs root and apt-get (it installs Debian's slurm and munge packages). Elsewhere it says so
# in one line and is skipped; under CI=true it fails instead of skipping.
#
#   bash tests/slurm/cluster_test.sh [POLYTAP_BINARY]
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${1:-$ROOT/target/checked/polytap}
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    if [ "${CI:-}" = true ]; then echo "slurm cluster test: cannot run (needs root and apt-get), and CI requires it" >&2; exit 1; fi
    echo "slurm cluster test skipped: needs root and apt-get"; exit 0
fi
[ -x "$BIN" ] || { echo "slurm cluster test: no polytap binary at $BIN (build it first)" >&2; exit 1; }

WORK=$(mktemp -d /tmp/polytap-cluster-test.XXXXXX)
chmod 0755 "$WORK"   # munged needs o+x on every directory above its socket
export SLURM_BASE="$WORK/slurm-base"
# shellcheck source=/dev/null
. "$ROOT/tests/slurm/slurm-single-node.sh"
cleanup() { slurm_stop >/dev/null 2>&1 || true; rm -rf "$WORK"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; for f in "$WORK"/sweep/slurm/logs/*; do [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done; exit 1; }

slurm_install >/dev/null || fail "cannot install slurm"
slurm_start || fail "cannot start slurm"

SWEEP=(--preset tiny --shapes 3,4,5,disk --realizations 0 --particles 150)

# A refused submission: a partition that does not exist. Clear error, files kept, nothing run.
out=$("$BIN" slurm "${SWEEP[@]}" --time 00:05:00 --max-wall 1s --partition no-such-partition --out "$WORK/refused" --submit 2>&1)
rc=$?
[ $rc -ne 0 ] || fail "a refused submission exited 0"
echo "$out" | grep -q "sbatch refused the job" || fail "no clear error for a refused submission: $out"
[ -f "$WORK/refused/slurm/sweep.sbatch" ] || fail "the sweep files of a refused submission were lost"
echo "ok   refused submission: $(echo "$out" | tail -n 1 | cut -c1-120)"

"$BIN" slurm "${SWEEP[@]}" --time 00:05:00 --max-wall 1s --out "$WORK/sweep" --submit || fail "submission failed"
t0=$(date +%s)
while [ ! -f "$WORK/sweep/summary.json" ]; do
    [ $(( $(date +%s) - t0 )) -lt 600 ] || fail "the sweep did not finish within 600 s"
    if grep -qs '"status": "failed"' "$WORK"/sweep/runs/*/run.json; then fail "a run failed"; fi
    sleep 1
done
# Wait for the final collect job to exit before comparing.
for _ in $(seq 1 100); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.2; done
echo "ok   sweep finished in $(( $(date +%s) - t0 )) s"
segments=$(cat "$WORK"/sweep/slurm/logs/task_*.out 2>/dev/null | grep -c "stopped at the wall-time limit")
[ "$segments" -ge 1 ] || fail "no task went through a segment boundary"
echo "ok   $segments task segments ended at the wall-time limit and were resubmitted"
"$BIN" collect "$WORK/sweep" >/dev/null || fail "collect does not report the sweep as done"

"$BIN" reproduce "${SWEEP[@]}" --jobs 2 --quiet --out "$WORK/local" >/dev/null || fail "local reproduce failed"
n=0
for run in n03 n04 n05 disk; do
    for f in taps.csv levels.csv checkpoint.bin; do
        cmp -s "$WORK/sweep/runs/$run/$f" "$WORK/local/runs/$run/$f" || fail "runs/$run/$f differs from the local reproduce"
        n=$((n + 1))
    done
done
for f in fig1.csv fig2.csv fig3.csv fig4.csv fig5.csv fig6.csv; do
    cmp -s "$WORK/sweep/figures/$f" "$WORK/local/figures/$f" || fail "figures/$f differs from the local reproduce"
    n=$((n + 1))
done
cmp -s "$WORK/sweep/summary.json" "$WORK/local/summary.json" || fail "summary.json differs from the local reproduce"
echo "ok   $((n + 1)) merged files byte-identical to polytap reproduce --jobs 2"
echo "slurm cluster test: passed"
