#!/usr/bin/env bash
# FMU part: everything set up here on a fresh machine: a Python venv (.venv) with
# python-demo/requirements.txt and the FMU's build tools (fmu/requirements-build.txt:
# cargo-zigbuild and ziglang), the FMU built for glibc 2.17 and packed by
# `cargo xtask fmu --portable`, `fmpy validate`, rust-fmi's fmi-sim, then pytest on the packed
# FMUs and the demos
# (exit code 5, "no tests collected", is a failure).
set -euo pipefail
cd "$(dirname "$0")/../.."
# shellcheck source=scripts/venv.sh
source scripts/venv.sh
stamp=.venv/.safehri-requirements
wanted=$(cat python-demo/requirements.txt fmu/requirements-build.txt)
if [ "$wanted" != "$(cat "$stamp" 2>/dev/null)" ]; then
  echo "== pip install -r python-demo/requirements.txt -r fmu/requirements-build.txt"
  .venv/bin/python -m pip install --quiet --disable-pip-version-check \
    -r python-demo/requirements.txt -r fmu/requirements-build.txt
  printf '%s' "$wanted" > "$stamp"
fi
# rust-fmi's fmi-sim, a second FMI master for python-demo/tests/test_fmu3.py, built once into
# ~/.cache/safehri-tools (SAFEHRI_TOOLS) and reused: the first time it takes about 10 minutes
# on 2 cores (it builds arrow, and bindgen, which needs libclang), later runs none.
TOOLS="${SAFEHRI_TOOLS:-$HOME/.cache/safehri-tools}"
# (fmi-sim 0.7.0 prints its version as an error and exits 1: read the text, not the status.)
version=$(RUST_BACKTRACE=0 "$TOOLS/bin/fmi-sim" --version 2>&1 || true)
if ! grep -q "fmi-sim 0.7.0" <<< "$version"; then
  # libclang itself (libclang.so, libclang-14.so.1), not libclang-cpp, which bindgen cannot load.
  if ! ldconfig -p | grep -qE 'libclang(-[0-9.]+)?\.so'; then
    echo "== apt-get install libclang-dev (bindgen of fmi-sim)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y libclang-dev > /dev/null 2>&1 || { apt-get update > /dev/null && apt-get install -y libclang-dev > /dev/null; }
  fi
  echo "== cargo install fmi-sim 0.7.0 into $TOOLS"
  cargo install fmi-sim --version 0.7.0 --locked --root "$TOOLS"
fi
export SAFEHRI_FMI_SIM="$TOOLS/bin/fmi-sim"
echo "== cargo xtask fmu --portable"
cargo xtask fmu --portable
export SAFEHRI_FMU="$PWD/target/fmu/SafeHri.fmu"
echo "== fmpy validate"
.venv/bin/fmpy validate "$SAFEHRI_FMU"
echo "== pytest python-demo"
set +e
# The native-backend tests are 40-python.sh's (after it installs this tree's package): here an
# installed package from an earlier build would be compared with this FMU.
MPLBACKEND=Agg .venv/bin/python -m pytest -q -p no:cacheprovider python-demo/tests -k "not native"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: failing" >&2
  exit 1
fi
exit "$rc"
