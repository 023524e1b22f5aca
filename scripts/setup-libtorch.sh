#!/usr/bin/env bash
# Installs libtorch 2.13.0 (the version tch 0.26 is built for) from the PyPI
# torch wheel into .venv, without its Python dependencies (the slim CPU
# install of ../shared/reference/nn-notes.md), and links the wheel's torch
# folder (include/ and lib/) to .deps/libtorch, where .cargo/config.toml points
# LIBTORCH. TACL_TORCH_FULL=1 installs the full wheel with its CUDA libraries.
# Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=2.13.0
if [ -f .deps/libtorch/lib/libtorch_cpu.so ] && [ -z "${TACL_TORCH_FULL:-}" ]; then
  exit 0
fi
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
if [ -n "${TACL_TORCH_FULL:-}" ]; then
  .venv/bin/pip install --quiet --disable-pip-version-check "torch==$VERSION"
else
  .venv/bin/pip install --quiet --disable-pip-version-check --no-deps \
    "torch==$VERSION" nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85
fi
SITE=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
mkdir -p .deps
ln -sfn "$SITE/torch" .deps/libtorch
echo "libtorch $VERSION linked at .deps/libtorch"
