#!/usr/bin/env bash
# Installs what is missing, builds spmode with its tests, and runs the whole suite (ctest driving doctest).
# Where the CPU has AVX-512 the SPM passes take their vectorised loops; the suite then runs
# a second time with SPMODE_PORTABLE_SIMD=1, so the portable loops that other CPUs run are
# tested too (its time: docs/performance.md, "Test suite").
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)"
if grep -qw avx512f /proc/cpuinfo 2>/dev/null; then
  echo "== the same suite on the portable (non-AVX-512) loops: SPMODE_PORTABLE_SIMD=1"
  SPMODE_PORTABLE_SIMD=1 ctest --test-dir build --output-on-failure -j"$(nproc)"
fi
