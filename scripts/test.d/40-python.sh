#!/usr/bin/env bash
# Python package part (python/, PyO3 + maturin): on a fresh machine too. Reuses the .venv of
# 30-fmu.sh (created here if missing), builds the release with `cargo xtask dist` (the wheel
# ships both FMUs), installs the wheel with its extras [campaign,test], then pytest on
# python/tests, the native backend of the MuJoCo demo and
# the replay demo (it reads its recording with the package; exit code 5, "no tests
# collected", is a failure). The campaign tests start one local Ray with 2 workers.
set -euo pipefail
cd "$(dirname "$0")/../.."
# shellcheck source=scripts/venv.sh
source scripts/venv.sh
# The MuJoCo demo's tests need the demo's requirements (30-fmu.sh installs them).
if ! "$PY" -c "import mujoco, fmpy" 2>/dev/null; then
  "$PY" -m pip install --quiet --disable-pip-version-check -r python-demo/requirements.txt
fi
# The release (cargo xtask dist: both FMUs, the C SDK, the wheel built by maturin with zig for
# glibc 2.17, SHA256SUMS); maturin comes from fmu/requirements-build.txt (30-fmu.sh installs
# it, here too if it did not run). The tests below run against the wheel a user installs.
if ! command -v maturin > /dev/null; then
  "$PY" -m pip install --quiet --disable-pip-version-check -r fmu/requirements-build.txt
fi
echo "== cargo xtask dist"
mkdir -p build
log=build/dist.log
cargo xtask dist 2> "$log" || { cat "$log" >&2; exit 1; }
cat "$log" >&2
# The wheel's native module is built by the FMUs' portable build (xtask/src/fmu.rs,
# portable_build): maturin must find every unit built and compile none.
if sed -n '/xtask: .*"maturin"/,$p' "$log" | grep -E '^ *Compiling '; then
  echo "maturin compiled the units above: the wheel's build no longer reuses the portable build" >&2
  exit 1
fi
wheel=$(ls dist/safehri-*.whl)
echo "== pip install $wheel[campaign,test]"
"$PY" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"
"$PY" -m pip install --quiet --disable-pip-version-check "$wheel[campaign,test]"
run_pytest() {
  set +e
  MPLBACKEND=Agg "$PY" -m pytest -q -p no:cacheprovider "$@"
  local rc=$?
  set -e
  if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests in $*: failing" >&2
    exit 1
  fi
  [ "$rc" -eq 0 ] || exit "$rc"
}
# The campaign tests compare a cell with `safehri simulate` (built by cargo test --release).
# The binary scripts/test.sh's cargo test built (this command is a no-op after it): any other
# cargo command (another package selection, no dev-dependencies) unifies the dependencies'
# features differently and rebuilds the core.
# (In target/, not the wheel's target directory.)
env -u CARGO_TARGET_DIR cargo test --release --quiet --workspace --exclude safehri-python --features safehri/test-hooks --no-run
export SAFEHRI_CLI="$PWD/target/release/safehri"
echo "== pytest python/tests"
# From another directory: the installed package is tested, not the source tree.
(cd python/tests && run_pytest .)
echo "== pytest python-demo (MuJoCo demo, native backend; the replay demo's recording reader)"
run_pytest python-demo/tests/test_mujoco_demo.py python-demo/tests/test_replay_demo.py -k native
echo "== overhead of a Python step (python/bench_step.py)"
# PYTHONSAFEPATH: the script directory (python/) would otherwise shadow the installed package
# with the source tree, which has no native module.
PYTHONSAFEPATH=1 "$PY" python/bench_step.py --steps 5000 --repeats 5
