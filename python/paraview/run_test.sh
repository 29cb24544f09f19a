#!/bin/sh
# ctest's paraview_reader: runs test_reader.py (path in $1) in pvpython under a virtual X
# server; 77 (skip) where either is missing. pvpython and xvfb-run both pass the script's
# exit status on (checked: 0, 1 and 77), so `exec` is all the propagation needed.
for tool in pvpython xvfb-run; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "skip: $tool not on PATH"
    exit 77
  fi
done
# A 24-bit screen: GLX contexts are not guaranteed on xvfb-run's default 8-bit one.
exec xvfb-run -a -s "-screen 0 1024x768x24" pvpython "$1"
