#!/usr/bin/env bash
# Reproduce every number of docs/BENCHMARKS.md (the targets and the scaling table):
#
#   bash benches/run_all.sh [--quick] [--no-callgrind] [--no-python]
#
# Needs the package installed in the current Python (`pip install -e . --no-deps
# --no-build-isolation`, after every Rust change), and takes the real data from
# $HIG_ENV_SHARED_DATA or ../shared/data (else every bench falls back to synthetic data and
# says so). Everything goes to target/bench-results/<date>/ and a summary to stdout.
# --quick shortens every criterion measurement (numbers get noisier); valgrind's callgrind
# (instruction counts, load-independent) runs unless --no-callgrind or valgrind is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
callgrind=1
python_benches=1
for a in "$@"; do
    case "$a" in
        --quick) quick=1 ;;
        --no-callgrind) callgrind=0 ;;
        --no-python) python_benches=0 ;;
        *) echo "unknown option $a" >&2; exit 2 ;;
    esac
done
if [ -z "${HIG_ENV_SHARED_DATA:-}" ] && [ -d ../shared/data ]; then
    export HIG_ENV_SHARED_DATA="$(cd ../shared/data && pwd)"
fi
out="target/bench-results/$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
py=${PYTHON:-python}

{
    echo "# machine"
    echo "date: $(date -Is)"
    echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //') x $(nproc)"
    echo "memory: $(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo)"
    echo "rustc: $(rustc --version)"
    echo "python: $($py --version 2>&1)"
    echo "data: ${HIG_ENV_SHARED_DATA:-synthetic}"
    echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
} | tee "$out/machine.txt"

crit_args=()
if [ "$quick" = 1 ]; then
    crit_args=(--warm-up-time 0.5 --measurement-time 1)
fi
echo "# criterion benches" | tee "$out/criterion.txt"
for b in belief gain atc planner experiment; do
    echo "## cargo bench --bench $b" | tee -a "$out/criterion.txt"
    cargo bench --bench "$b" -- --noplot "${crit_args[@]}" 2>&1 |
        grep -vE "^(Benchmarking|Found|  [0-9]+ \(|Warning|$)|outlier|mild|severe|change:|No change|Performance has|improved|regressed" |
        tee -a "$out/criterion.txt"
    echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/criterion.txt"
done

echo "# memory per env (core, ATC)" | tee "$out/memory.txt"
cargo build --release --example env_profile --example perf_ops --example perf_scaling 2>&1 | tail -1
for mode in single always; do
    ./target/release/examples/env_profile "$mode" 5000 2>&1 | tail -1 | tee -a "$out/memory.txt"
done
./target/release/examples/env_profile batch 20000 64 2>&1 | tail -1 | tee -a "$out/memory.txt"

if [ "$callgrind" = 1 ] && command -v valgrind >/dev/null; then
    echo "# instructions per operation (callgrind)" | tee "$out/callgrind.txt"
    bash benches/callgrind_ops.sh target 2>&1 | tee -a "$out/callgrind.txt"
    echo "# scaling (callgrind)" | tee "$out/scaling.txt"
    bash benches/scaling.sh target 2>&1 | tee -a "$out/scaling.txt"
fi

if [ "$python_benches" = 1 ]; then
    echo "# Python env throughput" | tee "$out/python.txt"
    data=()
    if [ -n "${HIG_ENV_SHARED_DATA:-}" ]; then
        data=(--data-dir "$HIG_ENV_SHARED_DATA")
    fi
    $py benches/env_steps.py --scene atc "${data[@]}" --seconds 2 --repeats 3 2>&1 | tee -a "$out/python.txt"
fi
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/machine.txt"
echo "results in $out"
