#!/bin/sh
# ctest's paraview_reader: runs test_reader.py (path in $1) in pvpython against a virtual X
# server of its own; 77 (skip) where either is missing.
for tool in pvpython Xvfb; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "skip: $tool not on PATH"
    exit 77
  fi
done
dir=$(mktemp -d "${TMPDIR:-/tmp}/wvol-xvfb.XXXXXX") || exit 1
xpid=
trap '[ -n "$xpid" ] && kill "$xpid" 2>/dev/null; rm -rf "$dir"' EXIT
# Xvfb, not xvfb-run: -displayfd lets the server take a display whose sockets are all free
# (on a shared host another server can hold :99's abstract socket while /tmp shows nothing)
# and writes its number once it accepts connections, which needs no signal or cookie file.
# -noreset: by default the server resets when its last client leaves, and ParaView's first
# connection (a probe of OpenGL's capabilities) leaves just before the render view's opens;
# on a loaded machine that one lands mid-reset and fails ("bad X server connection", seen in
# CI and reproduced here under load). A 24-bit screen: GLX contexts are not guaranteed on 8.
: >"$dir/display"   # before the server starts, so that the wait below can read it at once
Xvfb -displayfd 3 -screen 0 1024x768x24 -nolisten tcp -noreset 3>>"$dir/display" 2>"$dir/xvfb.log" &
xpid=$!
tries=0
while [ "$(wc -l <"$dir/display")" -lt 1 ]; do
  tries=$((tries + 1))
  if ! kill -0 "$xpid" 2>/dev/null || [ "$tries" -gt 300 ]; then
    echo "paraview reader: Xvfb did not start within 30 s; its log:"
    cat "$dir/xvfb.log"
    exit 1
  fi
  sleep 0.1
done
unset XAUTHORITY
DISPLAY=:$(cat "$dir/display") pvpython "$1"
status=$?
# The CI host's one failure so far was pvpython's "bad X server connection": say what the
# server did, so that a next one explains itself.
if [ "$status" -ne 0 ] && [ "$status" -ne 77 ]; then
  kill -0 "$xpid" 2>/dev/null || echo "paraview reader: Xvfb had exited"
  echo "paraview reader: Xvfb's log:"
  cat "$dir/xvfb.log"
fi
exit "$status"
