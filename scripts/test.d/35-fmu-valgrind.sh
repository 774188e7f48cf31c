#!/usr/bin/env bash
# The FMU glues under valgrind memcheck: the shared libraries target/fmu/SafeHri.fmu (fmi2) and
# SafeHri3.fmu (fmi3) ship, driven by fmu/tests/c/valgrind_driver.c and valgrind_driver3.c
# through a run of steps, state round trips, a corrupted state and refused calls; any memory
# error or leak fails. Installs valgrind if it is missing. A few seconds.
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v valgrind > /dev/null || {
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y valgrind > /dev/null 2>&1 || { apt-get update > /dev/null && apt-get install -y valgrind > /dev/null; }
}
OUT=build/fmu-valgrind
mkdir -p "$OUT"
# The binary the FMU ships (30-fmu.sh packed it; packed here if it did not run), not a build of
# its own: another build of the core in target/release would overwrite the library files every
# other part links (the core is a cdylib: no hash in their names) and make them all rebuild.
if [ ! -f target/fmu/SafeHri.fmu ]; then
  echo "-- cargo xtask fmu (30-fmu.sh did not run)"
  cargo xtask fmu
fi
rm -rf "$OUT/fmu"
mkdir -p "$OUT/fmu"
python3 -m zipfile -e target/fmu/SafeHri.fmu "$OUT/fmu"
guid=$(sed -n 's/.*guid="\([^"]*\)".*/\1/p' "$OUT/fmu/modelDescription.xml" | head -1)
test -n "$guid"
# Value references from the generated (and test-checked) variable table of docs/fmu.md.
vr() { sed -n "s/^| \([0-9]*\) | \`$1\` |.*/\1/p" docs/fmu.md | head -1; }
# Loaded by path with dlopen, as an importer loads binaries/linux64/SafeHri.so.
cc -std=c99 -Wall -Wextra -Werror -o "$OUT/driver" fmu/tests/c/valgrind_driver.c -ldl
echo "-- valgrind $OUT/driver"
valgrind -q --error-exitcode=97 --leak-check=full \
  --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible \
  "$OUT/driver" "$PWD/$OUT/fmu/binaries/linux64/SafeHri.so" "$guid" "$(vr robot.x)" "$(vr u.x)" "$(vr d_min)"

# The fmi3 glue: SafeHri3.fmu's binary, by the FMI 3.0 table of docs/fmu.md.
rm -rf "$OUT/fmu3"
mkdir -p "$OUT/fmu3"
python3 -m zipfile -e target/fmu/SafeHri3.fmu "$OUT/fmu3"
token=$(sed -n 's/.*instantiationToken="\([^"]*\)".*/\1/p' "$OUT/fmu3/modelDescription.xml" | head -1)
test -n "$token"
vr3() { sed -n '/fmu3-variables:begin/,/fmu3-variables:end/p' docs/fmu.md | sed -n "s/^| \([0-9]*\) | \`$1\` |.*/\1/p" | head -1; }
cc -std=c99 -Wall -Wextra -Werror -o "$OUT/driver3" fmu/tests/c/valgrind_driver3.c -ldl
echo "-- valgrind $OUT/driver3"
valgrind -q --error-exitcode=97 --leak-check=full \
  --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible \
  "$OUT/driver3" "$PWD/$OUT/fmu3/binaries/x86_64-linux/SafeHri3.so" "$token" \
  "$(vr3 humans)" "$(vr3 human.x)" "$(vr3 u.x)" "$(vr3 d_min)" "$(vr3 config)"
