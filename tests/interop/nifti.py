#!/usr/bin/env python3
"""Interop with nibabel (python3-nibabel): .nii and .nii.gz written by wvol-decode read by
nibabel, and NIfTI-1/NIfTI-2 files written by nibabel read by wvol-encode.

Usage: nifti.py TOOLDIR DATADIR. Exits 0 on pass, 1 on a difference (printed), 77 when
nibabel, numpy or a data file is missing. Voxels are compared exactly (floats after
rounding nibabel's scaled values to float32); affines within float32 precision, in
nibabel's RAS (wvol's LPS with x and y negated).
"""
import gzip
import os
import sys
import tempfile

try:
    import numpy as np
    import nibabel as nib

    from interop_common import data_files, read_nrrd_numpy, script_context, write_nrrd
except ImportError as e:
    print(f"interop nifti: skipped: cannot import {e.name} ({e})")
    sys.exit(77)

TOOLS, DATA, fail, run = script_context("nifti", sys.argv)


def read_nrrd_xyz(path):
    """The source voxels by numpy, independent of wvol: (array x,y,z, spacing)."""
    a, spacing = read_nrrd_numpy(path)
    return a.transpose(2, 1, 0), spacing


def write_nrrd_xyz(path, array, spacing):
    """array x,y,z as an attached little-endian NRRD."""
    write_nrrd(path, array.transpose(2, 1, 0), spacing)


def source_affine(img):
    """The affine wvol must read: the sform when set, else the qform, else spacing alone
    with wvol's identity LPS direction (x and y negated in RAS)."""
    hdr = img.header
    if int(hdr["sform_code"]) > 0:
        return hdr.get_sform()
    if int(hdr["qform_code"]) > 0:
        return hdr.get_qform()
    return np.diag([-hdr["pixdim"][1], -hdr["pixdim"][2], hdr["pixdim"][3], 1.0])


def compare(case, got, want, got_affine, want_affine):
    """Prints the case's summary line; records a failure for any difference."""
    if got.shape != want.shape or got.dtype != want.dtype:
        fail(f"{case}: read {got.shape} {got.dtype}, expected {want.shape} {want.dtype}")
        return
    if got.dtype.kind == "f":
        same = np.array_equal(got, want, equal_nan=True)
        finite = np.isfinite(want)
        diff = float(np.max(np.abs(got[finite].astype(np.float64) - want[finite]))) if finite.any() else 0.0
    else:
        diff = int(np.max(np.abs(got.astype(np.int64) - want.astype(np.int64)))) if got.size else 0
        same = diff == 0
    scale = max(1.0, float(np.max(np.abs(want_affine))))
    geo = float(np.max(np.abs(np.asarray(got_affine, float) - np.asarray(want_affine, float))))
    ok = same and geo <= 2e-6 * scale
    if not same:
        fail(f"{case}: voxels differ, max |difference| {diff}")
    if geo > 2e-6 * scale:
        hint = ""
        if np.allclose(got_affine[:3, 3], 0) and np.allclose(got_affine[:3, :3], np.diag(np.diag(got_affine[:3, :3]))):
            hint = " (only spacing survived: the .wvol round trip does not keep origin/direction)"
        fail(f"{case}: affine differs by {geo:.3g}{hint}\n  got\n{np.round(got_affine, 6)}\n  expected\n"
             f"{np.round(want_affine, 6)}")
    print(f"{'ok  ' if ok else 'FAIL'} {case}: {got.size} voxels {got.dtype}, max |difference| {diff}, "
          f"affine max |difference| {geo:.3g}")


