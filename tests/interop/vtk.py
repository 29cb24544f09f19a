#!/usr/bin/env python3
"""PLACEHOLDER (issue 8): being written."""
import sys
print("interop vtk: not yet written", file=sys.stderr)
sys.exit(77)
