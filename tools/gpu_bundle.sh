#!/usr/bin/env bash
# The Python packages the device check (tools/gpu_check.sh) needs on a machine that
# cannot reach a package registry, gathered here where pip can, into .gpu_bundle/
# (ignored by git). The check installs them from there when it finds no .venv.
#
#     bash tools/gpu_bundle.sh [PYTHON_VERSION]     # the device's Python, default 3.12
#
# The versions are the ones installed in this checkout's .venv, so that the device runs
# what the tests here ran. Packages the device's image already holds (numpy, scipy,
# matplotlib, pytest, rich, colorama) are left out; the check says so if one is missing.
# protobuf travels all the same: the MCAP schemas' generated code checks that the
# runtime is at least the version that generated it (5.29 for foxglove-schemas 0.4).
#
# Taichi's wheel (about 54 MiB) does not fit beside the working tree in a 64 MiB transfer,
# so it travels unpacked and recompressed (xz) without what Python never loads: the C API
# library for ahead-of-time use, its headers, and the examples. About 22 MiB.
set -euo pipefail
cd "$(dirname "$0")/.."
PYV="${1:-3.12}"
PY=.venv/bin/python
BUNDLE=.gpu_bundle
PACKAGES=(taichi dill mcap mcap-protobuf-support foxglove-schemas-protobuf protobuf lz4 zstandard)

pins=()
for p in "${PACKAGES[@]}"; do
    pins+=("$p==$("$PY" -c "import importlib.metadata as m, sys; print(m.version(sys.argv[1]))" "$p")")
done
rm -rf "$BUNDLE" && mkdir -p "$BUNDLE"
platforms=()
for n in 17 24 27 28 31 34; do platforms+=(--platform "manylinux_2_${n}_x86_64"); done
"$PY" -m pip download --quiet --no-deps --only-binary=:all: --python-version "$PYV" --implementation cp \
    "${platforms[@]}" --platform manylinux2014_x86_64 --platform manylinux1_x86_64 -d "$BUNDLE" "${pins[@]}"

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
wheel=("$BUNDLE"/taichi-*.whl)
(cd "$stage" && unzip -q "$OLDPWD/${wheel[0]}")
rm -rf "$stage"/taichi/_lib/c_api "$stage"/taichi-*.data "$stage"/taichi/examples
# the device unpacks this over site-packages: the package and its metadata, nothing else
(cd "$stage" && tar -cf - taichi taichi-*.dist-info) | xz -T0 -9 > "$BUNDLE/$(basename "${wheel[0]}" .whl).tar.xz"
rm "${wheel[0]}"

echo "$BUNDLE for Python $PYV:"
ls -l "$BUNDLE" | tail -n +2
tree_mib=$(git ls-files -z | xargs -0 du -cb | tail -1 | cut -f1)
bundle_mib=$(du -cb "$BUNDLE" | tail -1 | cut -f1)
echo "working tree $((tree_mib / 1048576)) MiB + bundle $((bundle_mib / 1048576)) MiB (a device call carries 64 MiB)"
