#!/usr/bin/env bash
# Mutation testing of the math with cargo-mutants: every mutant of src/safety/, src/estimate/
# and src/explore.rs is built in a copy of the tree and the library's unit tests run against
# it. A mutant the tests do not catch is either killed by a new test or listed, with the
# reason it is equivalent, in docs/testing.md ("Mutation testing").
#
# Not part of every CI run: a few hundred mutants, tens of minutes to hours on two cores.
# Usage: scripts/mutants.sh [extra cargo-mutants options, e.g. --file src/safety/index.rs]
#   JOBS=2 scripts/mutants.sh            # parallel builds (default 1)
#   OUT=build/mutants/estimate TESTS="estimate:: explore::" scripts/mutants.sh --file 'src/estimate/**'
#                                        # one module, with the unit tests that exercise it
#   TARGETS=--test=qp_active_set TESTS= scripts/mutants.sh --file src/safety/active_set.rs
#                                        # an integration test instead of the unit tests
# Results: $OUT (default build/mutants)/mutants.out/{caught,missed,timeout,unviable}.txt and outcomes.json.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo-mutants > /dev/null || cargo install cargo-mutants --locked
files=(--file 'src/safety/**' --file 'src/estimate/**' --file src/explore.rs)
for a in "$@"; do
  # Explicit --file options replace the default set.
  if [ "$a" = "--file" ] || [ "$a" = "-f" ]; then files=(); fi
done
out=${OUT:-build/mutants}
# The unit tests each mutant must fail (libtest name filters).
read -r -a tests <<< "${TESTS-safety:: estimate:: explore:: dynamics::}"
# The test targets built for each mutant (cargo test options), by default the library's.
read -r -a targets <<< "${TARGETS:---lib}"
target_args=()
for t in "${targets[@]}"; do target_args+=("--cargo-arg=$t"); done
mkdir -p "$out"
# Build and run the library's unit tests only (--cargo-arg reaches both the build and the test
# phase), in the dev profile without debug info; with one job the mutants share one target
# directory, so the dependencies are built once across runs.
export CARGO_PROFILE_DEV_DEBUG=${CARGO_PROFILE_DEV_DEBUG:-0}
if [ "${JOBS:-1}" = 1 ]; then
  export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target/mutants}
fi
# The math's unit tests only: the lab's (training, long runs) take minutes each in the dev
# profile and do not test these modules.
cargo mutants --package safehri "${files[@]}" "${target_args[@]}" \
  --timeout "${TIMEOUT:-120}" --jobs "${JOBS:-1}" --output "$out" "$@" \
  -- -- "${tests[@]}"
