# SPDX-License-Identifier: Apache-2.0
"""The takens wheel's build: setuptools (pyproject.toml's backend) asks the project's CMake to
build the extension takens._takens (python/CMakeLists.txt, the one build of it) and packs the
file with python/takens/. The version and description are the project() line's in the top
CMakeLists.txt. Offline, with Debian's packages (scripts/setup.sh):

    pip install --no-build-isolation ./python
    python3 -m build --wheel --no-isolation python

Environment: CMAKE_ARGS, more arguments for CMake's configure step (e.g. a compiler launcher);
CMAKE_BUILD_PARALLEL_LEVEL, compile jobs (default 2, the project's machine).
"""
import os
import pathlib
import re
import shlex
import subprocess
import sys

import pybind11
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent.parent
PROJECT = re.search(r'project\(takens VERSION (\S+).*?DESCRIPTION "([^"]+)"',
                    (ROOT / "CMakeLists.txt").read_text(), re.S)


class CMakeBuild(build_ext):
    """Configures the project with only the libraries and the module, builds the module into the
    folder setuptools packs."""

    def build_extension(self, ext):
        target = pathlib.Path(self.get_ext_fullpath(ext.name)).resolve()
        build = pathlib.Path(self.build_temp).resolve() / "cmake"
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                        f"-DTAKENS_PYTHON={sys.executable}",
                        f"-DTAKENS_PYTHON_MODULE_DIR={target.parent}",
                        f"-Dpybind11_DIR={pybind11.get_cmake_dir()}",
                        "-DTAKENS_BUILD_PYTHON=ON", "-DTAKENS_BUILD_TOOLS=OFF",
                        "-DTAKENS_BUILD_TESTS=OFF", "-DTAKENS_BUILD_BENCH=OFF",
                        "-DTAKENS_BUILD_DRIVERS=OFF", "-DTAKENS_INSTALL=OFF",
                        *shlex.split(os.environ.get("CMAKE_ARGS", ""))], check=True)
        subprocess.run(["cmake", "--build", str(build), "--target", "takens_python_module",
                        "--parallel", os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL", "2")],
                       check=True)
        if not target.is_file():
            raise RuntimeError(f"CMake did not write {target}")


setup(version=PROJECT.group(1), description=PROJECT.group(2),
      ext_modules=[Extension("takens._takens", sources=[])], cmdclass={"build_ext": CMakeBuild})
