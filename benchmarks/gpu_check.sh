#!/usr/bin/env bash
# The device check, for a machine with a CUDA GPU (about 8 minutes): the GPU tests on
# CUDA, then the performance table with the batch up to 4,096 worms. Run from the
# repository root with the project installed (.venv); writes benchmarks/results/.
#
#     bash benchmarks/gpu_check.sh [ARCH]      # ARCH: cuda (default), vulkan or gpu
set -euo pipefail
cd "$(dirname "$0")/.."
ARCH="${1:-cuda}"
PY="${PYTHON:-.venv/bin/python}"
"$PY" -c "import taichi" >/dev/null
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2>/dev/null || true
WORMFIELD_GPU_ARCH="$ARCH" timeout 300 "$PY" -m pytest -q -o addopts="" tests/gpu
timeout 240 "$PY" -m wormfield.cli perf --quick --arch "$ARCH" --json "benchmarks/results/perf_${ARCH}_f32.json" --force
