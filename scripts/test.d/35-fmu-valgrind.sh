#!/usr/bin/env bash
# The FMU's fmi2 glue under valgrind memcheck: the release shared library (target/release,
# as `cargo xtask fmu` packs it) driven by fmu/tests/c/valgrind_driver.c through a run of
# steps, state round trips, a corrupted state and refused calls; any memory error or leak
# fails. Installs valgrind if it is missing. About a minute.
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v valgrind > /dev/null || {
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y valgrind > /dev/null 2>&1 || { apt-get update > /dev/null && apt-get install -y valgrind > /dev/null; }
}
OUT=build/fmu-valgrind
mkdir -p "$OUT"
echo "-- cargo build --release -p safehri-fmu"
cargo build --release -p safehri-fmu --lib --bin safehri-fmu-md
guid=$(target/release/safehri-fmu-md guid)
# Value references from the generated (and test-checked) variable table of docs/fmu.md.
vr() { sed -n "s/^| \([0-9]*\) | \`$1\` |.*/\1/p" docs/fmu.md | head -1; }
# Loaded by path with dlopen, as an importer loads binaries/linux64/SafeHri.so.
cc -std=c99 -Wall -Wextra -Werror -o "$OUT/driver" fmu/tests/c/valgrind_driver.c -ldl
echo "-- valgrind $OUT/driver"
valgrind -q --error-exitcode=97 --leak-check=full \
  --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible \
  "$OUT/driver" "$PWD/target/release/libsafehri_fmu.so" "$guid" "$(vr robot.x)" "$(vr u.x)" "$(vr d_min)"
