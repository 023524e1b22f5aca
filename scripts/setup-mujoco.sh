#!/usr/bin/env bash
# Installs MuJoCo's C library from its PyPI wheel into .deps/mujoco/lib, where
# the build (see .cargo/config.toml) links it and the binaries' rpath finds it.
# Idempotent: does nothing when the library is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=3.17.0
LIB_DIR=.deps/mujoco/lib
if [ -f "$LIB_DIR/libmujoco.so.$VERSION" ] && [ -L "$LIB_DIR/libmujoco.so" ]; then
  exit 0
fi
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check "mujoco==$VERSION"
SITE=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
mkdir -p "$LIB_DIR"
cp "$SITE/mujoco/libmujoco.so.$VERSION" "$LIB_DIR/"
ln -sf "libmujoco.so.$VERSION" "$LIB_DIR/libmujoco.so"
echo "MuJoCo $VERSION installed in $LIB_DIR"
