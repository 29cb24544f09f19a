"""What the interop scripts share: collecting failures, running a wvol tool, and NRRD files
read and written by numpy alone (independent of wvol and of the reader under test)."""
import gzip
import os
import subprocess
import sys

import numpy as np

NRRD_TYPES = {"short": "<i2", "unsigned short": "<u2", "ushort": "<u2", "uchar": "u1", "unsigned char": "u1",
              "float": "<f4"}


class Failures:
    """The cases that failed, printed as they happen; summary() gives the exit code."""

    def __init__(self, name):
        self.name, self.messages = name, []

    def __call__(self, message):
        self.messages.append(message)
        print("FAIL: " + message)

    def summary(self):
        if self.messages:
            print(f"interop {self.name}: {len(self.messages)} failure(s)")
            return 1
        print(f"interop {self.name}: all cases passed")
        return 0


def script_context(name, argv):
    """(TOOLDIR, DATADIR, fail, run) of an interop script called as NAME.py TOOLDIR DATADIR."""
    tools, data = argv[1], argv[2]
    return tools, data, Failures(name), lambda *args: run_tool(tools, *args)


def data_files(name, data, *names):
    """The paths of `names` in DATADIR; exits 77 (a skip, saying which) when one is missing."""
    paths = [os.path.join(data, n) for n in names]
    for p in paths:
        if not os.path.exists(p):
            print(f"interop {name}: skipped: {p} not found")
            sys.exit(77)
    return paths


def run_tool(tools, *args):
    """Runs a wvol tool quietly; a failure raises with the tool's message."""
    p = subprocess.run([os.path.join(tools, args[0]), *args[1:], "-q"], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{args[0]} {' '.join(args[1:])}: exit {p.returncode}: {p.stderr.strip()}")


def read_nrrd_numpy(path):
    """(array z,y,x, spacing) of an attached or detached, raw or gzip NRRD."""
    with open(path, "rb") as f:
        blob = f.read()
    head, _, body = blob.partition(b"\n\n")
    fields = dict(line.split(": ", 1) for line in head.decode().splitlines()[1:] if ": " in line)
    if "data file" in fields:
        with open(os.path.join(os.path.dirname(path), fields["data file"]), "rb") as f:
            body = f.read()
    if fields["encoding"] == "gzip":
        body = gzip.decompress(body)
    sizes = [int(s) for s in fields["sizes"].split()]
    spacing = tuple(float(s) for s in fields["spacings"].split())
    count = int(np.prod(sizes))
    return np.frombuffer(body, dtype=NRRD_TYPES[fields["type"]], count=count).reshape(sizes[::-1]), spacing


def write_nrrd(path, array, spacing):
    """array z,y,x (int16 or uint16) as an attached little-endian raw NRRD."""
    z, y, x = array.shape
    kind = {np.dtype("<i2"): "short", np.dtype("<u2"): "unsigned short"}[array.dtype]
    header = (f"NRRD0004\ntype: {kind}\ndimension: 3\nsizes: {x} {y} {z}\n"
              f"spacings: {' '.join(map(repr, spacing))}\nendian: little\nencoding: raw\n\n")
    with open(path, "wb") as f:
        f.write(header.encode() + np.ascontiguousarray(array).tobytes())
