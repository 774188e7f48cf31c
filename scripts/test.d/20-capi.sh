#!/usr/bin/env bash
# C ABI and C++ demo, tested as installed: `cargo xtask install` into a temporary prefix, then
# the installed library has its SONAME and symlinks, the headers compile warning-free as C99
# and C++17, libsafehri.so exports exactly the functions the header declares and neither it
# nor libsafehri.a carries the lab or clarabel, the C tests
# (every error path, save/restore, threads) pass against the shared and the static library
# and under valgrind, `pkg-config --cflags --libs safehri` builds a C program (and
# `--static` a static one), and the C++ demo builds with CMake's find_package(safehri), runs,
# and runs clean under valgrind. Installs CMake, valgrind and pkg-config if they are missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
OUT=$ROOT/build/capi-tests
mkdir -p "$OUT"
PREFIX=$(mktemp -d "${TMPDIR:-/tmp}/safehri-prefix.XXXXXX")
trap 'rm -rf "$PREFIX"' EXIT
LIB=$PREFIX/lib
CFLAGS=(-std=c99 -Wall -Wextra -pedantic -Werror -I"$PREFIX/include" -I"$ROOT/tests/c")
CXXFLAGS=(-std=c++17 -Wall -Wextra -pedantic -Werror -I"$PREFIX/include")
VALGRIND=(valgrind -q --error-exitcode=97 --leak-check=full
  --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible)

