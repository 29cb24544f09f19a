#!/usr/bin/env bash
# Installs the Debian packages a task needs, and nothing when all are there.
# Usage: scripts/install-deps.sh [core|bench|mpi|fuzz|vtk|interop|browser|python|paraview|pybench|all]...
#        (default: core)
set -euo pipefail

declare -A GROUPS_=(
  [core]="cmake make g++ pkg-config libzstd-dev libcli11-dev doctest-dev zlib1g-dev libpng-dev libopenexr-dev libxxhash-dev nlohmann-json3-dev libtinyxml2-dev libnifti2-dev libgdcm-dev libjpeg62-turbo-dev libboost-dev"
  [bench]="zstd libzfp-dev gnuplot-nox"
  [mpi]="libopenmpi-dev openmpi-bin"
  [fuzz]="clang libclang-rt-dev"
  [vtk]="python3-paraview xvfb"
  [browser]="chromium python3-numpy"
  # The Python module and its tests (pybind11, pytest; nibabel and pydicom for the examples).
  [python]="pybind11-dev python3-dev python3-numpy python3-pytest python3-nibabel python3-pydicom python3-imageio python3-pil"
  # The ParaView reader's test: pvpython, rendering offscreen under Xvfb.
  [paraview]="paraview python3-paraview xvfb xauth"
  # The Python peers of `make bench-python`: h5py with hdf5plugin's filters, zarr, zfpy.
  [pybench]="python3-h5py python3-hdf5plugin hdf5-filter-plugin-zfp-serial hdf5-filter-plugin-blosc-serial python3-zarr python3-numcodecs python3-zfpy"
  [interop]="python3-numpy python3-nibabel python3-pydicom python3-gdcm libgdcm-tools python3-paraview python3-zstandard python3-xxhash"
)

want=()
for group in "${@:-core}"; do
  if [[ $group == all ]]; then
    for g in "${!GROUPS_[@]}"; do want+=(${GROUPS_[$g]}); done
  elif [[ -n ${GROUPS_[$group]:-} ]]; then
    want+=(${GROUPS_[$group]})
  else
    echo "install-deps: unknown group '$group'" >&2
    exit 2
  fi
done

missing=()
for pkg in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
((${#missing[@]} == 0)) && exit 0

if [[ $(id -u) -ne 0 ]]; then
  echo "install-deps: missing packages (${missing[*]}); run as root or install them with apt-get" >&2
  exit 1
fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
log=$(mktemp /tmp/wvol-apt.XXXXXX.log)
if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
  cat "$log" >&2
  echo "install-deps: apt-get failed (log above)" >&2
  exit 1
fi
rm -f "$log"
