"""The measurements: slices and random regions per contender (interleaved round-robin), the
Python overhead of v[key] over its C++ part, and wvol.encode against the CLI."""

import filecmp
import json
import math
import os
import statistics
import subprocess
import time

import numpy as np
from numcodecs import blosc

import wvol

from .contenders import CLI_DIRECTION, Reader

EDGE = 32  # the random regions' edge
BLOCK = 10  # overhead: calls per turn of each side


def warm(entries):
    """Reads every contender's files once, so the timings see a warm page cache."""
    for e in entries:
        if e.dropped:
            continue
        paths = [e.path] if os.path.isfile(e.path) else [os.path.join(d, f) for d, _, fs in os.walk(e.path) for f in fs]
        for p in paths:
            with open(p, "rb", buffering=0) as f:
                while f.read(16 << 20):
                    pass


def make_ops(ds, n_regions, seed):
    nz, ny, nx = ds.shape
    rng = np.random.default_rng(seed)
    corners = np.stack([rng.integers(0, n - EDGE + 1, n_regions) for n in (nz, ny, nx)], axis=1)
    regions = [tuple(slice(int(c), int(c) + EDGE) for c in row) for row in corners]
    ops = [("axial", (nz // 2,)), ("coronal", (slice(None), ny // 2)),
           ("sagittal", (slice(None), slice(None), nx // 2)), ("regions", regions)]
    return ops, corners


def _timed(read, op, key):
    if op == "regions":
        t0 = time.perf_counter()
        for k in key:
            read(k)
        return time.perf_counter() - t0
    t0 = time.perf_counter()
    read(key)
    return time.perf_counter() - t0


def _check(reader, reference, ops):
    """Shape and dtype of each slice against the memmap's; lossless contenders must be equal,
    lossy ones give their slice's RMSE."""
    out = {}
    for op, key in ops[:3]:
        got, want = reader.read(key), reference[op]
        if got.shape != want.shape or got.dtype != want.dtype:
            raise AssertionError(f"{reader.label} {op}: {got.shape} {got.dtype}, expected {want.shape} {want.dtype}")
        d = got.astype(np.float64) - want
        rmse = math.sqrt(float(np.mean(d * d)))
        if reader.entry.rmse == 0 and rmse != 0:
            raise AssertionError(f"{reader.label} {op}: lossless contender differs from the raw file")
        out[op] = rmse
    return out


def access(ds, entries, args, log):
    """Every op of every contender, `args.repeat` times, the contenders in turn within each
    repeat (the start rotating). Returns the per-reader record and the region corners."""
    blosc.use_threads = False  # the peers on one thread: Blosc would otherwise use both cores
    ops, corners = make_ops(ds, args.regions, args.seed)
    readers = []
    for e in entries:
        if e.dropped:
            continue
        if e.kind == "wvol":
            readers += [Reader(e, ds, threads=0), Reader(e, ds, threads=1)]
        else:
            readers.append(Reader(e, ds))
    warm(entries)
    mm = ds.memmap()
    reference = {op: np.array(mm[key]) for op, key in ops[:3]}
    record = {}
    for r in readers:
        t0 = time.perf_counter()
        r.open()
        opened = time.perf_counter() - t0
        rec = {"label": r.label, "entry": r.entry.id, "threads": r.threads, "open_seconds": opened,
               "times": {op: [] for op, _ in ops}}
        if r.whole:
            t0 = time.perf_counter()
            r.decompress()
            rec["first_decompress_seconds"] = time.perf_counter() - t0
            rec["decompress"], rec["index"] = [], {op: [] for op, _ in ops}
        rec["slice_rmse"] = _check(r, reference, ops)
        # Warm-up (untimed in the results): the slices once, a few regions; from these an
        # estimate of one repeat, which caps the repeats of a contender too slow for the budget.
        est = sum(_timed(r.read, op, key) for op, key in ops[:3])
        few = ops[3][1][:20]
        est += _timed(r.read, "regions", few) * len(ops[3][1]) / max(1, len(few))
        est += rec.get("first_decompress_seconds", 0)
        rec["estimate_seconds"] = est
        rec["runs"] = args.repeat if est * args.repeat <= args.budget else max(2, int(args.budget // est))
        if r.whole:
            r.release()
        record[r.id] = rec
        log(f"  {r.label}: open {opened * 1e3:.1f} ms, one repeat ~{est:.2f} s, {rec['runs']} runs")
    for rep in range(args.repeat):
        order = readers[rep % len(readers):] + readers[:rep % len(readers)]
        for r in order:
            rec = record[r.id]
            if rep >= rec["runs"]:
                continue
            if r.whole:
                t0 = time.perf_counter()
                r.decompress()
                dec = time.perf_counter() - t0
                rec["decompress"].append(dec)
            for op, key in ops:
                t = _timed(r.read, op, key)
                if r.whole:
                    rec["index"][op].append(t)
                    t += dec
                rec["times"][op].append(t)
            if r.whole:
                r.release()
        log(f"  repeat {rep + 1}/{args.repeat} done (load {os.getloadavg()[0]:.2f})")
    for r in readers:
        rec = record[r.id]
        rec["median"] = {op: statistics.median(ts) for op, ts in rec["times"].items()}
        r.close()
    return record, corners


def _py_calls(v, key, n):
    """n calls of v[key], each timed (ns)."""
    clock, out = time.perf_counter_ns, []
    for _ in range(n):
        t0 = clock()
        v[key]
        out.append(clock() - t0)
    return out


def _clock_cost(n=20000):
    clock, out = time.perf_counter_ns, []
    for _ in range(n):
        t0 = clock()
        out.append(clock() - t0)
    return statistics.median(out)


def _fresh_array_cost(shape, dtype, n=200):
    """What a new numpy array of `shape` costs over writing into one already touched: the
    page faults every fresh result pays (the C++ side writes into one buffer all along)."""
    if not shape:
        return 0.0
    clock, fresh, reuse = time.perf_counter_ns, [], []
    kept = np.empty(shape, dtype)
    kept.fill(1)
    for _ in range(n):
        t0 = clock()
        a = np.empty(shape, dtype)
        a.fill(0)
        fresh.append(clock() - t0)
        del a
        t0 = clock()
        kept.fill(0)
        reuse.append(clock() - t0)
    return (statistics.median(fresh) - statistics.median(reuse)) * 1e-3


def overhead(ds, entry, args, log):
    """Python v[key] per call against the C++ side of the same read (_time_selection: the same
    parse and decode timed inside C++, its output allocated once). Each call is timed on its
    own, the two sides taking turns every BLOCK calls (so drift in the machine's speed hits
    both); per run the median call (the Python one less the cost of reading the clock) and
    the mean; medians over the runs."""
    v = wvol.open(entry.path)
    nz, ny, nx = ds.shape
    c = (nz // 2, ny // 2, nx // 2)
    keys = [("voxel (k, j, i)", c), ("region 32³", tuple(slice(i - EDGE // 2, i + EDGE // 2) for i in c)),
            ("axial slice", (c[0],))]
    clock = _clock_cost()
    rows = []
    for threads in (1, 0):
        v.threads = threads
        for name, key in keys:
            one = min(_py_calls(v, key, 3)) * 1e-9
            n = int(min(20000, max(20, 0.2 / max(one, 1e-7))))
            py, py_mean, cpp, cpp_mean = [], [], [], []
            block = min(n, BLOCK)
            for rep in range(args.repeat):
                t, s = [], []
                for b in range(n // block):  # blocks of calls, the two sides taking turns
                    for side in ("py", "cpp") if (rep + b) % 2 else ("cpp", "py"):
                        if side == "py":
                            t += [(x - clock) * 1e-9 for x in _py_calls(v, key, block)]
                        else:
                            s += wvol._wvol._time_selection(v, key, block)
                py.append(statistics.median(t))
                py_mean.append(sum(t) / len(t))
                cpp.append(statistics.median(s))
                cpp_mean.append(sum(s) / len(s))
            row = {"key": name, "index": repr(key), "threads": threads, "calls": n, "clock_ns": clock,
                   "fresh_array_us": _fresh_array_cost(np.shape(v[key]), v.dtype),
                   "python_median": py, "python_mean": py_mean, "cpp_median": cpp, "cpp_mean": cpp_mean}
            for k in ("python_median", "python_mean", "cpp_median", "cpp_mean"):
                row[k + "_us"] = statistics.median(row[k]) * 1e6
            row["overhead_us"] = row["python_median_us"] - row["cpp_median_us"]
            row["overhead_mean_us"] = row["python_mean_us"] - row["cpp_mean_us"]
            rows.append(row)
            log(f"  overhead {name}, threads {threads}: {row['python_median_us']:.2f} - {row['cpp_median_us']:.2f}"
                f" = {row['overhead_us']:.2f} µs (means: {row['overhead_mean_us']:.2f}; {n} calls)")
    return rows


def encode(ds, args, log):
    """wvol.encode(array) from memory against `wvol encode` on the raw file, alternating which
    goes first; wall time of each, and the encoder's own seconds each reports."""
    a = ds.load()
    out_py, out_cli = os.path.join(ds.dir, "encode-py.wvol"), os.path.join(ds.dir, "encode-cli.wvol")
    runs = {"python_wall": [], "python_seconds": [], "cli_wall": [], "cli_seconds": [], "cli_read_seconds": []}
    cmd = [args.tool, "encode", ds.nhdr, "-o", out_cli, "--keep", f"{args.keep:g}", "-f", "-q", "--json"]
    for rep in range(args.encode_repeat):
        for which in ("py", "cli") if rep % 2 == 0 else ("cli", "py"):
            if which == "py":
                t0 = time.perf_counter()
                st = wvol.encode(a, out_py, keep=args.keep, direction=CLI_DIRECTION, overwrite=True)
                runs["python_wall"].append(time.perf_counter() - t0)
                runs["python_seconds"].append(st["seconds"])
            else:
                t0 = time.perf_counter()
                p = subprocess.run(cmd, check=True, capture_output=True, text=True)
                runs["cli_wall"].append(time.perf_counter() - t0)
                j = json.loads(p.stdout)
                runs["cli_seconds"].append(j["encode_seconds"])
                runs["cli_read_seconds"].append(j["read_seconds"])
        log(f"  encode {rep + 1}/{args.encode_repeat}: python {runs['python_wall'][-1]:.2f} s wall "
            f"({runs['python_seconds'][-1]:.2f} encoder), cli {runs['cli_wall'][-1]:.2f} s wall "
            f"({runs['cli_seconds'][-1]:.2f} encoder)")
    del a
    med = {k: statistics.median(v) for k, v in runs.items()}
    res = {"runs": runs, "median": med, "command": " ".join(cmd), "same_bytes": filecmp.cmp(out_py, out_cli, shallow=False),
           "bytes": os.path.getsize(out_py), "wall_ratio": med["python_wall"] / med["cli_wall"],
           "encoder_ratio": med["python_seconds"] / med["cli_seconds"]}
    for p in (out_py, out_cli):
        os.remove(p)
    return res
