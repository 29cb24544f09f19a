"""ctest's entry to the pytest suite: `run.py api` (generated volumes) or `run.py data`
(vhm_head, from the fixture). Exits 77, saying why, when pytest or the data is missing,
so a skip never reads as a pass; pytest's own code otherwise (5 when nothing was collected)."""
import os
import sys

part = sys.argv[1] if len(sys.argv) > 1 else "api"
try:
    import pytest
except ImportError:
    print("python tests: pytest is not installed (apt-get install python3-pytest): skipped")
    sys.exit(77)
if part == "data":
    path = os.environ.get("WVOL_VHM_HEAD_WVOL", "")
    if not os.path.isfile(path):
        print(f"python tests: {path or 'WVOL_VHM_HEAD_WVOL'} not found (needs ../shared/data/vhm_head.nhdr): skipped")
        sys.exit(77)
here = os.path.dirname(os.path.abspath(__file__))
marker = "data" if part == "data" else "not data"
sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", "-m", marker, here]))
