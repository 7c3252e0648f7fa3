#!/usr/bin/env bash
# Builds spmode and its tests with AddressSanitizer and UndefinedBehaviorSanitizer (in
# build-sanitize, -O1 -g, benchmarks off) and runs ctest rooms under them; any sanitizer
# report fails the script. A report ends the process that finds it (halt_on_error,
# -fno-sanitize-recover=all), which fails its room; ASan also writes its reports to files
# in build-sanitize/sanitizer-reports, which must stay empty, so that one from a child
# process (the run room's spmode commands) fails the script even where the test expected
# the child to fail. (GCC 12's UBSan, linked with ASan, ignores log_path and reports only
# on stderr: tests/shell_command.hpp fails a test whose child's output holds one.)
#
#   tools/sanitize.sh            every room but test_memory_estimate (below)
#   tools/sanitize.sh case run   the rooms named (test_ prefix optional; `mpi`: the MPI rooms)
#
# Its build and run times are in docs/reliability.md.
set -euo pipefail
cd "$(dirname "$0")/.."

# No argument: every room but one (below); else the rooms named.
rooms=()
for r in "$@"; do rooms+=("${r#test_}"); done

# float-cast-overflow: GCC's -fsanitize=undefined leaves out conversions of NaN or
# out-of-range doubles to integers, which are undefined too (scene counts, indices).
flags="-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer"
build=build-sanitize
reports="$PWD/$build/sanitizer-reports"

start=$SECONDS
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="$flags" -DCMAKE_SHARED_LINKER_FLAGS="$flags" \
  -DSPMODE_BUILD_BENCH=OFF -DSPMODE_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target spmode spmode_tests
echo "== sanitize: build took $((SECONDS - start)) s"

rm -rf "$reports"
mkdir -p "$reports"
# halt_on_error / -fno-sanitize-recover: the first report ends the process; log_path: one
# file per process that ASan reports in (asan.<pid>), checked below.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_init_order=1:check_initialization_order=1:detect_stack_use_after_return=0:log_path=$reports/asan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Leaks inside HDF5 itself on damaged files are not ours to free (tools/lsan.supp).
export LSAN_OPTIONS="suppressions=$PWD/tools/lsan.supp:print_suppressions=0"

# Every room but test_memory_estimate, which measures the release program's peak RSS:
# ASan's shadow memory and quarantine multiply it, so its bounds do not apply here (the
# Release suite runs it).
# The MPI rooms (mpi_same_answers, mpi_repartition; room name `mpi`) run after the others,
# without LeakSanitizer: Open MPI leaves its own allocations at MPI_Finalize and unloads the
# components that made them, so their stacks cannot be told from spmode's (no
# suppression by library can match them); ASan's memory errors and UBSan stay on.
filter=(-E '^(test_memory_estimate|mpi_same_answers|mpi_repartition)$')
mpi_rooms=1
if [[ ${#rooms[@]} -gt 0 ]]; then
  mpi_rooms=0
  named=()
  for r in "${rooms[@]}"; do
    if [[ $r == mpi ]]; then mpi_rooms=1; else named+=("$r"); fi
  done
  pattern=$(printf 'test_%s|' "${named[@]}")
  filter=(-R "^(${pattern%|})\$")
  [[ ${#named[@]} -gt 0 ]] || filter=(-R '^$')
fi
start=$SECONDS
status=0
ctest --test-dir "$build" --output-on-failure --timeout 1200 -j"$(nproc)" "${filter[@]}" || status=$?
if [[ $mpi_rooms == 1 ]]; then
  ASAN_OPTIONS=${ASAN_OPTIONS/detect_leaks=1/detect_leaks=0} \
    ctest --test-dir "$build" --output-on-failure --timeout 1200 -R '^(mpi_same_answers|mpi_repartition)$' ||
    status=$?
fi
echo "== sanitize: rooms took $((SECONDS - start)) s"

# A process forked from a threaded one (the full-disk tests' children) inherits the
# parent's thread list; LeakSanitizer, at the child's exit, then writes this one warning
# line about threads that no longer exist. A file holding nothing else is no report.
benign='Running thread [0-9]* was not suspended. False leaks are possible.'
for f in "$reports"/*; do
  [[ -e "$f" ]] || continue
  if ! grep -qv -e "$benign" -e '^$' "$f"; then rm -f "$f"; fi
done
if compgen -G "$reports/*" >/dev/null; then
  echo "== sanitize: sanitizer reports:"
  for f in "$reports"/*; do
    echo "---- $f"
    cat "$f"
  done
  exit 1
fi
exit "$status"
