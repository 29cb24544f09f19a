#!/usr/bin/python3
"""Runs the independent decoder over formats/testvectors.

Usage: run_testvectors.py [TESTVECTORS_DIR] [-v]
  1. every golden in v*/ decodes, passes the deep check 46, and matches its digests.txt line
     (digest, dimensions, type, mode, and the version of its folder); outside the frozen
     v1.0/, it keeps the size bound;
  2. every golden's level-1 and level-2 digests match its levels.txt line;
  3. every file in must-fail/ is refused with the category of expected.txt, and with the
     check of expected.txt's third column, or of must-fail-checks.txt for the older lines
     that have none.
Exits 0 when all pass, 1 on any failure or when nothing (or not everything) was checked,
77 (skipped) when numpy, zstandard or xxhash is missing.
"""
import math
import os
import re
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree

try:
    import numpy as np
    import xxhash  # noqa: F401 (the decoder's modules import it too; fail here, as a skip)
    import zstandard  # noqa: F401
except ImportError as e:
    print(f"independent decoder: skipped: cannot import {e.name} ({e})")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from wvol_decode import WvolFile, digest  # noqa: E402
from wvol_errors import WvolError  # noqa: E402

HEX64 = re.compile(r"^[0-9a-f]{16}$")
FROZEN_FOLDER = "v1.0"  # written before exact blocks: some of its records exceed the size bound


class Run:
    def __init__(self, verbose):
        self.verbose, self.failures, self.counts = verbose, [], {"goldens": 0, "levels": 0, "must-fail": 0}

    def fail(self, message):
        self.failures.append(message)
        print("FAIL: " + message)

    def ok(self, what, message):
        self.counts[what] += 1
        if self.verbose:
            print("ok: " + message)


def read_rows(run, path):
    if not os.path.exists(path):
        run.fail(f"{path} is missing")
        return []
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


def wvol_files(folder):
    return sorted(f for f in os.listdir(folder) if f.endswith(".wvol"))


def listed_files_match(run, folder, listed, list_name):
    """Every file of the folder is listed and every listed file exists."""
    present = set(wvol_files(folder))
    for name in sorted(present - set(listed)):
        run.fail(f"{folder}/{name}: not in {list_name}, so left unchecked")
    for name in sorted(set(listed) - present):
        run.fail(f"{folder}/{list_name}: lists {name}, which is missing")
    return sorted(present & set(listed))


def check_golden(run, folder, row):
    name, dx, dy, dz, type_name, expected, mode = row
    path = os.path.join(folder, name)
    try:
        with open(path, "rb") as f:
            wvol = WvolFile(f.read())
    except WvolError as e:
        run.fail(f"{path}: refused: {e}")
        return None
    h = wvol.header
    described = ((int(dx), int(dy), int(dz)), type_name, mode, os.path.basename(folder))
    actual = (h.dims, h.voxel[0], "lossless" if h.transform == 2 else "lossy", f"v{h.major}.{h.minor}")
    if described != actual:
        run.fail(f"{path}: digests.txt says {described}, the header {actual}")
    if os.path.basename(folder) != FROZEN_FOLDER:
        check_size_bound(run, path, wvol)
    got = digest(wvol.decode(0))
    valid = True
    try:
        wvol.validate()
    except WvolError as e:
        run.fail(f"{path}: fails the deep step: {e}")
        valid = False
    if got != expected:
        run.fail(f"{path}: digest {got}, digests.txt {expected}")
    elif valid:
        run.ok("goldens", f"{path} {got}")
    return wvol


def check_size_bound(run, path, wvol):
    """wvol.md "Size bound": no record is over 1 byte longer than its block's voxels, and
    the file is at most raw + 17 B + 32 C + H + 8 bytes, H the header of the file's minor."""
    h = wvol.header
    for b, entry in enumerate(wvol.index):
        voxels = math.prod(h.block_extent(b)[1])
        if entry.record_size > 1 + voxels * h.voxel[1]:
            run.fail(f"{path}: block {b}: a record of {entry.record_size} bytes for {voxels} voxels")
    bound = math.prod(h.dims) * h.voxel[1] + 17 * h.block_count + 32 * h.chunk_count + h.header_size + 8
    if h.file_bytes > bound:
        run.fail(f"{path}: {h.file_bytes} bytes, above the size bound {bound}")


