# SPDX-License-Identifier: Apache-2.0
"""Paths the tests share: the repository, the `takens` program, the shared data sets."""
import os
import pathlib

import pytest

SOURCE = pathlib.Path(os.environ.get("TAKENS_SOURCE_DIR",
                                     pathlib.Path(__file__).resolve().parents[2]))
SHARED = pathlib.Path(os.environ.get("TAKENS_SHARED_DATA", SOURCE.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def takens_bin():
    path = os.environ.get("TAKENS_BIN", str(SOURCE / "build" / "tools" / "takens"))
    if not os.access(path, os.X_OK):
        pytest.fail(f"the takens program is not at {path} (set TAKENS_BIN)")
    return path
