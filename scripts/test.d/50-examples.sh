#!/usr/bin/env bash
# examples/: the Rust example for every strategy (exit 0: no approach below d_min), the C
# example against the static library, and the Python example against the installed package
# (scripts/test.d/40-python.sh installs it into .venv). The three run the same scene through
# three front ends, so their summary lines must be identical.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=build/examples
mkdir -p "$OUT"
# What scripts/test.sh's cargo test built (the example, and the static library in deps/): this
# command is a no-op after it, where any other cargo command (other packages, no
# dev-dependencies) would unify the dependencies' features differently and rebuild the core.
cargo test --release --quiet --workspace --exclude safehri-python --features safehri/test-hooks --no-run
for s in risk_neutral risk_seeking risk_averse; do
  echo "-- target/release/examples/crossing $s"
  target/release/examples/crossing "$s" > "$OUT/rust-$s.txt"
  tail -n 1 "$OUT/rust-$s.txt"
done
echo "-- examples/c/crossing.c"
cc -std=c99 -Wall -Wextra -pedantic -Werror -Iinclude examples/c/crossing.c \
  target/release/deps/libsafehri.a -lm -lpthread -ldl -o "$OUT/crossing-c"
"$OUT/crossing-c" > "$OUT/c.txt"
want=$(tail -n 1 "$OUT/rust-risk_neutral.txt")
got=$(tail -n 1 "$OUT/c.txt")
if [ "$got" != "$want" ]; then
  echo "C example: '$got', Rust example: '$want'" >&2
  exit 1
fi
echo "C example agrees with the Rust example: $got"
if [ -f examples/python/crossing.py ]; then
  echo "-- examples/python/crossing.py"
  .venv/bin/python examples/python/crossing.py > "$OUT/python.txt"
  got=$(tail -n 1 "$OUT/python.txt")
  if [ "$got" != "$want" ]; then
    echo "Python example: '$got', Rust example: '$want'" >&2
    exit 1
  fi
  echo "Python example agrees with the Rust example: $got"
fi
