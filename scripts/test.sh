#!/usr/bin/env bash
# The project's one test command: every test of every part, with all set-up done here so that
# it works on a fresh machine. Parts other than the Rust crate add a script to scripts/test.d/.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
echo "== cargo test (release: the 10^6-step soak and the safety sweep run in seconds)"
# test-hooks: the C ABI's forced-panic hook (tests/capi.rs); nothing installed has it.
cargo test --release --workspace --exclude safehri-python --features safehri/test-hooks
echo "== cargo doc (rustdoc warnings are errors: every link resolves)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --exclude safehri-python --quiet
echo "== cargo test and doc took ${SECONDS} s"
for part in scripts/test.d/*.sh; do
  [ -e "$part" ] || continue
  echo "== $part"
  start=$SECONDS
  bash "$part"
  echo "== $part took $((SECONDS - start)) s"
done
echo "== all tests passed in ${SECONDS} s"
