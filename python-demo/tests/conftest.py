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
