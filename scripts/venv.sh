# Sourced (from the repository root) by the test parts that use the project's Python venv:
# creates .venv if it is missing, puts its bin on PATH (cargo-zigbuild and zig from the
# ziglang wheel are found there) and sets PY to its interpreter.
py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null || py=python3
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv with $py"
  "$py" -m venv .venv
fi
export PATH="$PWD/.venv/bin:$PATH"
PY="$PWD/.venv/bin/python"
