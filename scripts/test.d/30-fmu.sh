#!/usr/bin/env bash
# FMU part: everything set up here on a fresh machine: a Python venv (.venv) with
# python-demo/requirements.txt, the FMU built and packed by `cargo xtask fmu`, then pytest on
# the packed FMU and the demos (exit code 5, "no tests collected", is a failure).
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null || py=python3
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv with $py"
  "$py" -m venv .venv
fi
stamp=.venv/.safehri-requirements
if ! cmp -s python-demo/requirements.txt "$stamp"; then
  echo "== pip install -r python-demo/requirements.txt"
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -r python-demo/requirements.txt
  cp python-demo/requirements.txt "$stamp"
fi
echo "== cargo xtask fmu"
cargo xtask fmu
export SAFEHRI_FMU="$PWD/target/fmu/SafeHri.fmu"
echo "== fmpy validate"
.venv/bin/fmpy validate "$SAFEHRI_FMU"
echo "== pytest python-demo"
set +e
MPLBACKEND=Agg .venv/bin/python -m pytest -q -p no:cacheprovider python-demo/tests
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: failing" >&2
  exit 1
fi
exit "$rc"
