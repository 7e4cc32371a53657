#!/usr/bin/env bash
# slurm_sweep.sh - run a noisecontact sweep as a SLURM job array, one shard per task,
# then merge the shards in a dependent job.
#
# Two-line cluster usage (from the directory holding the config):
#
#   scripts/slurm_sweep.sh submit sweep.yaml runs/sweep 64        # 64 array tasks + merge job
#   noisecontact info runs/sweep/sweep.h5                        # once the merge job is done
#
# `submit` runs, in effect:
#
#   jid=$(sbatch --parsable --array=0-63 --output=runs/sweep/logs/shard_%a.log \
#               scripts/slurm_sweep.sh shard sweep.yaml runs/sweep)
#   sbatch --dependency=afterok:$jid --output=runs/sweep/logs/merge.log \
#          scripts/slurm_sweep.sh merge sweep.yaml runs/sweep 64
#
# Any extra arguments after NSHARDS go to both sbatch calls (e.g. --partition=short
# --time=02:00:00 --cpus-per-task=4 --account=...).  Each array task uses
# $SLURM_CPUS_PER_TASK worker processes (default 1).
#
# Layout of OUTDIR:
#   parts/part_<task>.h5            one finished shard per array task
#   parts/part_<task>.h5.partial.d  journal of a shard that is still running or was stopped
#   logs/shard_<task>.log           per-task log (appended across requeues)
#   logs/merge.log                  the merge job's log
#   <config name>.h5                the merged result (bit-identical to an unsharded run)
#
# Preemption, time limits, node failures:
#   * Every finished work unit is committed durably (crash-safe journal), so nothing
#     finished is lost, whatever kills the task.
#   * `--signal=B:TERM@120` asks SLURM to send SIGTERM to this script 120 s before the
#     time limit; the script forwards it to noisecontact, which stops starting work,
#     commits what is finished and exits 75 (EXIT_INTERRUPTED).  On 75 (or 143: killed
#     by SIGTERM before it could install its handler) the task requeues itself with
#     `scontrol requeue`, and the rerun continues with `--resume`.  (Preempted jobs with
#     PreemptMode=REQUEUE are requeued by SLURM itself; `--requeue` allows that, and
#     node failures are requeued by SLURM too.)
#   * A requeued task whose shard is already complete exits 0 at once (`--resume` on
#     a finished file), so requeues are idempotent.
#   * The merge job (afterok) starts only when every array task has succeeded; it
#     refuses mismatched, duplicate or missing parts with a clear message (exit 2).
#
# Environment:
#   NOISECONTACT   command to run (default: noisecontact; e.g. "python -m noisecontact.cli")
#   NC_MAX_BATCH   optional --max-batch for the shards (commit granularity)
#
#SBATCH --job-name=noisecontact
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:TERM@120
#SBATCH --ntasks=1
set -uo pipefail

EXIT_INTERRUPTED=75
read -r -a NC <<< "${NOISECONTACT:-noisecontact}"

usage() {
  sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
log() { echo "[slurm_sweep $(date -u +%H:%M:%S)] $*" >&2; }

mode=${1:-}
[ -n "$mode" ] || usage
shift

case "$mode" in
submit)
  [ $# -ge 3 ] || usage
  config=$1 outdir=$2 nshards=$3
  shift 3
  [ -f "$config" ] || { echo "slurm_sweep: config $config not found" >&2; exit 2; }
  [[ "$nshards" =~ ^[1-9][0-9]*$ ]] || { echo "slurm_sweep: NSHARDS must be a positive integer, got $nshards" >&2; exit 2; }
  # validate the config before queueing anything (exit 2 with one line on bad input)
  "${NC[@]}" sweep "$config" --shard "0/$nshards" --dry-run > /dev/null || exit $?
  mkdir -p "$outdir/logs" "$outdir/parts"
  script=$(readlink -f "$0")
  jid=$(sbatch --parsable --array="0-$((nshards - 1))" --output="$outdir/logs/shard_%a.log" \
        --job-name="nc-$(basename "$config" .yaml)" "$@" "$script" shard "$config" "$outdir") || exit 1
  jid=${jid%%;*}
  mid=$(sbatch --parsable --dependency="afterok:$jid" --kill-on-invalid-dep=yes \
        --output="$outdir/logs/merge.log" --job-name="nc-merge-$(basename "$config" .yaml)" \
        "$@" "$script" merge "$config" "$outdir" "$nshards") || exit 1
  mid=${mid%%;*}
  echo "array job $jid ($nshards shards), merge job $mid -> $outdir/$(basename "$config" .yaml).h5"
  echo "$jid $mid" > "$outdir/jobs"
  ;;

shard)
  [ $# -ge 2 ] || usage
  config=$1 outdir=$2
  : "${SLURM_ARRAY_TASK_ID:?shard mode runs inside a SLURM array task (use: submit)}"
  mkdir -p "$outdir/parts"
  out="$outdir/parts/part_${SLURM_ARRAY_TASK_ID}.h5"
  extra=()
  [ -n "${NC_MAX_BATCH:-}" ] && extra+=(--max-batch "$NC_MAX_BATCH")
  log "task ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname -s): $out"
  "${NC[@]}" sweep "$config" --shard slurm -o "$out" --resume \
      --workers "${SLURM_CPUS_PER_TASK:-1}" "${extra[@]}" &
  child=$!
  forward() { log "got SIG$1: asking noisecontact to commit and stop"; kill -"$1" "$child" 2>/dev/null; }
  trap 'forward TERM' TERM
  trap 'forward INT' INT
  trap 'forward USR1' USR1
  # `wait` returns early when a trapped signal arrives: keep waiting for the child
  while :; do
    wait "$child"; rc=$?
    kill -0 "$child" 2>/dev/null || break
  done
  trap - TERM INT USR1
  if [ "$rc" -eq "$EXIT_INTERRUPTED" ] || [ "$rc" -eq 143 ]; then
    job="${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
    log "stopped with exit $rc; work so far is committed; requeueing $job"
    if scontrol requeue "$job"; then
      exit 0
    fi
    log "scontrol requeue $job failed; resubmit this task by hand, it will resume"
    exit "$rc"
  fi
  log "noisecontact exited $rc"
  exit "$rc"
  ;;

merge)
  [ $# -ge 3 ] || usage
  config=$1 outdir=$2 nshards=$3
  name=$(basename "$config" .yaml)
  parts=()
  for ((i = 0; i < nshards; i++)); do parts+=("$outdir/parts/part_$i.h5"); done
  log "merging $nshards parts into $outdir/$name.h5"
  "${NC[@]}" merge "${parts[@]}" -o "$outdir/$name.h5" --overwrite ${NC_MERGE_FLAGS:-}
  rc=$?
  log "merge exited $rc"
  exit "$rc"
  ;;

*)
  usage
  ;;
esac
