"""Builds the `takens` Python package: the pybind11 module takens._takens over the C++ core
(lib/, header-only), takens::sim and takens::app (sim/src, app/src, compiled in), with Eigen and HDF5 from pkg-config.
Install offline: pip install --no-build-isolation ./python (from the repository's root)."""
import glob
import os
import shlex
import subprocess

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension
from setuptools import setup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# TAKENS_BUILD_JOBS compile jobs (default 2, the project's machine).
ParallelCompile("TAKENS_BUILD_JOBS", default=2).install()


def pkg_config(*args):
    out = subprocess.run(["pkg-config", *args], check=True, capture_output=True, text=True).stdout
    return shlex.split(out)


cflags = pkg_config("--cflags", "eigen3", "hdf5")
# TAKENS_SIM_LIBRARY, TAKENS_APP_LIBRARY: libtakens_sim.a and libtakens_app.a already built
# (position-independent, as CMake builds them) to link instead of compiling sim/src and app/src
# again (the CMake build's takens_python target does this).
# TAKENS_PY_BUILD_DIR: where setuptools' build/ and egg-info go (default: python/build).
sim_library = os.environ.get("TAKENS_SIM_LIBRARY", "")
app_library = os.environ.get("TAKENS_APP_LIBRARY", "")
build_dir = os.environ.get("TAKENS_PY_BUILD_DIR", os.path.join(ROOT, "python", "build"))
sim_sources = [] if sim_library else sorted(glob.glob(os.path.join(ROOT, "sim", "src", "*.cpp")))
app_sources = [] if app_library else sorted(glob.glob(os.path.join(ROOT, "app", "src", "*.cpp")))
headers = sorted(glob.glob(os.path.join(ROOT, d, "include", "**", "*.hpp"), recursive=True)
                 for d in ("lib", "sim", "app"))
headers = [h for group in headers for h in group]
libs = pkg_config("--libs", "hdf5")
ext = Pybind11Extension(
    "takens._takens",
    sources=[os.path.join(ROOT, "python", "src", "module.cpp")] + app_sources + sim_sources,
    depends=headers,
    include_dirs=[os.path.join(ROOT, d, "include") for d in ("lib", "sim", "app")]
    + [f[2:] for f in cflags if f.startswith("-I")],
    library_dirs=[f[2:] for f in libs if f.startswith("-L")],
    libraries=[f[2:] for f in libs if f.startswith("-l")],
    cxx_std=20,
    # -g0: Debian's Python builds with -g; debug info here only slows the build.
    extra_compile_args=["-O2", "-g0"],
    # app before sim: a static library's symbols are taken only by what is linked before it.
    extra_objects=[lib for lib in (app_library, sim_library) if lib],
    extra_link_args=["-pthread"],
)

setup(
    name="takens",
    version="0.1.0",
    description="Short-term anticipation of human body motion by DMD with delays",
    packages=["takens"],
    ext_modules=[ext],
    install_requires=["numpy"],
    python_requires=">=3.9",
    options={"build": {"build_base": build_dir}, "egg_info": {"egg_base": build_dir}},
)