def wvol_to_nibabel(tmp, name, source_path, array, spacing):
    """wvol-encode --lossless of a NRRD, decoded to .nii and .nii.gz, read by nibabel."""
    encoded = os.path.join(tmp, name + ".wvol")
    run("wvol-encode", source_path, "-o", encoded, "--lossless")
    # No geometry in the NRRD: origin 0, LPS identity, so RAS x and y are negated.
    want_affine = np.diag([-spacing[0], -spacing[1], spacing[2], 1.0])
    for ext in (".nii", ".nii.gz"):
        out = os.path.join(tmp, name + ext)
        run("wvol-decode", encoded, "-o", out)
        img = nib.load(out)
        got = np.asanyarray(img.dataobj)
        hdr = img.header
        if int(hdr["sform_code"]) != 1 or int(hdr["qform_code"]) != 1:
            fail(f"{name}{ext}: sform_code {hdr['sform_code']}, qform_code {hdr['qform_code']}, expected 1 and 1")
        if not np.allclose(hdr.get_qform(), hdr.get_sform(), atol=1e-5):
            fail(f"{name}{ext}: qform and sform disagree")
        compare(f"wvol -> nibabel {name}{ext}", got, array, img.affine, want_affine)


def affine_of(rotation_deg, spacing, origin, flip_k=False):
    t = np.radians(rotation_deg)
    r = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1.0]])
    tilt = np.radians(12)  # about x too, so that no axis stays on a world axis
    r = r @ np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    a = np.eye(4)
    a[:3, :3] = r @ np.diag(spacing)
    if flip_k:
        a[:3, 2] *= -1
    a[:3, 3] = origin
    return a


def nibabel_to_wvol(tmp, name, img, ext, expected_dtype, slope_inter=None):
    """nibabel writes `img` (then scl_slope and scl_inter are set in the NIfTI-1 bytes:
    nibabel chooses its own scaling on save); wvol-encode (lossless) reads it;
    wvol-decode writes .nii for nibabel to compare voxels and geometry."""
    path = os.path.join(tmp, name + ext)
    plain = os.path.join(tmp, name + ".src.nii")
    nib.save(img, plain)
    with open(plain, "rb") as f:
        blob = bytearray(f.read())
    if slope_inter is not None:
        blob[112:120] = np.array(slope_inter, dtype="<f4").tobytes()
    with open(path, "wb") as f:
        f.write(gzip.compress(bytes(blob)) if ext == ".nii.gz" else bytes(blob))
    src = nib.load(path)
    want = src.get_fdata(dtype=np.float64)
    want = want.astype(np.float32) if np.dtype(expected_dtype).kind == "f" else want.astype(expected_dtype)
    want_affine = source_affine(src)
    encoded = os.path.join(tmp, name + ".wvol")
    run("wvol-encode", path, "-o", encoded, "--lossless")
    out = os.path.join(tmp, name + ".out.nii")
    run("wvol-decode", encoded, "-o", out)
    back = nib.load(out)
    compare(f"nibabel -> wvol {name}{ext}", np.asanyarray(back.dataobj), want, back.affine, want_affine)


def same_as_nrrd_path(tmp, headsq):
    """wvol-encode of a .nii and of the .nrrd it came from decode to the same voxels."""
    a, b = os.path.join(tmp, "from_nrrd.wvol"), os.path.join(tmp, "from_nii.wvol")
    nii = os.path.join(tmp, "headsq_src.nii.gz")
    run("wvol-encode", headsq, "-o", a, "--lossless")
    run("wvol-decode", a, "-o", nii)
    run("wvol-encode", nii, "-o", b, "--lossless")
    outs = []
    for w in (a, b):
        out = w + ".nrrd"
        run("wvol-decode", w, "-o", out)
        outs.append(read_nrrd_xyz(out))
    (x, sx), (y, sy) = outs
    diff = int(np.max(np.abs(x.astype(np.int64) - y.astype(np.int64))))
    ok = x.shape == y.shape and diff == 0 and np.allclose(sx, sy, rtol=1e-6)
    if not ok:
        fail(f"NRRD path vs NIfTI path: shapes {x.shape} {y.shape}, max |difference| {diff}, spacing {sx} {sy}")
    print(f"{'ok  ' if ok else 'FAIL'} .nrrd and .nii.gz inputs: {x.size} voxels, max |difference| {diff}, "
          f"spacing {sx} vs {sy}")


