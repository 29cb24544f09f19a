#!/usr/bin/env bash
# VTK 9.1 (Debian 12's python3-vtk9), the peer renderer of `wvol bench render`, unpacked
# under PREFIX (default /opt/wvol-vtk9.1) beside the system's packages: as a package it
# conflicts with python3-paraview (VTK 9.2), which the ParaView reader's test needs. The
# .debs come from apt-get download; their shared-library dependencies are installed with
# apt-get (libtbb12 is the one ParaView does not pull in). Nothing when PREFIX is there.
# The benchmark passes PYTHONPATH and LD_LIBRARY_PATH into PREFIX to bench/vtk_render.py.
set -euo pipefail
prefix=${1:-/opt/wvol-vtk9.1}
[[ -f $prefix/usr/lib/python3/dist-packages/vtkmodules/all.py ]] && exit 0
if [[ $(id -u) -ne 0 ]]; then
  echo "install-vtk91: run as root to unpack VTK 9.1 into $prefix" >&2
  exit 1
fi
"$(dirname "$0")/install-deps.sh" vtk
export DEBIAN_FRONTEND=noninteractive
log=$(mktemp /tmp/wvol-vtk91.XXXXXX.log)
work=$(mktemp -d /tmp/wvol-vtk91.XXXXXX)
trap 'rm -rf "$work"' EXIT
if ! { apt-get install -y -qq --no-install-recommends libtbb12 &&
       (cd "$work" && apt-get download python3-vtk9 libvtk9.1 libvtk9.1-qt); } >"$log" 2>&1; then
  cat "$log" >&2
  echo "install-vtk91: apt-get failed (log above)" >&2
  exit 1
fi
rm -f "$log"
mkdir -p "$work/root"
for deb in "$work"/*.deb; do dpkg-deb -x "$deb" "$work/root"; done
rm -rf "$prefix.tmp" && mv "$work/root" "$prefix.tmp" && mv "$prefix.tmp" "$prefix"
PYTHONPATH=$prefix/usr/lib/python3/dist-packages LD_LIBRARY_PATH=$prefix/usr/lib/x86_64-linux-gnu \
  /usr/bin/python3 -c 'import vtkmodules.vtkRenderingVolume, vtk; print("install-vtk91: VTK", vtk.vtkVersion.GetVTKVersion())' >&2
