#!/usr/bin/env python3
"""PLACEHOLDER (issue 8): being written."""
import sys
print("interop dicom: not yet written", file=sys.stderr)
sys.exit(77)
