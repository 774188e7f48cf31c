#!/usr/bin/env bash
# C ABI and C++ demo: the header compiles warning-free as C99 and C++17, libsafehri.so exports
# exactly the functions the header declares, the C tests (every error path, save/restore,
# threads) pass against the shared and the static library and under valgrind, and the C++ demo
# builds with CMake, runs, and runs clean under valgrind. Installs CMake if it is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
LIB=$ROOT/target/release
OUT=$ROOT/build/capi-tests
mkdir -p "$OUT"
CFLAGS=(-std=c99 -Wall -Wextra -pedantic -Werror -I"$ROOT/include" -I"$ROOT/tests/c")
CXXFLAGS=(-std=c++17 -Wall -Wextra -pedantic -Werror -I"$ROOT/include")
VALGRIND=(valgrind -q --error-exitcode=97 --leak-check=full
  --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible)

# Tools a fresh machine may lack (Debian packages).
need=()
command -v cmake > /dev/null || need+=(cmake)
command -v valgrind > /dev/null || need+=(valgrind)
if [ ${#need[@]} -gt 0 ]; then
  echo "-- installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y "${need[@]}" > /dev/null 2>&1 || { apt-get update > /dev/null && apt-get install -y "${need[@]}" > /dev/null; }
fi

echo "-- cargo build --release --lib (cdylib + staticlib)"
cargo build --release --lib -p safehri
test -f "$LIB/libsafehri.so" && test -f "$LIB/libsafehri.a"

echo "-- header: C99 and C++17, -Wall -Wextra -pedantic -Werror"
printf '#include "safehri.h"\nint main(void) { return safehri_abi_version() == SAFEHRI_ABI_VERSION ? 0 : 1; }\n' \
  > "$OUT/header_c.c"
gcc "${CFLAGS[@]}" "$OUT/header_c.c" -L"$LIB" -lsafehri -Wl,-rpath,"$LIB" -o "$OUT/header_c"
"$OUT/header_c"
printf '#include "safehri.hpp"\nint main() { return safehri::Config::defaults().number("dim") == 2.0 ? 0 : 1; }\n' \
  > "$OUT/header_cpp.cpp"
g++ "${CXXFLAGS[@]}" "$OUT/header_cpp.cpp" -L"$LIB" -lsafehri -Wl,-rpath,"$LIB" -o "$OUT/header_cpp"
"$OUT/header_cpp"

echo "-- exported symbols == functions declared in include/safehri.h"
grep -oE '\bsafehri_[a-z0-9_]+\(' include/safehri.h | tr -d '(' | sort -u > "$OUT/declared.txt"
nm -D --defined-only "$LIB/libsafehri.so" | awk '{print $3}' | sort -u > "$OUT/exported.txt"
if ! diff -u "$OUT/declared.txt" "$OUT/exported.txt"; then
  echo "libsafehri.so exports other symbols than include/safehri.h declares" >&2
  exit 1
fi
if grep -qv '^safehri_' "$OUT/exported.txt"; then
  echo "libsafehri.so exports a symbol without the safehri_ prefix" >&2
  exit 1
fi
echo "   $(wc -l < "$OUT/declared.txt") functions, all safehri_-prefixed"
# The static library defines every declared function too.
nm --defined-only "$LIB/libsafehri.a" 2>/dev/null | awk '$2 == "T" {print $3}' | grep '^safehri_' \
  | sort -u > "$OUT/static.txt"
diff -u "$OUT/declared.txt" "$OUT/static.txt"

echo "-- C tests (shared library, then static library, then valgrind)"
for t in tests/c/test_*.c; do
  name=$(basename "$t" .c)
  gcc "${CFLAGS[@]}" -pthread "$t" -L"$LIB" -lsafehri -Wl,-rpath,"$LIB" -lm -o "$OUT/$name"
  "$OUT/$name"
  gcc "${CFLAGS[@]}" -pthread "$t" "$LIB/libsafehri.a" -lm -ldl -lpthread -o "$OUT/${name}_static"
  "$OUT/${name}_static" > /dev/null
  "${VALGRIND[@]}" "$OUT/$name" > /dev/null
done

echo "-- C++ demo (CMake)"
cmake -S cpp-demo -B build/cpp-demo -DSAFEHRI_BUILD_RUST=OFF > /dev/null
cmake --build build/cpp-demo
(cd build/cpp-demo && ./safehri_demo)
test "$(wc -l < build/cpp-demo/safehri_demo.csv)" -gt 100
echo "-- C++ demo under valgrind"
(cd build/cpp-demo && "${VALGRIND[@]}" ./safehri_demo --csv valgrind.csv > /dev/null)
echo "-- C ABI and C++ demo: all passed"
