#!/usr/bin/env python3
"""A DICOM series to .wvol in pure Python (pydicom): slices sorted and stacked, values in
HU, and the patient geometry (DICOM's LPS frame, which is wvol's) kept.

    /usr/bin/python3 dicom_to_wvol.py SERIES_DIR out.wvol [--keep 7 | --lossless] [--series UID]

Slices are ordered by their position along the slice normal (file names and
InstanceNumber are not to be trusted), their spacing must be uniform, and the row, column
and normal directions of ImageOrientationPatient become the x, y and z columns of wvol's
direction. `wvol encode SERIES_DIR` does the same in C++ (GDCM).
"""
import argparse
import collections
import os
import sys

import numpy as np
import pydicom
import wvol


class Refused(Exception):
    pass


def read_series(folder, uid=None):
    """The slices (pydicom datasets) of one series in `folder`, in any order."""
    series = collections.defaultdict(list)
    for name in sorted(os.listdir(folder)):
        try:
            ds = pydicom.dcmread(os.path.join(folder, name))
        except (pydicom.errors.InvalidDicomError, IsADirectoryError):
            continue  # not DICOM (a README, DICOMDIR's folders...)
        if "PixelData" in ds and "ImagePositionPatient" in ds:
            series[str(ds.SeriesInstanceUID)].append(ds)
    if uid is None and len(series) > 1:
        listing = ", ".join(f"{u} ({len(s)} slices)" for u, s in series.items())
        raise Refused(f"{folder} holds {len(series)} series; pick one with --series: {listing}")
    slices = series.get(uid) if uid else next(iter(series.values()), None)
    if not slices:
        raise Refused(f"{folder}: no image slices" + (f" of series {uid}" if uid else ""))
    return slices


def stack(slices, tolerance=0.01):
    """(z, y, x) HU array, spacing (z, y, x), origin (LPS) and direction (column a: axis a)."""
    iop = np.array(slices[0].ImageOrientationPatient, dtype=float)
    row, col = iop[:3], iop[3:]  # row: along a row of pixels (x); col: down a column (y)
    normal = np.cross(row, col)
    for ds in slices:
        if not np.allclose(np.array(ds.ImageOrientationPatient, dtype=float), iop, atol=1e-4):
            raise Refused("slices differ in ImageOrientationPatient")
        if (ds.Rows, ds.Columns, list(ds.PixelSpacing)) != (slices[0].Rows, slices[0].Columns,
                                                             list(slices[0].PixelSpacing)):
            raise Refused("slices differ in size or PixelSpacing")
        if int(getattr(ds, "NumberOfFrames", 1)) != 1:
            raise Refused("multi-frame DICOM is not handled by this example")
    slices = sorted(slices, key=lambda ds: float(np.dot(np.array(ds.ImagePositionPatient, float), normal)))
    positions = np.array([ds.ImagePositionPatient for ds in slices], dtype=float)
    steps = np.diff(positions, axis=0)
    dz = steps @ normal
    if len(slices) < 2 or np.any(dz <= 0):
        raise Refused("need at least two slices at distinct positions")
    if not np.allclose(dz, dz.mean(), rtol=tolerance, atol=1e-3):
        raise Refused(f"slice spacing is not uniform ({dz.min():g} to {dz.max():g} mm): missing slices?")
    if not np.allclose(steps, np.outer(dz, normal), atol=tolerance * dz.mean()):
        raise Refused("slices are not stacked along their normal (gantry tilt?); not handled here")
    dy, dx = (float(s) for s in slices[0].PixelSpacing)  # DICOM: (between rows, between columns)

    # Rescale each slice on its own: slope and intercept may differ between slices.
    rescale = [(float(getattr(ds, "RescaleSlope", 1)), float(getattr(ds, "RescaleIntercept", 0)))
               for ds in slices]
    raw = np.stack([ds.pixel_array for ds in slices])
    integral = all(s.is_integer() and i.is_integer() for s, i in rescale)
    if all(r == (1.0, 0.0) for r in rescale) and raw.dtype in (np.uint8, np.int16, np.uint16):
        volume = raw  # nothing to apply: keep the stored type
    else:
        volume = np.empty(raw.shape, np.int64 if integral else np.float64)
        for k, (s, i) in enumerate(rescale):
            volume[k] = raw[k].astype(volume.dtype) * s + i
        fits = integral and volume.min() >= -32768 and volume.max() <= 32767
        volume = volume.astype(np.int16 if fits else np.float32)
    direction = np.column_stack([normal, col, row])  # for array axes z, y, x
    return volume, (float(dz.mean()), dy, dx), tuple(positions[0]), direction


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("series_dir")
    p.add_argument("output", help=".wvol to write")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--keep", type=float, default=7.0,
                      help="percent of detail coefficients kept (default 7)")
    mode.add_argument("--lossless", action="store_true", help="keep every voxel bit for bit")
    p.add_argument("--series", help="SeriesInstanceUID, where the folder holds several")
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    args = p.parse_args(argv)
    try:
        volume, spacing, origin, direction = stack(read_series(args.series_dir, args.series))
        stats = wvol.encode(volume, args.output, keep=args.keep, lossless=args.lossless, spacing=spacing,
                            origin=origin, direction=direction, overwrite=args.force)
    except (Refused, wvol.Error) as e:
        print(f"dicom_to_wvol: {e}", file=sys.stderr)
        return 1
    print(f"{len(volume)} slices: (z, y, x) {volume.shape} {volume.dtype}, values {volume.min()} to "
          f"{volume.max()}, spacing {tuple(round(s, 4) for s in spacing)} mm, origin (LPS) "
          f"{tuple(round(o, 3) for o in origin)}")
    print(f"-> {args.output}: ratio {stats['ratio']:.1f}:1, PSNR {stats['psnr_db']:.1f} dB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
