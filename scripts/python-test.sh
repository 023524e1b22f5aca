#!/usr/bin/env bash
# The Python package's tests, run by `make test`: the full torch wheel
# (`import torch` loads its CUDA libraries even on a CPU-only machine; the
# Rust build needs only the slim install), maturin, pytest, gymnasium and
# ONNX Runtime (which runs the exported ONNX graphs) from PyPI into .venv,
# the package built from python/ with the test build's dependencies (the dev
# profile, so nothing is compiled twice), then pytest.
# The tests compare with the `tacl` program of target/debug (TACL_BIN).
set -euo pipefail
cd "$(dirname "$0")/.."
TACL_TORCH_FULL=1 scripts/setup-libtorch.sh
.venv/bin/pip install --quiet --disable-pip-version-check \
  "maturin==1.16.0" "pytest==9.2.0" "gymnasium==1.4.0" "onnxruntime==1.31.1"
(cd python && VIRTUAL_ENV="$PWD/../.venv" ../.venv/bin/maturin develop --quiet --locked \
  --profile dev > /dev/null)
# `cargo test` has just built it; alone, build it.
[ -x target/debug/tacl ] || cargo build --quiet --locked -p tacl-cli
TACL_BIN="${TACL_BIN:-target/debug/tacl}" .venv/bin/python -m pytest -q python/tests