def level_digests(row):
    """[(level, dims, digest)] of a levels.txt row
    `<file> <type> <x1> <y1> <z1> <xxh64 L1> <x2> <y2> <z2> <xxh64 L2>`."""
    fields = row[2:]
    if len(row) != 10 or not all(HEX64.match(fields[i]) for i in (3, 7)) or not all(
            fields[i].isdigit() for i in (0, 1, 2, 4, 5, 6)):
        raise ValueError(f"the levels.txt row {' '.join(row)!r} is not <file> <type> 2 x (<dims> <xxh64>)")
    return [(1 + i // 4, tuple(int(t) for t in fields[i:i + 3]), fields[i + 3]) for i in (0, 4)]


def check_level(run, where, wvol, level, dims, expected):
    volume = wvol.decode(level)
    shape, got = volume.shape[::-1], digest(volume)
    if dims != shape:
        run.fail(f"{where} level {level}: dimensions {dims}, decoded {shape}")
    elif got != expected:
        run.fail(f"{where} level {level}: digest {got}, levels.txt {expected}")
    else:
        run.ok("levels", f"{where} level {level} {got}")


def check_levels(run, folder, decoded):
    """Every golden of the folder is listed once, with its type and both levels."""
    path = os.path.join(folder, "levels.txt")
    rows = {}
    for row in read_rows(run, path):
        try:
            rows[row[0]] = (row[1], level_digests(row))
        except ValueError as e:
            run.fail(f"{path}: {e}")
    for name in listed_files_match(run, folder, rows, "levels.txt"):
        type_name, entries = rows[name]
        wvol = decoded.get(name)
        if wvol is None:
            continue  # refused, and reported, as a golden
        if type_name != wvol.header.voxel[0]:
            run.fail(f"{path}: {name} has type {type_name}, the header {wvol.header.voxel[0]}")
        for level, dims, expected in entries:
            check_level(run, f"{path}: {name}", wvol, level, dims, expected)


def check_version_folders(run, root):
    folders = sorted(f for f in os.listdir(root) if re.fullmatch(r"v\d+\.\d+", f))
    for folder in (os.path.join(root, f) for f in folders):
        rows = read_rows(run, os.path.join(folder, "digests.txt"))
        for row in rows:
            if len(row) != 7:
                run.fail(f"{folder}/digests.txt: row {' '.join(row)!r} has {len(row)} fields, not 7")
        rows = {row[0]: row for row in rows if len(row) == 7}
        decoded = {}
        for name in listed_files_match(run, folder, rows, "digests.txt"):
            wvol = check_golden(run, folder, rows[name])
            if wvol is not None:
                decoded[name] = wvol
        check_levels(run, folder, decoded)


def must_fail_expectations(run, folder):
    """{file: (category, check)}: the check from expected.txt's third column, or from
    must-fail-checks.txt for a line without one; exactly one of the two gives it."""
    expected = {}
    for row in read_rows(run, os.path.join(folder, "expected.txt")):
        if len(row) not in (2, 3):
            run.fail(f"{folder}/expected.txt: row {' '.join(row)!r} has {len(row)} fields, not 2 or 3")
        else:
            expected[row[0]] = row[1:]
    own_checks = {row[0]: row[1] for row in read_rows(run, os.path.join(HERE, "must-fail-checks.txt"))}
    for name in sorted(set(own_checks) - {n for n, e in expected.items() if len(e) == 1}):
        run.fail(f"must-fail-checks.txt: {name} is not an expected.txt line without a check")
    for name, fields in expected.items():
        if len(fields) == 1 and name not in own_checks:
            run.fail(f"{folder}/expected.txt: {name} has no check, nor in must-fail-checks.txt")
    return {name: (fields[0], fields[1] if len(fields) > 1 else own_checks.get(name))
            for name, fields in expected.items()}


def check_must_fail(run, root):
    folder = os.path.join(root, "must-fail")
    if not os.path.isdir(folder):
        run.fail(f"{folder} is missing")
        return
    expected = must_fail_expectations(run, folder)
    for name in listed_files_match(run, folder, expected, "expected.txt"):
        code, check = expected[name]
        path = os.path.join(folder, name)
        try:
            with open(path, "rb") as f:
                WvolFile(f.read()).validate()
            run.fail(f"{path}: accepted, expected {code} (check {check})")
            continue
        except WvolError as e:
            error = e
        if (error.code, str(error.check)) != (code, check):
            run.fail(f"{path}: {error}; expected {code} (check {check})")
        else:
            run.ok("must-fail", f"{path}: {error}")


def check_arithmetic(run):
    """The decoder relies on numpy rounding int64 to binary32 to nearest, ties to even."""
    q = np.array([(1 << 24) + 1, (1 << 24) + 3, -((1 << 24) + 1), (1 << 31) - 1], dtype=np.int64)
    if q.astype(np.float32).tolist() != [1 << 24, (1 << 24) + 4, -(1 << 24), 1 << 31]:
        run.fail(f"numpy rounds int64 to float32 as {q.astype(np.float32).tolist()}")


def main(argv):
    verbose = "-v" in argv
    args = [a for a in argv if a != "-v"]
    root = os.path.normpath(args[0] if args else os.path.join(HERE, "..", "testvectors"))
    run = Run(verbose)
    check_arithmetic(run)
    if os.path.isdir(root):
        check_version_folders(run, root)
        check_must_fail(run, root)
    for what, count in run.counts.items():
        if count == 0:
            run.fail(f"no {what} file was checked under {root}")
    summary = ", ".join(f"{n} {what}" for what, n in run.counts.items())
    if run.failures:
        print(f"independent decoder: {len(run.failures)} failures ({summary} passed)")
        return 1
    print(f"independent decoder: all passed ({summary})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
