#!/usr/bin/env python3
"""NIfTI to .wvol with nibabel, keeping the voxels' type and the geometry (the affine).

    /usr/bin/python3 nifti_to_wvol.py brain.nii.gz brain.wvol [--keep 7 | --lossless]

nibabel indexes a NIfTI as (i, j, k), x fastest in the file; wvol wants numpy's (z, y, x).
The transpose of nibabel's (Fortran-ordered) array is exactly that, C-ordered, without a
copy, and the matching affine is nibabel's with its first three columns reversed. After
the encode the file is reopened and its affine compared with the NIfTI's, so the script
shows (and checks) the geometry round trip.
"""
import argparse
import os
import sys

import nibabel as nib
import numpy as np
import wvol

STORED = (np.uint8, np.int16, np.uint16)  # wvol's integer voxel types, kept as they are


class Refused(Exception):
    pass


def load_zyx(path):
    """(z, y, x) array wvol can store, the (z, y, x) affine, and a note on any conversion."""
    img = nib.load(path)
    shape = img.shape
    if len(shape) < 3 or any(n != 1 for n in shape[3:]):
        raise Refused(f"{path}: shape {shape}; this example converts 3-D volumes only")
    stored = img.get_data_dtype().newbyteorder("=")  # byte order is the encoder's business
    # nibabel reads a zero or NaN scl_slope (NIfTI: no scaling) as slope 1, intercept 0.
    slope, inter = float(img.dataobj.slope), float(img.dataobj.inter)
    scaled = (slope, inter) != (1.0, 0.0)
    note = ""
    if scaled:
        # Real values are raw * scl_slope + scl_inter; store them as floats rather than
        # dropping the scaling (wvol has no slope/intercept of its own).
        data = img.get_fdata(dtype=np.float32)
        note = f"scl_slope {slope:g}, scl_inter {inter:g} applied: stored as float32"
    elif stored in [np.dtype(t) for t in STORED]:
        # The stored integers, not get_fdata's float64 (4x the bytes, and not a wvol type).
        data = np.asanyarray(img.dataobj).astype(stored, copy=False)
    elif stored.kind == "f":
        data = np.asanyarray(img.dataobj).astype(np.float32, copy=False)
        if stored != np.float32:
            note = f"{stored} values stored as float32"
    else:
        raise Refused(f"{path}: voxel type {stored} is not one wvol stores (uint8, int16, uint16, float32);"
                      " convert it first, e.g. to int16 where the values fit")
    data = data.reshape(shape[:3])
    affine_zyx = img.affine[:, [2, 1, 0, 3]]  # columns for (z, y, x, 1) instead of (i, j, k, 1)
    return data.T, affine_zyx, note


def geometry_matches(path, affine_zyx):
    """Whether the .wvol at `path` places its voxels where the NIfTI affine does."""
    return np.allclose(wvol.open(path).affine, affine_zyx, rtol=1e-6, atol=1e-5)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input", help=".nii or .nii.gz")
    p.add_argument("output", help=".wvol to write")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--keep", type=float, default=7.0,
                      help="percent of detail coefficients kept (default 7)")
    mode.add_argument("--lossless", action="store_true", help="keep every voxel bit for bit")
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    args = p.parse_args(argv)

    try:
        data, affine_zyx, note = load_zyx(args.input)
    except Refused as e:
        print(f"nifti_to_wvol: {e}", file=sys.stderr)
        return 1
    if note:
        print(f"note: {note}")
    try:
        stats = wvol.encode(data, args.output, keep=args.keep, lossless=args.lossless, affine=affine_zyx,
                            overwrite=args.force)
    except wvol.Error as e:  # e.g. the output exists (wvol.encode refuses to overwrite unless asked)
        print(f"nifti_to_wvol: {e}", file=sys.stderr)
        return 1
    print(f"{args.input}: (z, y, x) {data.shape} {data.dtype} -> {args.output}: "
          f"{os.path.getsize(args.output)} bytes, ratio {stats['ratio']:.1f}:1, "
          f"PSNR {stats['psnr_db']:.1f} dB")

    v = wvol.open(args.output)
    if v.shape != data.shape or v.dtype != data.dtype or not geometry_matches(args.output, affine_zyx):
        print(f"nifti_to_wvol: geometry mismatch: {args.output} has shape {v.shape} {v.dtype}, affine\n"
              f"{v.affine}\nbut the NIfTI's, for (z, y, x), is\n{affine_zyx}", file=sys.stderr)
        return 1
    print(f"geometry ok: v.affine equals the NIfTI affine for (z, y, x); spacing (z, y, x) "
          f"{tuple(round(s, 4) for s in v.spacing)} mm, v[0, 0, 0] at RAS "
          f"{tuple(np.round(v.affine[:3, 3], 3))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
