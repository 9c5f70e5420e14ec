# SPDX-License-Identifier: Apache-2.0
"""The documented installs of the takens package, run as a user would (CTest: python.install).

usage: install_check.py SOURCE WORK [COMPILER_LAUNCHER]

Copies SOURCE's files (git's tracked and untracked-but-not-ignored ones: a clean clone of the
work tree, with no build folder) into WORK/clone, then runs, with bash in that copy, the
fenced ```sh blocks of python/README.md's "Install" section: pip into a fresh venv of Debian's
Python, then the wheel built by `python -m build` into another fresh venv. After each it imports
the package from outside the copy and checks its version, a forecast, that it holds the stub and
py.typed, and that its .dist-info holds LICENSE, NOTICE and the texts in LICENSES/.
COMPILER_LAUNCHER (e.g. ccache) reaches CMake as CMAKE_ARGS.
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import time

source, work = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
launcher = sys.argv[3] if len(sys.argv) > 3 else ""
clone = work / "clone"
shutil.rmtree(work, ignore_errors=True)
files = subprocess.run(["git", "-C", str(source), "ls-files", "-z", "--cached", "--others",
                        "--exclude-standard"], check=True, capture_output=True).stdout
for name in filter(None, files.decode().split("\0")):
    if (source / name).is_symlink():  # as git checks them out (python/LICENSE -> ../LICENSE)
        (clone / name).parent.mkdir(parents=True, exist_ok=True)
        os.symlink(os.readlink(source / name), clone / name)
    elif (source / name).is_file():
        (clone / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source / name, clone / name)

readme = (clone / "python" / "README.md").read_text()
install = readme[readme.index("\n## Install"):]
install = install[:install.index("\n## ", 1)]
blocks = re.findall(r"```sh\n(.*?)```", install, re.S)
assert len(blocks) == 2, f"python/README.md's Install section has {len(blocks)} sh blocks, not 2"

env = dict(os.environ)
env.pop("PYTHONPATH", None)
if launcher:
    env["CMAKE_ARGS"] = (f"-DCMAKE_CXX_COMPILER_LAUNCHER={launcher} "
                         f"-DCMAKE_C_COMPILER_LAUNCHER={launcher}")
    env["CCACHE_BASEDIR"] = str(clone)  # hashed relative to the copy: reruns hit the cache
CHECK = """
import importlib.metadata, importlib.resources, numpy as np, takens
assert takens.__version__ == importlib.metadata.version("takens"), takens.__version__
print("takens", takens.__version__, "from", takens.__file__)
assert takens.forecast(np.ones((50, 3)), 5, delays=20).shape == (5, 3)
files = {f.name for f in importlib.resources.files("takens").iterdir()}
assert {"py.typed", "_takens.pyi"} <= files, files
licences = {p.name for p in importlib.metadata.distribution("takens").files}
assert {"LICENSE", "NOTICE", "MIT.txt", "GPL-2.0-or-later.txt"} <= licences, licences
"""
for block, venv in zip(blocks, ("venv", "venv-wheel")):
    for left in ("python/build", "python/dist", "python/takens.egg-info"):  # each from scratch
        shutil.rmtree(clone / left, ignore_errors=True)
    script = "set -euxo pipefail\n" + block
    t0 = time.monotonic()
    subprocess.run(["bash", "-c", script], cwd=clone, env=env, check=True)
    print(f"install_check: {time.monotonic() - t0:.0f} s for:\n{block}", flush=True)
    python = clone / venv / "bin" / "python"
    subprocess.run([str(python), "-c", CHECK], cwd=work, env=env, check=True)
print("install_check: both documented installs work")
