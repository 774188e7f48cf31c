#!/usr/bin/env bash
# The release as a user without Rust meets it: a fresh venv on a PATH without cargo or rustc,
# `pip install` of the wheel 40-python.sh built with `cargo xtask dist` (and of fmpy), then
# scripts/wheel_check.py: the README's Python snippet, both FMUs from safehri.fmu_path() and a
# 10 s fmpy simulation of each. Then the release is reproducible: a second `cargo xtask dist`
# (every build a no-op by now) gives the same SHA256SUMS. The wheel stays under 10 MB, and the
# C SDK tarball holds the library, the headers and relocatable pkg-config and CMake files.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
if [ ! -f dist/SHA256SUMS ]; then
  echo "-- cargo xtask dist (40-python.sh did not run)"
  source scripts/venv.sh
  cargo xtask dist
fi
(cd dist && sha256sum -c --quiet SHA256SUMS)
wheel=$(ls "$ROOT"/dist/safehri-*.whl)
size=$(stat -c %s "$wheel")
echo "-- $(basename "$wheel"): $((size / 1024)) KiB"
if [ "$size" -ge $((10 * 1024 * 1024)) ]; then
  echo "the wheel is $size bytes, over 10 MB" >&2
  exit 1
fi
case "$(basename "$wheel")" in
  *manylinux_2_17_x86_64*) ;;
  *) echo "the wheel is not tagged manylinux_2_17 (glibc 2.17): $wheel" >&2; exit 1 ;;
esac

OUT=$ROOT/build/wheel
rm -rf "$OUT"
mkdir -p "$OUT"
py=$(command -v python3.11 || command -v python3)
# Only the system's directories: no ~/.cargo/bin, no .venv/bin.
clean_path=/usr/local/bin:/usr/bin:/bin
if env PATH="$clean_path" sh -c 'command -v cargo || command -v rustc' > /dev/null; then
  clean_path=/usr/bin:/bin
  if env PATH="$clean_path" sh -c 'command -v cargo || command -v rustc' > /dev/null; then
    echo "cargo or rustc is on the system PATH: cannot test an install without Rust" >&2
    exit 1
  fi
fi
"$py" -m venv "$OUT/venv"
start=$SECONDS
env PATH="$OUT/venv/bin:$clean_path" "$OUT/venv/bin/python" -m pip install --quiet \
  --disable-pip-version-check "$wheel" "fmpy>=0.3.22,<0.4"
echo "-- pip install of the wheel and fmpy into a fresh venv without Rust: $((SECONDS - start)) s"
(cd "$OUT" && env PATH="$OUT/venv/bin:$clean_path" MPLBACKEND=Agg \
  "$OUT/venv/bin/python" "$ROOT/scripts/wheel_check.py" "$ROOT/README.md")

echo "-- the C SDK tarball"
sdk=$(ls "$ROOT"/dist/safehri-*-x86_64-linux-gnu.tar.gz)
mkdir -p "$OUT/sdk"
tar -xzf "$sdk" -C "$OUT/sdk"
top=$(ls "$OUT/sdk")
for f in include/safehri.h include/safehri.hpp lib/libsafehri.a lib/libsafehri.so.0 \
  lib/pkgconfig/safehri.pc lib/cmake/safehri/safehriConfig.cmake share/licenses/safehri/LICENSE-MIT; do
  test -e "$OUT/sdk/$top/$f" || { echo "the SDK has no $f" >&2; exit 1; }
done
cmp include/safehri.h "$OUT/sdk/$top/include/safehri.h"
# Relocatable: pkg-config finds the unpacked prefix from the .pc file's own place.
moved=$OUT/moved/elsewhere
mkdir -p "$moved"
mv "$OUT/sdk/$top" "$moved/"
got=$(PKG_CONFIG_PATH="$moved/$top/lib/pkgconfig" pkg-config --cflags safehri | xargs)
inc=$(realpath "${got#-I}")
test "$inc" = "$(realpath "$moved/$top/include")" || { echo "pkg-config --cflags: '$got'" >&2; exit 1; }
printf '#include "safehri.h"\nint main(void) { return safehri_abi_version() == SAFEHRI_ABI_VERSION ? 0 : 1; }\n' > "$OUT/abi.c"
# shellcheck disable=SC2046
cc -std=c99 -Wall -Werror "$OUT/abi.c" $(PKG_CONFIG_PATH="$moved/$top/lib/pkgconfig" pkg-config --cflags --libs safehri) \
  -Wl,-rpath,"$moved/$top/lib" -o "$OUT/abi"
"$OUT/abi"
echo "   unpacked elsewhere, pkg-config and the shared library work from there"

echo "-- reproducible: cargo xtask dist again gives the same SHA256SUMS"
source scripts/venv.sh
cargo xtask dist --out "$OUT/dist-again"
if ! cmp dist/SHA256SUMS "$OUT/dist-again/SHA256SUMS"; then
  diff dist/SHA256SUMS "$OUT/dist-again/SHA256SUMS" >&2 || true
  exit 1
fi
echo "   the same SHA256SUMS"
