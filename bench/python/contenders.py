"""The contenders: each one's file in the work directory (made once, kept while its spec
holds: the manifest records spec, size, RMSE and preparation time), and a reader that
answers `read(key)` with a numpy array of the original dtype."""

import json
import math
import os
import shutil
import time

import numpy as np

import h5py
import hdf5plugin
import numcodecs
import zarr
import zfpy
from numcodecs import blosc

import wvol

# The CLI's default placement seen from numpy's (z, y, x) axes: array axis z is the patient's
# S, x is L. wvol.encode's own default (the identity) maps array axis z onto L, a reflection
# with 96 bytes of geometry; this benchmark passes the CLI's, so both write the same bytes.
CLI_DIRECTION = np.fliplr(np.eye(3))

ZSTD_LEVEL = 3  # hdf5plugin.Zstd's default
# Byte shuffle: on vhm_head's 64³ chunks it gave smaller files and faster decoding than
# bit shuffle (and no shuffle) at clevels 1, 3 and 5; level 3 the smallest of the fast ones.
BLOSC = dict(cname="zstd", clevel=3, shuffle=blosc.SHUFFLE)
H5_ZSTD, H5_BLOSC, H5_ZFP = 32015, 32001, 32013  # HDF5's registered filter ids


def h5_lossless():
    """hdf5plugin's Zstd filter where its plugin is installed; else Blosc's with zstd inside
    (Debian 12 packages no HDF5 Zstd plugin, only Blosc's and zfp's), with a note."""
    if h5py.h5z.filter_avail(H5_ZSTD):
        return "Zstd", hdf5plugin.Zstd(clevel=ZSTD_LEVEL), f"hdf5plugin.Zstd(clevel={ZSTD_LEVEL})", []
    if not h5py.h5z.filter_avail(H5_BLOSC):
        return "Zstd", None, None, []
    shuffle = {blosc.SHUFFLE: "SHUFFLE", blosc.BITSHUFFLE: "BITSHUFFLE", blosc.NOSHUFFLE: "NOSHUFFLE"}[BLOSC["shuffle"]]
    f = hdf5plugin.Blosc(cname=BLOSC["cname"], clevel=BLOSC["clevel"], shuffle=getattr(hdf5plugin.Blosc, shuffle))
    return ("Blosc-zstd", f, f"hdf5plugin.Blosc(cname='zstd', clevel={BLOSC['clevel']}, shuffle={shuffle})",
            ["HDF5's Zstd filter (32015) has no plugin here (Debian 12 ships none): zstd through the Blosc filter"])
SLAB_VOXELS = 1 << 24  # preparation and error passes go by z-slabs of about this many voxels


class Dropped(Exception):
    """A preparation that would run past the limit; the message says how far it got."""


class Entry:
    """A contender: `id`, `label`, `kind` (memmap, wvol, h5, zarr, zfpy), `path`, and the
    facts of its file (bytes, RMSE and max error against the original, preparation time,
    parameters, notes); `dropped` says why a contender was left out."""

    FIELDS = ("id", "label", "kind", "path", "spec", "bytes", "rmse", "max_abs_error", "prep_seconds",
              "params", "notes", "dropped")

    def __init__(self, **kw):
        for f in self.FIELDS:
            setattr(self, f, kw.get(f))
        self.notes = self.notes or []
        self.params = self.params or {}

    def as_dict(self):
        return {f: getattr(self, f) for f in self.FIELDS}


def _size_of(path):
    if os.path.isdir(path):
        return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs)
    return os.path.getsize(path)