# Tools a fresh machine may lack (Debian packages; without root: pip install cmake, see
# docs/c-abi.md).
need=()
command -v cmake > /dev/null || need+=(cmake)
command -v valgrind > /dev/null || need+=(valgrind)
command -v pkg-config > /dev/null || need+=(pkg-config)
if [ ${#need[@]} -gt 0 ]; then
  echo "-- installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y "${need[@]}" > /dev/null 2>&1 || { apt-get update > /dev/null && apt-get install -y "${need[@]}" > /dev/null; }
fi

echo "-- cargo xtask install --prefix $PREFIX"
cargo xtask install --prefix "$PREFIX"
version=$(sed -n 's/^version = "\(.*\)"$/\1/p' Cargo.toml | head -1)
test -f "$LIB/libsafehri.so.$version" && test -f "$LIB/libsafehri.a"
test "$(readlink "$LIB/libsafehri.so.0")" = "libsafehri.so.$version"
test "$(readlink "$LIB/libsafehri.so")" = "libsafehri.so.0"
soname=$(readelf -d "$LIB/libsafehri.so.$version" | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p')
if [ "$soname" != "libsafehri.so.0" ]; then
  echo "libsafehri's SONAME is '$soname', expected libsafehri.so.0" >&2
  exit 1
fi
for f in include/safehri.h include/safehri.hpp lib/pkgconfig/safehri.pc \
  lib/cmake/safehri/safehriConfig.cmake lib/cmake/safehri/safehriConfigVersion.cmake \
  share/licenses/safehri/LICENSE-MIT share/licenses/safehri/LICENSE-APACHE; do
  test -f "$PREFIX/$f" || { echo "missing $PREFIX/$f" >&2; exit 1; }
done
cmp include/safehri.h "$PREFIX/include/safehri.h"
echo "   SONAME libsafehri.so.0, libsafehri.so -> libsafehri.so.0 -> libsafehri.so.$version"

echo "-- header: C99 and C++17, -Wall -Wextra -pedantic -Werror"
printf '#include "safehri.h"\nint main(void) { return safehri_abi_version() == SAFEHRI_ABI_VERSION ? 0 : 1; }\n' \
  > "$OUT/header_c.c"
gcc "${CFLAGS[@]}" "$OUT/header_c.c" -L"$LIB" -lsafehri -Wl,-rpath,"$LIB" -o "$OUT/header_c"
"$OUT/header_c"
readelf -d "$OUT/header_c" | grep -q 'NEEDED.*\[libsafehri.so.0\]'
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

echo "-- the installed library is the C ABI alone: no lab, no reference QP"
# Built with --no-default-features --features capi (xtask/src/install.rs); the lab and
# clarabel are for the command line, the tests and the benches.
LAYERS='(^|[^A-Za-z_])lab::|experiments|long_run|svg|clarabel'
nm -D -C "$LIB/libsafehri.so" | grep -E "$LAYERS" > "$OUT/foreign-so.txt" || true
nm -C "$LIB/libsafehri.a" 2>/dev/null | grep -E "$LAYERS" > "$OUT/foreign-a.txt" || true
for f in "$OUT/foreign-so.txt" "$OUT/foreign-a.txt"; do
  if [ -s "$f" ]; then
    echo "the installed library carries lab or clarabel symbols ($(wc -l < "$f") in $(basename "$f")):" >&2
    head -n 20 "$f" >&2
    exit 1
  fi
done
echo "   no lab, experiments, long_run, svg or clarabel symbols in libsafehri.so or libsafehri.a"

echo "-- pkg-config --cflags --libs safehri"
export PKG_CONFIG_PATH=$LIB/pkgconfig
test "$(pkg-config --modversion safehri)" = "$version"
# The static link needs the system libraries of Libs.private (pkg-config --static).
STATIC_LIBS=$(pkg-config --static --libs-only-l safehri | sed 's/-lsafehri//')
cat > "$OUT/pkg_config.c" <<'C'
#include <stdio.h>
#include "safehri.h"
int main(void) {
    SafeHriConfig *cfg = NULL;
    double d_min = 0.0;
    if (safehri_config_new_default(&cfg) != SAFEHRI_STATUS_OK) return 1;
    if (safehri_config_get_number(cfg, "safety.d_min", &d_min) != SAFEHRI_STATUS_OK) return 2;
    safehri_config_free(cfg);
    printf("safehri %s, d_min = %g\n", safehri_version(), d_min);
    return d_min == 2.0 ? 0 : 3;
}
C
# shellcheck disable=SC2046
gcc "${CFLAGS[@]}" "$OUT/pkg_config.c" $(pkg-config --cflags --libs safehri) \
  -Wl,-rpath,"$(pkg-config --variable=libdir safehri)" -o "$OUT/pkg_config"
"$OUT/pkg_config"
# shellcheck disable=SC2086
gcc "${CFLAGS[@]}" "$OUT/pkg_config.c" $(pkg-config --cflags safehri) "$LIB/libsafehri.a" \
  $STATIC_LIBS -o "$OUT/pkg_config_static"
"$OUT/pkg_config_static" > /dev/null
if readelf -d "$OUT/pkg_config_static" | grep -q libsafehri; then
  echo "the static program needs libsafehri.so" >&2
  exit 1
fi

echo "-- C tests (shared library, then static library, then valgrind)"
for t in tests/c/test_*.c; do
  name=$(basename "$t" .c)
  gcc "${CFLAGS[@]}" -pthread "$t" -L"$LIB" -lsafehri -Wl,-rpath,"$LIB" -lm -o "$OUT/$name"
  "$OUT/$name"
  # shellcheck disable=SC2086
  gcc "${CFLAGS[@]}" -pthread "$t" "$LIB/libsafehri.a" $STATIC_LIBS -o "$OUT/${name}_static"
  "$OUT/${name}_static" > /dev/null
  "${VALGRIND[@]}" "$OUT/$name" > /dev/null
done

echo "-- CMake: find_package(safehri) and its version check"
mkdir -p "$OUT/cmake-too-new"
cat > "$OUT/cmake-too-new/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.16)
project(too_new LANGUAGES C)
find_package(safehri 99 REQUIRED CONFIG)
CMAKE
if cmake -S "$OUT/cmake-too-new" -B "$OUT/cmake-too-new/build" -DCMAKE_PREFIX_PATH="$PREFIX" \
  > "$OUT/cmake-too-new.log" 2>&1; then
  echo "find_package(safehri 99) succeeded against safehri $version" >&2
  exit 1
fi
grep -q "safehriConfig.cmake, version: $version" "$OUT/cmake-too-new.log"

echo "-- C++ demo (CMake, find_package(safehri) from the prefix)"
rm -rf build/cpp-demo
cmake -S cpp-demo -B build/cpp-demo -DCMAKE_PREFIX_PATH="$PREFIX" > "$OUT/cpp-demo-cmake.log"
grep -q "safehri $version from $LIB/cmake/safehri" "$OUT/cpp-demo-cmake.log"
cmake --build build/cpp-demo
readelf -d build/cpp-demo/safehri_demo | grep -q 'NEEDED.*\[libsafehri.so.0\]'
(cd build/cpp-demo && ./safehri_demo) | tee "$OUT/cpp-demo.txt"
# The demo's own table: with safety on no strategy has a step below d_min and every minimum
# distance is at least d_min; with safety off some strategy has such steps (the scenes have
# the power to show the monitor's effect).
awk -v d_min=2.0 '
  $2 == "on" && NF >= 7 { on++; if ($5 != 0 || $4 < d_min) { print "safety on, " $1 ": " $5 " steps below d_min, min " $4; bad = 1 } }
  $2 == "off" && NF >= 7 { off++; below += $5 }
  END {
    if (on != 4 || off != 4) { print "expected 4 rows with safety on and 4 off, got " on " and " off; exit 1 }
    if (below == 0) { print "with safety off no step came below d_min: the demo shows nothing"; exit 1 }
    exit bad
  }' "$OUT/cpp-demo.txt"
echo "   C++ demo table: no step below d_min with safety on, some with it off"
test "$(wc -l < build/cpp-demo/safehri_demo.csv)" -gt 100
echo "-- C++ demo under valgrind"
(cd build/cpp-demo && "${VALGRIND[@]}" ./safehri_demo --csv valgrind.csv > /dev/null)
echo "-- C ABI and C++ demo: all passed"
