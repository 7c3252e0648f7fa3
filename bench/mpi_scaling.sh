#!/usr/bin/env bash
# Strong and weak scaling of the MPI decomposition (docs/parallel.md, "Scaling"): a case
# (default the Orszag-Tang vortex, cases/orszag_tang.toml: variable h, SPM) with the
# leapfrog on ranks x threads = 1x1, 1x2, 2x1 at scene.n = n (strong), and 1x1 at N/2
# against 2x1 at N (weak: n / 2^(1/dim) on one rank), oversubscription allowed. Prints per run: ranks, threads, particles, steps, the wall
# time of the run, particle-RHS evaluations per second, the CPU seconds of all its
# processes (mpirun's included: the work done, whatever else loads the cores), and the
# halo line. The ranks yield their core while they wait in MPI (mpi_yield_when_idle):
# Open MPI's default busy polling took a third of each rank's CPU time here, from the rank
# it waits for when the cores are shared. SPIN=1 keeps the polling; SPIN=both adds a 2x1
# run with it after the yielding one. WEAK=0 leaves the weak rows out. STRONG="1x1 2x1"
# picks the strong rows (default "1x1 1x2 2x1"); SET="key=value ..." adds --set options
# to every run (e.g. SET=parallel.overlap=true).
#
#   bench/mpi_scaling.sh [BUILD_DIR] [n] [t_end] [CASE]   defaults: build 128 0.02 cases/orszag_tang.toml
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
n=${2:-128}
t_end=${3:-0.02}
case_file=${4:-cases/orszag_tang.toml}
dim=$(grep -m1 -o '^dim *= *[123]' "$case_file" | grep -o '[123]$' || echo 2)
half=$(/usr/bin/python3 -c "print(round($n / 2 ** (1 / $dim)))")
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMP_WAIT_POLICY=passive
spin=${SPIN:-0}
runs=0
extra=()
for kv in ${SET:-}; do extra+=(--set "$kv"); done
run() {  # ranks threads n [yield]
  runs=$((runs + 1))
  local dir="$out/run$runs"
  local text cpu yield=${4:-$([[ "$spin" == 1 ]] && echo 0 || echo 1)}
  # The subshell's cutime + cstime (/proc/PID/stat fields 16, 17, in clock ticks): the CPU
  # time of mpirun and of the ranks it waited for.
  text=$(mpirun --allow-run-as-root --oversubscribe --bind-to none --mca mpi_yield_when_idle "$yield" \
    -np "$1" -x OMP_NUM_THREADS="$2" -x OMP_WAIT_POLICY "$build/spmode" run "$case_file" \
    --set scene.n="$3" --set scene.t_end="$t_end" --set output.count=1 --set integrator.method=leapfrog \
    --set output.snapshots=false "${extra[@]}" --out "$dir" --no-progress --quiet
    awk -v tck="$(getconf CLK_TCK)" '{printf "cpu_s=%.2f\n", ($16 + $17) / tck}' "/proc/$BASHPID/stat")
  cpu=$(grep -o '^cpu_s=[0-9.]*' <<<"$text")
  local stats halo
  stats=$(grep '^stats:' <<<"$text")
  halo=$(grep '^halo:' <<<"$text" || echo "halo: (serial)")
  printf 'ranks=%s threads=%s yield=%s %s%s | %s\n' "$1" "$2" "$yield" \
    "$(grep -o 'particles=[0-9]* steps=[0-9]* rhs_evals=[0-9]* wall_s=[0-9.]*\|particle_rhs_per_s=[0-9.e+]*' <<<"$stats" | tr '\n' ' ')" \
    "$cpu" "${halo#halo: }"
}
echo "== strong scaling: $case_file, scene.n = $n"
for row in ${STRONG:-1x1 1x2 2x1}; do run "${row%x*}" "${row#*x}" "$n"; done
[[ "$spin" == both ]] && run 2 1 "$n" 0
[[ "${WEAK:-1}" == 0 ]] && exit 0
echo "== weak scaling: scene.n = $half on one rank, $n on two"
run 1 1 "$half"
run 2 1 "$n"
