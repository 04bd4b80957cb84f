#!/usr/bin/env bash
# Side-by-side training throughput: pdma's trainer (bench_trainer) then PyTorch (torch_train.py), 1 and 2 threads.
# Usage: bench/trainer/compare_torch.sh BUILD_DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
"$build/bench/trainer/bench_trainer" --benchmark_counters_tabular=true
for t in 1 2; do /usr/bin/python3 "$here/torch_train.py" --threads "$t"; done
