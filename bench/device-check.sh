#!/usr/bin/env bash
# The device check of docs/BENCHMARKS.md ("Many cores and a GPU"): one
# prepared script for a machine with more cores and a CUDA GPU. Builds the
# release program against the full torch wheel, then prints
#   * tacl bench sim at 1, 2, 4, 8 and 16 threads (256 and 1024 environments),
#   * tacl bench ppo with the learner on CUDA (and PyTorch's on CUDA),
#   * a short tacl bench train of the flat CPU profile with runner.device = "cuda"
#     at 16 threads, and the same on the CPU,
# and leaves every JSON under ${OUT:-out/device-check}.
#
#   bench/device-check.sh            # on the device machine, from the repository root
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/device-check}
mkdir -p "$OUT"
nproc | tee "$OUT/nproc.txt"
(nvidia-smi --query-gpu=name,memory.total --format=csv || true) | tee "$OUT/gpu.txt"
TACL_TORCH_FULL=1 make build
T=target/release/tacl
for envs in 256 1024; do
  $T bench sim --envs $envs --threads 1,2,4,8,16 --seconds 8 --json "$OUT/sim-${envs}env.json" | grep -E "threads|ratio"
done
$T bench ppo --device cuda --threads 16 --json "$OUT/ppo-cuda.json"
$T bench train --config configs/go2-flat-cpu-noest.toml --device cuda --threads 16 \
  --iterations 20 --warmup 3 --repeats 3 --json "$OUT/train-cuda-16thr.json"
$T bench train --config configs/go2-flat-cpu-noest.toml --threads 2,16 \
  --iterations 20 --warmup 3 --repeats 3 --json "$OUT/train-cpu.json"
