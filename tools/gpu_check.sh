#!/usr/bin/env bash
# The device check, for a machine with a CUDA GPU: the GPU tests on CUDA, then the
# performance table with the batch up to 4,096 worms, then where 4,096 worms' device time
# goes (tools/profile_gpu_batch.py: a diagnosis, outside the verdict); 9.5 minutes at
# most (TESTS_TIMEOUT 300 s, PERF_TIMEOUT 240 s, the profile what is left of CHECK_SECONDS,
# 570 s, up to 150 s). Run from the repository root:
#
#     bash tools/gpu_check.sh [ARCH] [RESULTS]
#
# ARCH: cuda (default), vulkan or gpu, on a real GPU (on lavapipe the tests need about
# TESTS_TIMEOUT=600 and the table does not finish: there run `pytest -m gpu tests/gpu`).
# RESULTS: where the log (gpu_check_ARCH.log: the device, the versions, the tests', the
# table's and the profile's output), the table (perf_ARCH_f32.json) and the profile
# (profile_ARCH_4096.json) go; default benchmarks/results. Taichi's profiler crashes
# lavapipe (Mesa 22.3), so there the profile fails, after the verdict.
#
# Python: .venv/bin/python where the checkout has one; else $PYTHON (default python3),
# which needs numpy, scipy, matplotlib, pytest, rich and colorama, and gets the rest from
# .gpu_bundle/ (made by tools/gpu_bundle.sh where pip reaches a registry) when it
# has no Taichi. A machine that cannot install anything runs it so: carry .gpu_bundle
# along with the working tree and name a RESULTS folder that comes back.
set -uo pipefail
cd "$(dirname "$0")/.."
ARCH="${1:-cuda}"
RESULTS="${2:-benchmarks/results}"
mkdir -p "$RESULTS"
LOG="$RESULTS/gpu_check_${ARCH}.log"
exec > >(tee "$LOG") 2>&1

fail() { echo "gpu_check: $*"; exit 2; }

if [[ -z "${PYTHON:-}" && -x .venv/bin/python ]]; then
    PY=.venv/bin/python
else
    PY="${PYTHON:-python3}"
    if ! "$PY" -c "import taichi" 2>/dev/null; then
        [[ -d .gpu_bundle ]] || fail "$PY has no Taichi and there is no .gpu_bundle/ (tools/gpu_bundle.sh makes it)"
        site=/tmp/wormfield_site
        "$PY" -m pip install --quiet --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$site" .gpu_bundle/*.whl \
            || fail "the wheels of .gpu_bundle/ do not install on $PY ($("$PY" -V)): remake it for this Python"
        "$PY" -c "import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2], filter='data')" \
            .gpu_bundle/taichi-*.tar.xz "$site" || fail "Taichi from .gpu_bundle/ does not unpack"
        export PYTHONPATH="$site${PYTHONPATH:+:$PYTHONPATH}"
    fi
    # wormfield uninstalled: its subpackages linked where Python looks
    # (tools/link_subpackages.py), the root on the path for scripts in other folders
    if ! "$PY" -c "import wormfield.fields" 2>/dev/null; then
        export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
        "$PY" tools/link_subpackages.py || fail "wormfield's subpackages could not be linked"
    fi
fi
"$PY" -c "import numpy, scipy, matplotlib, pytest, rich, colorama, taichi, mcap, wormfield.fields" \
    || fail "$PY lacks a package (above) that the check needs"

# COMMIT: the commit checked, for a copy of the tree without .git
echo "== $(date -u +%FT%TZ), commit ${COMMIT:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo "(no nvidia-smi)"
"$PY" -c "import sys, importlib.metadata as m; print('python', sys.version.split()[0], *(f'{p} {m.version(p)}' for p in ('numpy', 'taichi')))"

status=0
echo "== tests/gpu on $ARCH"
# the image's own pytest plugins left out: the tests need none; a device that does not
# start fails the tests rather than skipping them
WORMFIELD_GPU_ARCH="$ARCH" WORMFIELD_GPU_REQUIRED=1 PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 timeout "${TESTS_TIMEOUT:-300}" "$PY" -m pytest -q -o addopts="" -p no:cacheprovider -rs tests/gpu || status=1
echo "== wormfield perf --quick --arch $ARCH"
timeout "${PERF_TIMEOUT:-240}" "$PY" -m wormfield.cli perf --quick --arch "$ARCH" --json "$RESULTS/perf_${ARCH}_f32.json" --force || status=1
echo "== profile of 4,096 worms on $ARCH (a diagnosis: it does not change the verdict)"
left=$(( ${CHECK_SECONDS:-570} - SECONDS ))
if (( left >= 40 )); then
    timeout $(( left < 150 ? left : 150 )) "$PY" tools/profile_gpu_batch.py --batch 4096 --arch "$ARCH" \
        --json "$RESULTS/profile_${ARCH}_4096.json" || echo "(the profile did not finish)"
else
    echo "(left out: ${left} s left of the check's ${CHECK_SECONDS:-570} s)"
fi
echo "== gpu_check: $([[ $status == 0 ]] && echo passed || echo FAILED), log $LOG"
exit $status
