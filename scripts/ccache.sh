# SPDX-License-Identifier: Apache-2.0
# Sourced by the build scripts: compile through ccache (Debian's ccache, installed by setup.sh)
# so that a rebuild, or a build of another clone of the same code, reuses what was compiled.
# CCACHE_BASEDIR: paths inside the clone are hashed relative to the build folder, so two clones
# share the cache; CCACHE_NOHASHDIR: a debug build's working folder is left out of the hash too
# (its debug info then names the first clone's folder). TAKENS_CCACHE=0 turns it off.
export TAKENS_LAUNCHER=""
if [ "${TAKENS_CCACHE:-1}" != 0 ] && command -v ccache >/dev/null; then
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
  TAKENS_LAUNCHER="-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache"
fi