def main():
    headsq, cthead = data_files("nifti", DATA, "headsq.nrrd", "cthead.nhdr")
    rng = np.random.default_rng(8)
    with tempfile.TemporaryDirectory(prefix="wvol_interop_nifti.") as tmp:
        cases = []

        def case(fn, *args):
            cases.append((fn, args))

        head, head_spacing = read_nrrd_xyz(headsq)
        case(wvol_to_nibabel, tmp, "headsq", headsq, head, head_spacing)
        ct, ct_spacing = read_nrrd_xyz(cthead)
        crop = np.ascontiguousarray(ct[80:176, 70:166, 40:72])
        crop_path = os.path.join(tmp, "cthead_crop.nrrd")
        write_nrrd_xyz(crop_path, crop, ct_spacing)
        case(wvol_to_nibabel, tmp, "cthead_crop", crop_path, crop, ct_spacing)

        shape = (40, 36, 20)
        small = head[12:52, 14:50, 30:50]
        oblique = affine_of(30, (0.9, 0.8, 2.5), (-110.5, 95.25, -40))
        left = affine_of(-20, (1.2, 1.2, 3.0), (12, -30, 70), flip_k=True)

        case(nibabel_to_wvol, tmp, "int16", nib.Nifti1Image(small.astype(np.int16), oblique), ".nii", np.int16)
        case(nibabel_to_wvol, tmp, "uint8", nib.Nifti1Image(rng.integers(0, 256, shape).astype(np.uint8), oblique),
             ".nii.gz", np.uint8)
        floats = rng.normal(100, 50, shape).astype(np.float32)
        floats[0, 0, 0] = np.nan
        case(nibabel_to_wvol, tmp, "float32", nib.Nifti1Image(floats, oblique), ".nii", np.float32)
        case(nibabel_to_wvol, tmp, "int32_fits_i16",
             nib.Nifti1Image(small.astype(np.int32), oblique, dtype=np.int32), ".nii", np.int16)
        case(nibabel_to_wvol, tmp, "int32_wide",
             nib.Nifti1Image(small.astype(np.int32) * 40, oblique, dtype=np.int32), ".nii", np.float32)
        case(nibabel_to_wvol, tmp, "float64",
             nib.Nifti1Image(rng.normal(0, 1, shape), oblique, dtype=np.float64), ".nii.gz", np.float32)

        stored = nib.Nifti1Image(rng.integers(0, 4096, shape).astype(np.int16), oblique)
        case(nibabel_to_wvol, tmp, "scl_0.5_-1024", stored, ".nii", np.float32, (0.5, -1024))
        case(nibabel_to_wvol, tmp, "scl_1_-1024", stored, ".nii.gz", np.int16, (1, -1024))

        for name, q, s in (("qform_only", 1, 0), ("sform_only", 0, 2), ("both_differ", 1, 1)):
            img = nib.Nifti1Image(small.astype(np.int16), None)
            img.set_qform(left if q else None, q)
            # Where both are set, the sform (a different, oblique frame) must win.
            img.set_sform(oblique if s else None, s)
            case(nibabel_to_wvol, tmp, name, img, ".nii", np.int16)
        no_form = nib.Nifti1Image(small.astype(np.int16), None)
        no_form.header.set_zooms((0.7, 0.6, 2.0))
        no_form.set_qform(None, 0)
        no_form.set_sform(None, 0)
        case(nibabel_to_wvol, tmp, "no_form", no_form, ".nii", np.int16)

        case(nibabel_to_wvol, tmp, "nifti2_int16", nib.Nifti2Image(small.astype(np.int16), left), ".nii", np.int16)
        case(nibabel_to_wvol, tmp, "nifti2_float32", nib.Nifti2Image(floats, oblique), ".nii.gz", np.float32)
        big = nib.Nifti1Image(small.astype(np.int16), oblique)
        big_hdr = big.header.as_byteswapped(">")
        case(nibabel_to_wvol, tmp, "big_endian", nib.Nifti1Image(small.astype(">i2"), None, big_hdr), ".nii",
             np.int16)

        case(same_as_nrrd_path, tmp, headsq)

        for fn, args in cases:
            try:
                fn(*args)
            except Exception as e:  # a tool failed or a file did not load: report and go on
                fail(f"{fn.__name__} {args[1] if len(args) > 1 else ''}: {e}")
    return fail.summary()


if __name__ == "__main__":
    sys.exit(main())
