"""bench/results/python-access.md from the run's record."""

OPS = [("axial", "axial ms"), ("coronal", "coronal ms"), ("sagittal", "sagittal ms"), ("regions", "regions ms")]


def _ms(s):
    return "" if s is None else f"{s * 1e3:.3f}" if s < 0.01 else f"{s * 1e3:.2f}" if s < 1 else f"{s * 1e3:.0f}"


def _x(a, b):
    return f"{a / b:.2f}×" if a and b else ""


def _g(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _mb(n):
    return f"{n / 1e6:.2f}"


def _access(d, lines):
    acc = d["access"]
    entries = {e["id"]: e for e in d["contenders"]}
    raw = d["raw_bytes"]
    n = d["regions"]["n"]
    head = ["contender", "size MB", "ratio", "RMSE", "max err"] + [h if o != "regions" else f"{n}×32³ ms"
                                                                  for o, h in OPS] + ["runs"]
    lines += ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for rid, r in acc.items():
        e = entries[r["entry"]]
        cells = [r["label"], _mb(e["bytes"]), f"{raw / e['bytes']:.2f}", f"{e['rmse']:.3f}", f"{e['max_abs_error']:g}"]
        cells += [_ms(r["median"][o]) for o, _ in OPS] + [str(r["runs"])]
        if e["kind"] == "wvol":
            cells[0] = f"**{cells[0]}**"
        lines.append("| " + " | ".join(cells) + " |")
    for e in d["contenders"]:
        if e.get("dropped"):
            lines.append(f"| {e['label']} | | | | | dropped | | | | |")
    mm = acc["memmap"]["median"]
    lines += ["", "Each time against the memmap's (× the raw file's time):", "",
              "| contender | " + " | ".join(h.replace(" ms", "") if o != "regions" else f"{n}×32³" for o, h in OPS) + " |",
              "|---|" + "---:|" * len(OPS)]
    for rid, r in acc.items():
        if rid != "memmap":
            lines.append(f"| {r['label']} | " + " | ".join(_x(r["median"][o], mm[o]) for o, _ in OPS) + " |")
    peers = {rid: r for rid, r in acc.items() if entries[r["entry"]]["kind"] not in ("memmap", "wvol")}
    lines += ["", "wvol against the fastest compressed peer at equal or better RMSE (its time / wvol's; > 1: wvol faster):",
              "", "| wvol | " + " | ".join(h.replace(" ms", "") if o != "regions" else f"{n}×32³" for o, h in OPS) + " |",
              "|---|" + "---:|" * len(OPS)]
    target = entries["wvol"]["rmse"]
    for rid, r in acc.items():
        if entries[r["entry"]]["kind"] != "wvol":
            continue
        cells = []
        for o, _ in OPS:
            fair = [(p["median"][o], p["label"]) for p in peers.values() if entries[p["entry"]]["rmse"] <= target]
            best, who = min(fair)
            cells.append(f"{best / r['median'][o]:.2f} ({who})")
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    lines.append("")


def _overhead(d, lines):
    lines += ["| key | threads | calls per run | Python `v[key]` µs | C++ part µs | **overhead µs** | "
              "a fresh numpy array of the result µs | means: Python µs | means: C++ µs | means: overhead µs |",
              "|---|---:|" + "---:|" * 8]
    for r in d["overhead"]:
        lines.append(f"| {r['key']} | {r['threads'] or 'all'} | {r['calls']} | {r['python_median_us']:.2f} | "
                     f"{r['cpp_median_us']:.2f} | **{r['overhead_us']:.2f}** | {r['fresh_array_us']:.2f} | "
                     f"{r['python_mean_us']:.2f} | {r['cpp_mean_us']:.2f} | {r['overhead_mean_us']:.2f} |")
    lines.append("")


def _encode(d, lines):
    e, m = d["encode"], d["encode"]["median"]
    lines += ["| | wall s | encoder s | file read s |", "|---|---:|---:|---:|",
              f"| `wvol.encode(array, path, keep=7)` | {m['python_wall']:.3f} | {m['python_seconds']:.3f} | |",
              f"| `{e['command']}` | {m['cli_wall']:.3f} | {m['cli_seconds']:.3f} | {m['cli_read_seconds']:.3f} |",
              f"| Python / CLI | **{e['wall_ratio']:.3f}** | **{e['encoder_ratio']:.3f}** | |", "",
              f"{len(e['runs']['python_wall'])} runs each, alternating which goes first; the two files are "
              f"{'byte-identical' if e['same_bytes'] else 'NOT identical'} ({e['bytes']:,} bytes).", ""]


def markdown(run):
    m = run["machine"]
    lines = ["# Python access: wvol against the ecosystem's choices", "",
             f"Command: `{run['command']}`", "",
             f"Date {run['date']}, tree {run['tree']}; {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, "
             f"Python {m['python']}; load average {run['load_start'][0]:.2f} at the start, "
             f"{run['load_end'][0]:.2f} at the end; {run['seconds']:.0f} s in all.",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in run["versions"].items() if k != "wvol_module") + ".", "",
             "Times are medians over the runs, the contenders in turn within each run (round-robin, the start "
             "rotating), with the OS page cache warm (every file read once before timing) and each contender "
             "opened once beforehand (open not timed). Every contender returns a numpy array of the original "
             "dtype: the memmap a copy (`np.array(mm[key])`), h5py `ds[key]`, zarr `z[key]`, the float32 ones "
             "rounded back. zfpy has no random access: its figure is the whole-array decompression (timed once "
             "per run) plus the indexing. The peers run on one thread (Blosc's threads off); wvol on all cores "
             "(threads=0) and on one. Slices: z, y and x at the middle, one call per run; regions: one batch "
             "of random 32³ boxes (fixed seed, the same for everyone), its total time. RMSE and max error "
             "are against the original over the whole volume, from a full decode.", ""]
    for name, d in run["datasets"].items():
        nz, ny, nx = d["shape"]
        lines += [f"## {name}: {nx}×{ny}×{nz} {d['dtype']}, {d['raw_bytes'] / 1e6:.2f} MB raw ({d['source']})", ""]
        if "access" in d:
            lines += ["### Slices and regions", ""]
            _access(d, lines)
        z = d["zfp_search"]
        tries = ", ".join(f"{t['tolerance']:g} → {t['rmse']:.3f}" for t in z["trials"])
        lines += [f"zfp tolerance {z['tolerance']:g} (tolerance → RMSE tried: {tries}; zfp takes the power of "
                  "two at or below the tolerance, so this is the closest at or under wvol's RMSE).", ""]
        notes = []
        for e in d["contenders"]:
            if e.get("dropped"):
                notes.append(f"{e['label']}: {e['dropped']}.")
            elif e["kind"] == "memmap":
                notes.append(f"raw file ({d['source']}): ready in {e['prep_seconds']:.1f} s.")
            elif e["prep_seconds"] is not None:
                extra = "; ".join(e.get("notes") or [])
                notes.append(f"{e['label']}: made in {e['prep_seconds']:.1f} s"
                             + (f" ({', '.join(f'{k} {_g(v)}' for k, v in e['params'].items())})" if e["params"] else "")
                             + (f"; {extra}" if extra else "") + ".")
        if "access" in d:
            for rid, r in d["access"].items():
                if r["runs"] < run["args"]["repeat"]:
                    notes.append(f"{r['label']}: {r['runs']} runs, not {run['args']['repeat']} (one run takes "
                                 f"about {r['estimate_seconds']:.0f} s; --budget {run['args']['budget']:g} s).")
        lines += ["Preparation (cached in the work directory; times are those of the run that made them):", ""]
        lines += [f"- {n}" for n in notes] + [""]
        if "overhead" in d:
            lines += ["### Python overhead of `v[key]`", "",
                      "Each call timed on its own: `v[key]` from Python (less the cost of reading the clock, "
                      f"{d['overhead'][0]['clock_ns']:.0f} ns) against `wvol._wvol._time_selection(v, key, n)`, the "
                      "same parse and decode timed inside C++ with its output allocated once, the two taking turns "
                      "every 10 calls. Per run the median call (and the mean), then the median over the runs. "
                      "*A fresh numpy "
                      "array*: `np.empty(shape).fill(0)` less `.fill(0)` of one already touched, the page faults "
                      "a new result pays and the C++ side's reused buffer does not.", ""]
            _overhead(d, lines)
        if "encode" in d:
            lines += ["### `wvol.encode` from numpy against the CLI", ""]
            _encode(d, lines)
    return "\n".join(lines) + "\n"
