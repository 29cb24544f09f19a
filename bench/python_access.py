#!/usr/bin/python3
"""Python access to a compressed volume against the ecosystem's choices, side by side.

For each dataset (vhm_head; gen1024, `wvol phantom --size 1024`): a numpy memmap of the raw
file, wvol (keep 7, v[...] on all cores and on one), h5py with 16³ and 64³ chunks through
hdf5plugin's Zstd (lossless; Blosc-zstd where HDF5 has no Zstd plugin, as on Debian 12) and
zfp (float32, at wvol's RMSE or below), zarr with Blosc-zstd (64³ and 16³ chunks) and zfpy
(the whole array). Times an axial, a coronal and a sagittal
slice and a batch of random 32³ regions, with the page cache warm; then the Python overhead
of v[key] over its C++ part, and wvol.encode from numpy against the CLI. Writes
OUT/python-access.md and OUT/python-access.json (every run's timings).

    PYTHONPATH=build/python WVOL_TOOL=build/cli/wvol /usr/bin/python3 bench/python_access.py

Needs numpy, h5py, hdf5plugin, zarr 2, numcodecs and zfpy (scripts/install-deps.sh pybench).
Work files go to --work, never into the tree.
"""

import argparse
import datetime
import json
import os
import platform
import shlex
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--work", default="/tmp/wvol-pybench", help="scratch directory (default %(default)s)")
    p.add_argument("--repeat", type=int, default=5, help="timed runs per figure (default %(default)s)")
    p.add_argument("--encode-repeat", type=int, default=None, help="encode runs each (default: --repeat)")
    p.add_argument("--regions", type=int, default=1000, help="random 32³ regions per batch (default %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="seed of the region corners (default %(default)s)")
    p.add_argument("--size", type=int, default=1024, help="edge of the generated volume (default %(default)s)")
    p.add_argument("--datasets", default="vhm_head,gen1024",
                   help="comma-separated: NAME (NAME.nhdr in --data) or gen (the phantom at --size³)")
    p.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data"), help="where NAME.nhdr lives")
    p.add_argument("--keep", type=float, default=7.0, help="wvol keep percentage (default %(default)s)")
    p.add_argument("--tool", default=os.environ.get("WVOL_TOOL", os.path.join(ROOT, "build", "cli", "wvol")),
                   help="the wvol CLI (default $WVOL_TOOL or build/cli/wvol)")
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results"), help="results directory")
    p.add_argument("--prep-limit", type=float, default=180.0,
                   help="drop a contender whose file would take longer to make (s, default %(default)s)")
    p.add_argument("--budget", type=float, default=150.0,
                   help="timing seconds per contender before its repeats are cut (default %(default)s)")
    p.add_argument("--skip", default="", help="comma-separated parts to skip: access, overhead, encode")
    a = p.parse_args(argv)
    a.encode_repeat = a.encode_repeat or a.repeat
    a.work = os.path.abspath(a.work)
    a.tool = os.path.abspath(a.tool)
    if os.path.commonpath([a.work, ROOT]) == ROOT:
        p.error("--work must be outside the repository")
    return a


def machine():
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem / 2 ** 30, 1),
            "python": platform.python_version(), "platform": platform.platform()}


def versions():
    import h5py
    import hdf5plugin
    import numcodecs
    import numpy
    import zarr
    import wvol
    return {"numpy": numpy.__version__, "h5py": h5py.__version__, "hdf5": h5py.version.hdf5_version,
            "hdf5plugin": hdf5plugin.version, "zarr": zarr.__version__, "numcodecs": numcodecs.__version__,
            "wvol": wvol.__version__, "wvol_module": os.path.dirname(wvol.__file__)}


def git_head():
    try:
        return subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def main(argv):
    args = parse_args(argv)
    sys.dont_write_bytecode = True  # no __pycache__ in the tree
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from python import contenders, datasets, report, timing

    os.makedirs(args.work, exist_ok=True)
    skip = {s for s in args.skip.split(",") if s}
    t_start = time.perf_counter()
    env = " ".join(f"{k}={shlex.quote(os.environ[k])}" for k in ("PYTHONPATH", "WVOL_TOOL") if k in os.environ)
    run = {"command": (env + " " if env else "") + " ".join(shlex.quote(a) for a in [sys.executable] + sys.argv),
           "date": datetime.datetime.now().isoformat(timespec="seconds"), "tree": git_head(), "machine": machine(),
           "versions": versions(), "load_start": os.getloadavg(), "args": vars(args), "datasets": {}}

    def log(msg):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {msg}", flush=True)

    for name in [n for n in args.datasets.split(",") if n]:
        t0 = time.perf_counter()
        log(f"{name}: preparing")
        ds = datasets.prepare(name, args)
        entries, zfp = contenders.prepare(ds, args, log)
        d = {"shape": ds.shape, "dtype": str(ds.dtype), "raw_bytes": ds.nbytes, "source": ds.source,
             "contenders": [e.as_dict() for e in entries], "zfp_search": zfp,
             "prep_seconds": time.perf_counter() - t0}
        if "access" not in skip:
            log(f"{name}: access")
            d["access"], corners = timing.access(ds, entries, args, log)
            d["regions"] = {"n": args.regions, "edge": timing.EDGE, "seed": args.seed,
                            "corners_zyx": corners.tolist()}
        wvol_entry = next(e for e in entries if e.kind == "wvol")
        if "overhead" not in skip:
            log(f"{name}: overhead")
            d["overhead"] = timing.overhead(ds, wvol_entry, args, log)
        if "encode" not in skip:
            log(f"{name}: encode")
            d["encode"] = timing.encode(ds, args, log)
        d["seconds"] = time.perf_counter() - t0
        run["datasets"][ds.name] = d
    run["load_end"] = os.getloadavg()
    run["seconds"] = time.perf_counter() - t_start
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "python-access.json"), "w") as f:
        json.dump(run, f, indent=1)
    with open(os.path.join(args.out, "python-access.md"), "w") as f:
        f.write(report.markdown(run))
    log(f"wrote {os.path.join(args.out, 'python-access.md')} and .json")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
