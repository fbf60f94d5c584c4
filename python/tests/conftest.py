"""Paths the tests get from CTest (python/CMakeLists.txt), with the build tree's defaults."""
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("UAVKF_CLI")
    if not exe or not os.path.exists(exe):
        pytest.skip("UAVKF_CLI is not set to the built uavkf tool (ctest sets it)")
    return exe


@pytest.fixture(scope="session")
def shared_data():
    return pathlib.Path(os.environ.get("UAVKF_SHARED_DATA", SOURCE_DIR.parent / "shared" / "data"))


def environment_without_preload():
    """The environment for programs that are not ours (Chromium): the sanitized build's
    LD_PRELOAD of the ASan runtime is for Python and the tool only."""
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    return env
