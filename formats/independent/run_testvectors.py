#!/usr/bin/python3
"""Runs the independent decoder over formats/testvectors.

Usage: run_testvectors.py [TESTVECTORS_DIR] [-v]
  1. every golden in v*/ decodes, passes the deep check 46, and matches its digests.txt line
     (digest, dimensions, type, mode, and the version of its folder);
  2. where a folder has levels.txt, every golden's level-1 and level-2 digests match;
  3. every file in must-fail/ is refused with the category of expected.txt, and with the
     check of expected.txt's third column if it has one, else of must-fail-checks.txt.
Exits 0 when all pass, 1 on any failure or when nothing (or not everything) was checked,
77 (skipped) when numpy, zstandard or xxhash is missing.
"""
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

TYPE_NAMES = ("u8", "i16", "u16", "f32")
HEX64 = re.compile(r"^[0-9a-f]{16}$")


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


def level_digests(row):
    """(level, dims or None, digest) from a levels.txt row, in either of the forms
    `<file> <level> [<dx> <dy> <dz>] [...] <xxh64>` or `<file> [...] <xxh64 L1> <xxh64 L2>`."""
    digests = [t for t in row[1:] if HEX64.match(t)]
    if len(digests) == 2:
        return [(1, None, digests[0]), (2, None, digests[1])]
    level = re.fullmatch(r"(?:l|level-?)?([12])", row[1].lower()) if len(row) > 2 else None
    if len(digests) != 1 or not level:
        raise ValueError(f"cannot read the levels.txt row {' '.join(row)!r}")
    ints = [int(t) for t in row[2:] if t.isdigit()]
    return [(int(level.group(1)), tuple(ints[:3]) if len(ints) >= 3 else None, digests[0])]


def check_levels(run, folder, decoded):
    path = os.path.join(folder, "levels.txt")
    seen = {}
    for row in read_rows(run, path):
        try:
            entries = level_digests(row)
        except ValueError as e:
            run.fail(f"{path}: {e}")
            continue
        wvol = decoded.get(row[0])
        if wvol is None:
            run.fail(f"{path}: lists {row[0]}, which is not a golden that decoded")
            continue
        for level, dims, expected in entries:
            seen.setdefault(row[0], set()).add(level)
            volume = wvol.decode(level)
            shape = volume.shape[::-1]
            got = digest(volume)
            if dims is not None and dims != shape:
                run.fail(f"{path}: {row[0]} level {level}: dimensions {dims}, decoded {shape}")
            elif got != expected:
                run.fail(f"{path}: {row[0]} level {level}: digest {got}, levels.txt {expected}")
            else:
                run.ok("levels", f"{folder}/{row[0]} level {level} {got}")
    for name in sorted(decoded):
        if seen.get(name) != {1, 2}:
            run.fail(f"{path}: {name} has levels {sorted(seen.get(name, ()))}, not 1 and 2")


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
        if os.path.exists(os.path.join(folder, "levels.txt")):
            check_levels(run, folder, decoded)


def check_must_fail(run, root):
    folder = os.path.join(root, "must-fail")
    if not os.path.isdir(folder):
        run.fail(f"{folder} is missing")
        return
    expected = {row[0]: row[1:] for row in read_rows(run, os.path.join(folder, "expected.txt"))}
    own_checks = {row[0]: row[1] for row in read_rows(run, os.path.join(HERE, "must-fail-checks.txt"))}
    for name in sorted(set(own_checks) - set(expected)):
        run.fail(f"must-fail-checks.txt: {name} is not in expected.txt")
    for name in listed_files_match(run, folder, expected, "expected.txt"):
        code = expected[name][0]
        check = expected[name][1] if len(expected[name]) > 1 else own_checks.get(name)
        path = os.path.join(folder, name)
        try:
            with open(path, "rb") as f:
                WvolFile(f.read()).validate()
            run.fail(f"{path}: accepted, expected {code}")
            continue
        except WvolError as e:
            error = e
        if error.code != code or (check is not None and str(error.check) != check):
            run.fail(f"{path}: {error}; expected {code}" + (f" (check {check})" if check else ""))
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
        if count == 0 and what != "levels":
            run.fail(f"no {what} file was checked under {root}")
    summary = ", ".join(f"{n} {what}" for what, n in run.counts.items())
    if run.failures:
        print(f"independent decoder: {len(run.failures)} failures ({summary} passed)")
        return 1
    print(f"independent decoder: all passed ({summary})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
