import pathlib
import sys

import pytest

DEMO = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(DEMO))

import fmu_util  # noqa: E402


@pytest.fixture(scope="session")
def fmu_path():
    path = fmu_util.FMU_PATH
    assert path.is_file(), f"{path} is missing: build it with `cargo xtask fmu`"
    return path


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    from fmpy import extract

    return extract(str(fmu_path))


@pytest.fixture(scope="session", params=["fmi2", "fmi3"])
def either(request, fmu_path):
    """(path, unzipdir) of SafeHri.fmu (fmi2) or SafeHri3.fmu (fmi3): the call sequences of
    the tests that take it run for each standard."""
    from fmpy import extract

    path = fmu_path if request.param == "fmi2" else fmu_util.FMU3_PATH
    assert path.is_file(), f"{path} is missing: build it with `cargo xtask fmu`"
    return path, extract(str(path))
