"""The volumes: a little-endian raw file per dataset in the work directory (the memmap's
source, and with a raw .nhdr beside it the CLI's input), made once and reused."""

import gzip
import os
import re
import shutil
import subprocess
import time

import numpy as np

# NRRD type names (the spellings the tools write) to numpy kinds.
_NRRD_TYPES = {
    "uchar": "u1", "unsigned char": "u1", "uint8": "u1", "uint8_t": "u1",
    "short": "i2", "signed short": "i2", "short int": "i2", "int16": "i2", "int16_t": "i2",
    "ushort": "u2", "unsigned short": "u2", "uint16": "u2", "uint16_t": "u2",
    "float": "f4",
}


def read_nhdr(path):
    """The fields of a detached NRRD header, with the data file as an absolute path."""
    fields = {}
    with open(path) as f:
        for line in f:
            m = re.match(r"([^:#]+):=?\s*(.*)$", line.strip())
            if m:
                fields[m.group(1).strip()] = m.group(2).strip()
    sizes = tuple(int(s) for s in fields["sizes"].split())
    if len(sizes) != 3:
        raise ValueError(f"{path}: not a 3-D volume")
    kind = _NRRD_TYPES[fields["type"]]
    endian = "<" if fields.get("endian", "little") == "little" else ">"
    return {
        "sizes_xyz": sizes,
        "shape": (sizes[2], sizes[1], sizes[0]),
        "dtype": np.dtype(endian + kind) if kind != "u1" else np.dtype(kind),
        "encoding": fields.get("encoding", "raw"),
        "data_file": os.path.join(os.path.dirname(os.path.abspath(path)), fields["data file"]),
    }


def write_nhdr(path, raw_name, shape, dtype):
    names = {"u1": "uchar", "i2": "short", "u2": "ushort", "f4": "float"}
    nz, ny, nx = shape
    with open(path, "w") as f:
        f.write("NRRD0004\n")
        f.write(f"type: {names[np.dtype(dtype).str[1:]]}\ndimension: 3\nsizes: {nx} {ny} {nz}\n")
        f.write("spacings: 1 1 1\nendian: little\nencoding: raw\n")
        f.write(f"data file: {raw_name}\n")


class Dataset:
    """One volume: `raw` (little-endian, x fastest), `nhdr` (a raw NRRD header for the CLI),
    `shape` (z, y, x), `dtype`, `dir` (its work directory), and how it was made."""

    def __init__(self, name, directory, raw, nhdr, shape, dtype, source, prep_seconds):
        self.name, self.dir, self.raw, self.nhdr = name, directory, raw, nhdr
        self.shape, self.dtype = tuple(shape), np.dtype(dtype)
        self.source, self.prep_seconds = source, prep_seconds

    @property
    def nbytes(self):
        return int(np.prod(self.shape)) * self.dtype.itemsize

    def memmap(self):
        return np.memmap(self.raw, dtype=self.dtype, mode="r", shape=self.shape)

    def load(self):
        """The whole volume as an in-memory array (what `wvol.encode` gets from numpy)."""
        return np.fromfile(self.raw, dtype=self.dtype).reshape(self.shape)


def _from_nhdr(name, source, work):
    """A copy of a NRRD volume as little-endian raw in the work directory (gunzipped if
    need be): the shared data stay read-only and untouched."""
    d = os.path.join(work, name)
    os.makedirs(d, exist_ok=True)
    h = read_nhdr(source)
    le = h["dtype"].newbyteorder("<")
    raw, nhdr = os.path.join(d, "volume.raw"), os.path.join(d, "volume.nhdr")
    expect = int(np.prod(h["shape"])) * le.itemsize
    t0 = time.perf_counter()
    if not (os.path.exists(raw) and os.path.getsize(raw) == expect):
        tmp = raw + ".part"
        opener = gzip.open if h["encoding"] in ("gzip", "gz") else open
        if h["encoding"] not in ("raw", "gzip", "gz"):
            raise ValueError(f"{source}: encoding {h['encoding']} is not handled")
        with opener(h["data_file"], "rb") as src, open(tmp, "wb") as dst:
            if h["dtype"] == le:
                shutil.copyfileobj(src, dst, 16 << 20)
            else:
                a = np.frombuffer(src.read(), dtype=h["dtype"]).astype(le)
                a.tofile(dst)
        if os.path.getsize(tmp) != expect:
            raise ValueError(f"{source}: data file holds {os.path.getsize(tmp)} bytes, not {expect}")
        os.replace(tmp, raw)
    write_nhdr(nhdr, "volume.raw", h["shape"], le)
    return Dataset(name, d, raw, nhdr, h["shape"], le, os.path.relpath(source), time.perf_counter() - t0)


def _phantom(name, size, tool, work):
    """`wvol phantom --size N` (the procedural CT head, int16 HU) as .nhdr + raw."""
    d = os.path.join(work, name)
    os.makedirs(d, exist_ok=True)
    nhdr = os.path.join(d, "phantom.nhdr")
    t0 = time.perf_counter()
    ok = False
    if os.path.exists(nhdr):
        h = read_nhdr(nhdr)
        ok = (h["shape"] == (size,) * 3 and h["encoding"] == "raw" and os.path.exists(h["data_file"])
              and os.path.getsize(h["data_file"]) == size ** 3 * h["dtype"].itemsize)
    if not ok:
        subprocess.run([tool, "phantom", "--size", str(size), "-o", nhdr, "-f", "-q"], check=True)
    h = read_nhdr(nhdr)
    if h["encoding"] != "raw" or h["dtype"].byteorder == ">":
        raise ValueError(f"{nhdr}: expected little-endian raw from `wvol phantom`")
    return Dataset(name, d, h["data_file"], nhdr, h["shape"], h["dtype"].newbyteorder("<"),
                   f"`wvol phantom --size {size}`", time.perf_counter() - t0)


def prepare(name, args):
    """The dataset called `name`: a file NAME.nhdr in --data, or 'gen'/'genN', the phantom
    of `wvol phantom` at --size³ (named gen<size>: --size decides, not the N)."""
    if re.fullmatch(r"gen\d*", name):
        return _phantom(f"gen{args.size}", args.size, args.tool, args.work)
    source = os.path.join(args.data, name + ".nhdr")
    if not os.path.exists(source):
        raise FileNotFoundError(f"{source} not found (--data)")
    return _from_nhdr(name, source, args.work)
