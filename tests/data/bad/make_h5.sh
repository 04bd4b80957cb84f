#!/usr/bin/env bash
# Regenerates the HDF5 part of the malformed-input corpus (dataset-h5/, run-h5/, good/*.h5) with the C++ helper
# tests/reliability/make_bad_h5.cpp:  bash tests/data/bad/make_h5.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/../../.."
BUILD=${1:-build}
cmake --build "$BUILD" --target pdma_make_bad_h5 -j 2
"$BUILD/tests/reliability/pdma_make_bad_h5" "$PWD" "$PWD/tests/data/bad"