def _slabs(ds, align=1):
    nz, ny, nx = ds.shape
    step = max(align, (SLAB_VOXELS // (ny * nx)) // align * align)
    return [(z, min(nz, z + step)) for z in range(0, nz, step)]


def error_of(ds, decoded_slab, align=1):
    """RMSE and max abs error of a contender's decoded volume against the original, slab by
    slab (decoded_slab(z0, z1) -> array of the original dtype)."""
    orig = ds.memmap()
    sq, worst = 0.0, 0.0
    for z0, z1 in _slabs(ds, align):
        d = decoded_slab(z0, z1).astype(np.float64)
        d -= orig[z0:z1]
        sq += float(np.dot(d.ravel(), d.ravel()))
        worst = max(worst, float(np.abs(d).max()))
    return math.sqrt(sq / np.prod(ds.shape)), worst


def to_dtype(x, dtype):
    """A float decode as the original integer type: rounded to nearest, then cast."""
    if x.dtype == dtype:
        return x
    np.rint(x, out=x)
    return x.astype(dtype)


class Builder:
    """Makes one contender's file: progress(fraction) raises Dropped when the projected
    preparation time passes `limit` seconds."""

    def __init__(self, limit):
        self.limit, self.t0 = limit, time.perf_counter()

    def progress(self, fraction):
        spent = time.perf_counter() - self.t0
        if self.limit and fraction > 0 and (spent > 10 or fraction >= 0.05):
            projected = spent / fraction
            if projected > self.limit:
                raise Dropped(f"dropped: {fraction:.0%} written in {spent:.0f} s, projected "
                              f"{projected:.0f} s > the {self.limit:.0f} s limit")


def _h5_write(ds, path, chunk, lossy_tol, builder):
    filt = hdf5plugin.Zfp(accuracy=lossy_tol) if lossy_tol else h5_lossless()[1]
    dtype = np.float32 if lossy_tol else ds.dtype
    orig = ds.memmap()
    with h5py.File(path, "w") as f:
        d = f.create_dataset("v", shape=ds.shape, dtype=dtype, chunks=(chunk,) * 3, **filt)
        slabs = _slabs(ds, chunk)
        for n, (z0, z1) in enumerate(slabs):
            d[z0:z1] = orig[z0:z1].astype(dtype)
            builder.progress((n + 1) / len(slabs))


def _zarr_write(ds, path, chunk, builder):
    store = zarr.DirectoryStore(path)
    z = zarr.open_array(store=store, mode="w", shape=ds.shape, chunks=(chunk,) * 3, dtype=ds.dtype,
                        compressor=numcodecs.Blosc(**BLOSC))
    orig = ds.memmap()
    slabs = _slabs(ds, chunk)
    for n, (z0, z1) in enumerate(slabs):
        z[z0:z1] = orig[z0:z1]
        builder.progress((n + 1) / len(slabs))


class Manifest:
    """work/<dataset>/manifest.json: the entries and the zfp tolerance search."""

    def __init__(self, ds):
        self.path = os.path.join(ds.dir, "manifest.json")
        try:
            with open(self.path) as f:
                self.data = json.load(f)
        except (OSError, ValueError):
            self.data = {}

    def get(self, key, spec):
        e = self.data.get(key)
        if not e or e.get("spec") != spec:
            return None
        if not e.get("dropped") and not os.path.exists(e["path"]):
            return None
        return e

    def put(self, key, value):
        self.data[key] = value
        tmp = self.path + ".part"
        with open(tmp, "w") as f:
            json.dump(self.data, f, indent=1)
        os.replace(tmp, self.path)


def _remove(path):
    if os.path.isdir(path):
        shutil.rmtree(path)
    elif os.path.exists(path):
        os.remove(path)


def _build(manifest, key, spec, label, kind, path, make, limit, log):
    """The entry for `key`, from the manifest when its spec matches, else made now: make(builder)
    writes `path` (through a .part name) and returns (rmse, max_abs_error, params, notes)."""
    e = manifest.get(key, spec)
    if e:
        return Entry(**e)
    part = path + ".part"
    _remove(part)
    _remove(path)
    builder = Builder(limit)
    log(f"  preparing {label} ...")
    try:
        rmse, worst, params, notes = make(part, builder)
    except Dropped as d:
        _remove(part)
        e = Entry(id=key, label=label, kind=kind, path=path, spec=spec, dropped=str(d),
                  prep_seconds=time.perf_counter() - builder.t0)
        log(f"  {label}: {d}")
        manifest.put(key, e.as_dict())
        return e
    os.replace(part, path)
    e = Entry(id=key, label=label, kind=kind, path=path, spec=spec, bytes=_size_of(path), rmse=rmse,
              max_abs_error=worst, prep_seconds=time.perf_counter() - builder.t0, params=params, notes=notes)
    log(f"  {label}: {e.bytes:,} bytes, RMSE {rmse:.4f}, {e.prep_seconds:.1f} s")
    manifest.put(key, e.as_dict())
    return e


def _zfp_search(ds, manifest, target, args, log):
    """The tolerance for zfp's fixed-accuracy mode on the float32 copy: the largest whose RMSE
    (after rounding to the original type) is <= wvol's. zfp uses 2^floor(log2 tol), so the
    search runs over powers of two; each try compresses the whole array with zfpy, and the
    stream of the chosen one is the zfpy contender's file."""
    path = os.path.join(ds.dir, "zfpy.zfp")
    spec = f"target={target!r}"
    found = manifest.get("zfp_search", spec)
    if found and os.path.exists(path):
        return found
    log("  zfp tolerance search (zfpy, whole array) ...")
    t0 = time.perf_counter()
    orig = ds.memmap()
    trials = {}

    def trial(k):
        a = np.asarray(orig, dtype=np.float32)
        t = time.perf_counter()
        buf = zfpy.compress_numpy(a, tolerance=float(2.0 ** k))
        seconds = time.perf_counter() - t
        del a
        dec = [zfpy.decompress_numpy(buf)]
        rmse, worst = error_of(ds, lambda z0, z1: to_dtype(dec[0][z0:z1].copy(), ds.dtype))
        dec.clear()
        trials[k] = {"tolerance": 2.0 ** k, "rmse": rmse, "max_abs_error": worst, "bytes": len(buf),
                     "compress_seconds": seconds}
        log(f"    tolerance 2^{k}: RMSE {rmse:.4f}, {len(buf):,} bytes")
        return buf

    k = max(0, int(math.floor(math.log2(max(target, 1e-6) * 40))))
    best = None
    while True:  # up while the RMSE stays within the target, down while it does not
        buf = trial(k)
        if trials[k]["rmse"] <= target:
            best = (k, buf)
            if k + 1 in trials:
                break
            k += 1
        else:
            if best or k - 1 < -30:
                break
            k -= 1
    del buf
    k, stream = best
    with open(path + ".part", "wb") as f:
        f.write(stream)
    os.replace(path + ".part", path)
    found = {"spec": spec, "path": path, "exponent": k, "tolerance": 2.0 ** k,
             "trials": [trials[j] for j in sorted(trials)], "seconds": time.perf_counter() - t0,
             "rmse": trials[k]["rmse"], "max_abs_error": trials[k]["max_abs_error"],
             "compress_seconds": trials[k]["compress_seconds"]}
    manifest.put("zfp_search", found)
    return found


def prepare(ds, args, log):
    """Every contender's entry for dataset `ds`, wvol first (its RMSE is the target)."""
    m = Manifest(ds)
    limit = args.prep_limit
    ver = f"wvol {wvol.__version__} format {wvol.format_version}"
    entries = [Entry(id="memmap", label="numpy memmap (raw)", kind="memmap", path=ds.raw, spec="raw",
                     bytes=ds.nbytes, rmse=0.0, max_abs_error=0.0, prep_seconds=ds.prep_seconds,
                     notes=[f"from {ds.source}"])]

    def make_wvol(part, builder):
        st = wvol.encode(ds.load(), part, keep=args.keep, direction=CLI_DIRECTION)
        v = wvol.open(part)
        rmse, worst = error_of(ds, lambda z0, z1: v[z0:z1])
        notes = [] if abs(rmse - st["rmse"]) <= 1e-9 * max(1.0, rmse) else [
            f"decoded RMSE {rmse} differs from the encoder's {st['rmse']}"]
        return rmse, worst, {"keep": args.keep, "encode_seconds": st["seconds"], "encoder_rmse": st["rmse"]}, notes

    w = _build(m, "wvol", f"keep={args.keep} {ver}", f"wvol keep {args.keep:g}", "wvol",
               os.path.join(ds.dir, f"keep{args.keep:g}.wvol"), make_wvol, 0, log)
    entries.append(w)
    target = w.rmse

    name, filt, call, notes = h5_lossless()
    if filt is None:
        entries += [Entry(id=f"h5-zstd-{c}", label=f"h5py Zstd {c}³", kind="h5", dropped="no HDF5 Zstd or Blosc "
                          "plugin (Debian: hdf5-filter-plugin-blosc-serial)") for c in (16, 64)]
    for chunk in (16, 64) if filt is not None else ():
        def make(part, builder, chunk=chunk):
            _h5_write(ds, part, chunk, None, builder)
            return 0.0, 0.0, {"chunks": chunk, "filter": call}, notes
        entries.append(_build(m, f"h5-zstd-{chunk}", f"{call} chunk {chunk}", f"h5py {name} {chunk}³", "h5",
                              os.path.join(ds.dir, f"zstd{chunk}.h5"), make, limit, log))

    z = _zfp_search(ds, m, target, args, log)
    tol = z["tolerance"]
    for chunk in (16, 64) if h5py.h5z.filter_avail(H5_ZFP) else ():
        def make(part, builder, chunk=chunk):
            _h5_write(ds, part, chunk, tol, builder)
            with h5py.File(part, "r") as f:
                d = f["v"]
                rmse, worst = error_of(ds, lambda z0, z1: to_dtype(d[z0:z1], ds.dtype), chunk)
            return rmse, worst, {"chunks": chunk, "filter": f"hdf5plugin.Zfp(accuracy={tol:g})",
                                 "tolerance": tol}, ["float32 (H5Z-ZFP takes no int16); read back rounded"]
        entries.append(_build(m, f"h5-zfp-{chunk}", f"zfp tol {tol!r} chunk {chunk}", f"h5py zfp {chunk}³",
                              "h5", os.path.join(ds.dir, f"zfp{chunk}.h5"), make, limit, log))

    if not h5py.h5z.filter_avail(H5_ZFP):
        entries += [Entry(id=f"h5-zfp-{c}", label=f"h5py zfp {c}³", kind="h5", dropped="no H5Z-ZFP plugin "
                          "(Debian: hdf5-filter-plugin-zfp-serial)") for c in (16, 64)]
    for chunk in (64, 16):
        def make(part, builder, chunk=chunk):
            _zarr_write(ds, part, chunk, builder)
            return 0.0, 0.0, {"chunks": chunk, "compressor": f"numcodecs.Blosc({BLOSC})"}, []
        entries.append(_build(m, f"zarr-{chunk}", f"blosc {sorted(BLOSC.items())} chunk {chunk}",
                              f"zarr Blosc-zstd {chunk}³", "zarr", os.path.join(ds.dir, f"blosc{chunk}.zarr"),
                              make, limit, log))

    entries.append(Entry(id="zfpy", label="zfpy (whole array)", kind="zfpy", path=z["path"],
                         spec=f"tol {tol!r}", bytes=os.path.getsize(z["path"]), rmse=z["rmse"],
                         max_abs_error=z["max_abs_error"], prep_seconds=z["seconds"],
                         params={"tolerance": tol, "compress_seconds": z["compress_seconds"]},
                         notes=[f"float32; read back rounded; made by the tolerance search ({len(z['trials'])} "
                                "tries of compress, decompress and error)"]))
    return entries, z


class Reader:
    """Opens a contender for timing. read(key) -> array of the original dtype. A `whole`
    reader (zfpy) must decompress() first and release() after."""

    whole = False

    def __init__(self, entry, ds, threads=None):
        self.entry, self.ds, self.threads = entry, ds, threads
        self.id = entry.id if threads is None else f"{entry.id}-{threads}t"
        self.label = (entry.label if threads is None else f"{entry.label}, 1 thread" if threads == 1 else
                      f"{entry.label}, all cores ({threads or os.cpu_count()} threads)")

    def open(self):
        e, ds = self.entry, self.ds
        if e.kind == "memmap":
            mm = ds.memmap()
            self.read = lambda key: np.array(mm[key])
        elif e.kind == "wvol":
            v = wvol.open(e.path, threads=self.threads)
            self.volume = v
            self.read = lambda key: v[key]
        elif e.kind == "h5":
            self.file = h5py.File(e.path, "r")
            d = self.file["v"]
            self.read = lambda key: to_dtype(d[key], ds.dtype)
        elif e.kind == "zarr":
            za = zarr.open_array(store=zarr.DirectoryStore(e.path), mode="r")
            self.read = lambda key: za[key]
        elif e.kind == "zfpy":
            self.whole = True
            with open(e.path, "rb") as f:
                self.stream = f.read()
            self.array = None
            self.read = lambda key: to_dtype(self.array[key].copy(), ds.dtype)
        return self

    def decompress(self):
        self.array = zfpy.decompress_numpy(self.stream)

    def release(self):
        self.array = None

    def close(self):
        if getattr(self, "file", None) is not None:
            self.file.close()
        self.volume = self.array = self.stream = None
