#!/usr/bin/env bash
# Data-parallel throughput on this machine: 1 rank vs 2 ranks, each rank with one PoCL thread
# (POCL_MAX_PTHREAD_COUNT=1), the tiny configuration, 1 pair per rank. Prints the iterations per
# second, the allreduce share of the step and the bytes reduced per iteration.
#   bench/bench_mpi.sh [path/to/semm] [iterations]
set -euo pipefail
semm=${1:-build/examples/semm}
iters=${2:-6}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 SEMM_QUIET=1
"$semm" make-synthetic "$work/data" --ids 4 --seed 1 >/dev/null
common="train --data $work/data --config tiny --iters $iters --seed 1 --no-progress --checkpoint-every 1000"
POCL_MAX_PTHREAD_COUNT=1 "$semm" $common --batch 1 --out "$work/r1" 2>"$work/r1.log"
one=$(grep -o '([0-9.]* s per iteration)' "$work/r1.log" | tr -d '(' | awk '{print $1}')
mpirun --oversubscribe -np 2 -x POCL_MAX_PTHREAD_COUNT=1 -x SEMM_QUIET "$semm" $common --batch 1 --out "$work/r2" 2>"$work/r2.log"
line=$(grep 'ranks,' "$work/r2.log")
two_its=$(echo "$line" | sed -E 's/.* ([0-9.]+) it\/s.*/\1/')
share=$(echo "$line" | sed -E 's/.*allreduce ([0-9.]+) %.*/\1/')
mb=$(echo "$line" | sed -E 's/.*, ([0-9.]+) MB reduced.*/\1/')
one_its=$(awk -v s="$one" 'BEGIN{printf "%.4f", 1/s}')
echo "ranks  it/s    pairs/s  allreduce share  MB reduced per iteration"
echo "1      $one_its  $one_its   -                -"
echo "2      $two_its  $(awk -v x="$two_its" 'BEGIN{printf "%.4f", 2*x}')   ${share} %           ${mb}"
echo "BENCH case=mpi_tiny_1rank unit=it/s ours=$one_its ref=none speedup=none"
echo "BENCH case=mpi_tiny_2ranks unit=it/s ours=$two_its ref=$one_its speedup=$(awk -v a="$two_its" -v b="$one_its" 'BEGIN{printf "%.3f", a/b}')"
echo "BENCH case=mpi_tiny_2ranks_allreduce_share unit=percent ours=$share ref=none speedup=none"
echo "BENCH case=mpi_tiny_2ranks_bytes_per_iteration unit=MB ours=$mb ref=none speedup=none"
