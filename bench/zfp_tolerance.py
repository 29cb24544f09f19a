"""zfp's fixed-accuracy mode at the tolerances wvol's --max-error is compared with
(bench/RESULTS.md, "Guaranteed maximum error"): bytes, max error and RMSE after rounding to
the input's integers (float input is compared as it comes back), one CSV line per tolerance.

    /usr/bin/python3 bench/zfp_tolerance.py RAW XxYxZ uint8|int16|uint16|float32 [TOL ...]

RAW is the little-endian voxels, x fastest (e.g. `gzip -dc ../shared/data/vhm_head.raw.gz`).
"""
import sys

import numpy as np
import zfpy


def main():
    path, dims, dtype = sys.argv[1], sys.argv[2], sys.argv[3]
    tolerances = [float(t) for t in sys.argv[4:]] or [1, 2, 4, 8, 16, 32, 64]
    shape = tuple(int(s) for s in dims.split("x"))[::-1]
    a = np.fromfile(path, dtype="<" + np.dtype(dtype).str[1:]).reshape(shape)
    f = a.astype(np.float32)  # exact for 8- and 16-bit integers
    integer = np.issubdtype(a.dtype, np.integer)
    print("tolerance,bytes,max_error,rmse")
    for tol in tolerances:
        c = zfpy.compress_numpy(f, tolerance=tol)
        r = zfpy.decompress_numpy(c)
        if integer:
            r = np.clip(np.rint(r), np.iinfo(a.dtype).min, np.iinfo(a.dtype).max)
        e = r.astype(np.float64) - a
        print(f"{tol:g},{len(c)},{np.abs(e).max():.0f},{np.sqrt((e * e).mean()):.4f}", flush=True)


if __name__ == "__main__":
    main()
