#!/usr/bin/env bash
# Instructions per operation of the operations of the docs/BENCHMARKS.md targets (examples/perf_ops.rs), counted
# by valgrind's callgrind: deterministic, so before/after comparisons do not depend on the
# load of a shared machine.
#
#   bash benches/callgrind_ops.sh [TARGET_DIR] [OP ...]
#
# TARGET_DIR defaults to ./target (build first: cargo build --release --example perf_ops).
set -euo pipefail
dir=${1:-target}
shift || true
ops=("$@")
if [ ${#ops[@]} -eq 0 ]; then
    ops=(env_single env_batch64 update_detection update_miss update_miss_seq all_marginals heatcube_hig heatcube_mig replan episode)
fi
bin="$dir/release/examples/perf_ops"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
count() {
    case "$1" in
        env_single) echo 3000 ;;
        env_batch64) echo 40 ;;
        episode) echo 10 ;;
        replan | heatcube_hig | heatcube_mig | all_marginals) echo 5 ;;
        update_miss_seq) echo 5 ;;
        ground_truth | ground_truth_marginals | calibration) echo 8 ;;
        *) echo 50 ;;
    esac
}
printf "%-18s %8s %16s %16s\n" op n instructions per_op
for op in "${ops[@]}"; do
    n=$(count "$op")
    if [ "$op" = env_batch64 ]; then
        # rayon runs the envs on its worker threads, outside `measured`: count the whole
        # program for N and for 0 batched steps and take the difference.
        for k in "$n" 0; do
            RAYON_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.$op.$k" \
                "$bin" "$op" "$k" >/dev/null 2>"$tmp/log.$op.$k"
        done
        a=$(grep -E "Collected :" "$tmp/log.$op.$n" | awk '{print $NF}')
        b=$(grep -E "Collected :" "$tmp/log.$op.0" | awk '{print $NF}')
        ir=$((a - b))
    else
        RAYON_NUM_THREADS=1 valgrind --tool=callgrind --toggle-collect='*measured*' \
            --callgrind-out-file="$tmp/cg.$op" "$bin" "$op" "$n" >/dev/null 2>"$tmp/log.$op"
        ir=$(grep -E "Collected :" "$tmp/log.$op" | awk '{print $NF}')
    fi
    printf "%-18s %8d %16d %16d\n" "$op" "$n" "$ir" $((ir / n))
done
