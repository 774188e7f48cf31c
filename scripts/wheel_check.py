"""Run by scripts/test.d/45-wheel.sh in a fresh venv where only the wheel of `cargo xtask dist`
(and fmpy) is installed, on a PATH without cargo or rustc: the README's Python snippet runs,
both FMUs ship in the package, and fmpy simulates each for 10 s."""

import math
import pathlib
import re
import sys

import safehri

readme = pathlib.Path(sys.argv[1]).read_text()
snippet = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
scope = {}
exec(compile(snippet, "README.md", "exec"), scope)
out = scope["out"]
assert out.u.shape == (2,) and all(math.isfinite(v) for v in out.u), out.u
assert math.isfinite(out.phi) and out.humans[0]["distance"] > 0.0

from fmpy import read_model_description, simulate_fmu  # noqa: E402

for version, identifier in ((2, "SafeHri"), (3, "SafeHri3")):
    path = safehri.fmu_path(version)
    assert path.name == f"{identifier}.fmu" and path.is_file(), path
    assert read_model_description(str(path)).coSimulation.modelIdentifier == identifier
    result = simulate_fmu(str(path), stop_time=10.0, output=["u.x", "distance", "interventions"])
    assert len(result) > 100 and abs(result["time"][-1] - 10.0) < 1e-9, len(result)
    assert all(math.isfinite(v) for v in result["u.x"]), identifier
    print(f"{path.name}: 10 s simulated, {int(result['interventions'][-1])} interventions, "
          f"closest {min(result['distance'][1:]):.2f} m")
try:
    safehri.fmu_path(4)
except ValueError as e:
    assert "2 or 3" in str(e)
else:
    raise AssertionError("fmu_path(4) was accepted")
print(f"wheel check passed: safehri {safehri.__version__} from {pathlib.Path(safehri.__file__).parent}")
