#!/usr/bin/env python3
"""DICOM interop: a CT series written by pydicom, read by wvol-encode, checked against
pydicom's own reading of the series.

The fixture is 40 axial slices of ../shared/data/vhm_head (HU), stored the way scanners
store CT: unsigned 16-bit with RescaleIntercept -1024, slope 1, IPP running against the
InstanceNumber, file names shuffled (name order is neither position nor instance order),
non-square pixels so that a swapped PixelSpacing shows. A second copy is transcoded to
JPEG lossless with `gdcmconv --jpeg` (lossless unless --lossy).

Cases: each copy, and 10 slices of a crop in Implicit VR Little Endian and in Explicit VR
Big Endian, through `wvol-encode DIR --lossless` and `wvol-decode -o x.nrrd`, voxel
for voxel and geometry against pydicom; a directory of two series (refused with a listing,
then chosen with --series); a series with a slice removed (the gap warning, and the
median gap as z spacing); one slice file given alone (a one-slice volume).

Usage: dicom.py TOOLDIR DATADIR. Exit 0 pass, 1 failure, 77 when a module, gdcmconv or
the data is missing.
"""
import gzip
import os
import random
import shutil
import subprocess
import sys
import tempfile

SKIP = 77

try:
    import numpy as np
    import pydicom
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRBigEndian, ExplicitVRLittleEndian, ImplicitVRLittleEndian, generate_uid
except ImportError as e:
    print(f"interop dicom: skipped: {e} (needs Debian's python3-numpy and python3-pydicom)")
    sys.exit(SKIP)

CT_IMAGE_STORAGE = "1.2.840.10008.5.1.4.1.1.2"
JPEG_LOSSLESS_SV1 = "1.2.840.10008.1.2.4.70"
ROW_SPACING, COLUMN_SPACING = 0.9, 0.8  # PixelSpacing[0], [1]: NRRD y and x spacing
SLICE_GAP = 1.25
FIRST_Z = 60.0  # IPP z of instance 1; later instances lie further down (feet first)
ORIGIN_XY = (-230.0, -205.5)


def fail(msg):
    print(f"interop dicom: FAIL: {msg}")
    sys.exit(1)


def run(args, expect_ok=True):
    p = subprocess.run(args, capture_output=True, text=True)
    if expect_ok and p.returncode != 0:
        fail(f"{' '.join(args)} exited {p.returncode}:\n{p.stderr}")
    return p


def read_vhm(data_dir):
    """vhm_head as an int16 (z, y, x) array, from its detached NRRD header."""
    hdr = os.path.join(data_dir, "vhm_head.nhdr")
    fields = {}
    with open(hdr) as f:
        for line in f:
            if ":" in line and not line.startswith("#"):
                k, v = line.split(":", 1)
                fields[k.strip()] = v.strip()
    sx, sy, sz = (int(s) for s in fields["sizes"].split())
    if fields["type"] != "short" or fields["encoding"] != "gzip" or fields["endian"] != "little":
        fail(f"unexpected vhm_head header {fields}")
    with gzip.open(os.path.join(data_dir, fields["data file"]), "rb") as f:
        raw = f.read()
    return np.frombuffer(raw, dtype="<i2").reshape(sz, sy, sx)


def read_nrrd(path):
    """(array (z, y, x), header fields) of a raw little-endian NRRD written by wvol-decode."""
    with open(path, "rb") as f:
        blob = f.read()
    end = blob.index(b"\n\n") + 2
    fields = {}
    for line in blob[:end].decode().splitlines()[1:]:
        if line and not line.startswith("#") and ": " in line:
            k, v = line.split(": ", 1)
            fields[k] = v
    if fields.get("encoding") != "raw" or fields.get("endian", "little") != "little":
        fail(f"{path}: unexpected NRRD encoding/endian {fields}")
    dtype = {"short": "<i2", "float": "<f4", "unsigned short": "<u2", "unsigned char": "u1"}[fields["type"]]
    sx, sy, sz = (int(s) for s in fields["sizes"].split())
    return np.frombuffer(blob[end:], dtype=dtype).reshape(sz, sy, sx), fields


def vectors(text):
    """'(1,0,0) (0,1,0) (0,0,1)' -> list of float triples."""
    return [[float(c) for c in part.strip("()").split(",")] for part in text.split()]


def write_series(directory, volume, z_range, series_uid, study_uid, frame_uid, description, seed,
                 syntax=ExplicitVRLittleEndian):
    """Slices z_range of `volume` as CT files with shuffled names, in one of the three native
    transfer syntaxes; returns the file names."""
    os.makedirs(directory, exist_ok=True)
    ks = list(z_range)
    names = [f"{n:08X}" for n in random.Random(seed).sample(range(1, 1 << 31), len(ks))]
    for instance, (k, name) in enumerate(zip(ks, names), start=1):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = CT_IMAGE_STORAGE
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = syntax
        ds = Dataset()
        ds.file_meta = meta
        ds.is_little_endian = syntax != ExplicitVRBigEndian
        ds.is_implicit_VR = syntax == ImplicitVRLittleEndian
        ds.SOPClassUID = CT_IMAGE_STORAGE
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.Modality = "CT"
        ds.PatientName = "VHM^Head"
        ds.PatientID = "VHM0001"
        ds.PatientPosition = "FFS"
        ds.StudyInstanceUID = study_uid
        ds.SeriesInstanceUID = series_uid
        ds.FrameOfReferenceUID = frame_uid
        ds.SeriesDescription = description
        ds.SeriesNumber = 2
        ds.InstanceNumber = instance
        z = FIRST_Z - (instance - 1) * SLICE_GAP
        ds.ImagePositionPatient = [ORIGIN_XY[0], ORIGIN_XY[1], z]
        ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
        ds.SliceLocation = z
        ds.SliceThickness = SLICE_GAP
        ds.PixelSpacing = [ROW_SPACING, COLUMN_SPACING]
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.Rows, ds.Columns = volume.shape[1], volume.shape[2]
        ds.BitsAllocated = 16
        ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 0
        ds.RescaleIntercept = -1024
        ds.RescaleSlope = 1
        ds.RescaleType = "HU"
        order = "<" if ds.is_little_endian else ">"  # pydicom writes PixelData bytes as given
        stored = (np.clip(volume[k].astype(np.int32), -1024, 65535 - 1024) + 1024).astype(order + "u2")
        ds.PixelData = stored.tobytes()
        ds.save_as(os.path.join(directory, name), write_like_original=False)
    return names


def pydicom_volume(directory):
    """pydicom's reading: HU values stacked in order along the slice normal, and the
    first slice's IPP, the normal, PixelSpacing."""
    slices = [pydicom.dcmread(os.path.join(directory, n)) for n in sorted(os.listdir(directory))]
    iop = np.array(slices[0].ImageOrientationPatient, dtype=float)
    normal = np.cross(iop[:3], iop[3:])
    slices.sort(key=lambda s: float(np.dot(np.array(s.ImagePositionPatient, dtype=float), normal)))
    hu = np.stack([s.pixel_array.astype(np.float64) * float(s.RescaleSlope) + float(s.RescaleIntercept)
                   for s in slices])
    return hu, slices


def check_round_trip(label, directory, tools, work):
    wvol_file = os.path.join(work, label + ".wvol")
    nrrd_file = os.path.join(work, label + ".nrrd")
    enc = run([os.path.join(tools, "wvol-encode"), directory, "-o", wvol_file, "--lossless", "-q"])
    run([os.path.join(tools, "wvol-decode"), wvol_file, "-o", nrrd_file, "-q"])
    got, fields = read_nrrd(nrrd_file)
    want, slices = pydicom_volume(directory)
    if got.shape != want.shape:
        fail(f"{label}: wvol {got.shape} voxels (z, y, x), pydicom {want.shape}")
    diff = np.abs(got.astype(np.float64) - want)
    if diff.max() != 0:
        bad = np.argwhere(diff != 0)
        fail(f"{label}: {len(bad)} voxels differ (max {diff.max()}), first at (z, y, x) {tuple(bad[0])}")
    if fields["type"] != "short":
        fail(f"{label}: integral HU stored as {fields['type']}, expected short")

    ipp = [float(v) for v in slices[0].ImagePositionPatient]
    row_spacing, column_spacing = (float(v) for v in slices[0].PixelSpacing)
    gaps = np.diff([float(s.ImagePositionPatient[2]) for s in slices])
    expected_spacing = [column_spacing, row_spacing, float(gaps.mean())]
    if "space directions" in fields:
        dirs = vectors(fields["space directions"])
        expected_dirs = [[expected_spacing[0], 0, 0], [0, expected_spacing[1], 0], [0, 0, expected_spacing[2]]]
        if not np.allclose(dirs, expected_dirs, atol=1e-6):
            fail(f"{label}: space directions {dirs}, expected {expected_dirs}")
        if "space origin" not in fields:
            fail(f"{label}: NRRD has space directions but no space origin")
        origin = vectors(fields["space origin"])[0]
        if not np.allclose(origin, ipp, atol=1e-6):
            fail(f"{label}: space origin {origin}, expected the first slice's IPP {ipp}")
        if fields.get("space", "left-posterior-superior") != "left-posterior-superior":
            fail(f"{label}: NRRD space {fields['space']}, expected left-posterior-superior")
        geometry = f"origin {origin}, directions identity"
    else:
        spacing = [float(s) for s in fields["spacings"].split()]
        if not np.allclose(spacing, expected_spacing, atol=1e-6):
            fail(f"{label}: spacings {spacing}, expected {expected_spacing}")
        fail(f"{label}: voxels and spacing match, but the decoded NRRD has no space origin/directions "
             f"(origin {ipp} lost: .wvol geometry not carried yet?)")
    if enc.stderr.strip():
        fail(f"{label}: wvol-encode printed warnings for a clean series:\n{enc.stderr}")
    print(f"interop dicom: {label}: {want.size} voxels ({got.shape[2]}x{got.shape[1]}x{got.shape[0]}) "
          f"exact, spacing {expected_spacing}, {geometry}")


def main():
    if len(sys.argv) != 3:
        print("usage: dicom.py TOOLDIR DATADIR", file=sys.stderr)
        return 2
    tools, data = sys.argv[1], sys.argv[2]
    for name in ("vhm_head.nhdr", "vhm_head.raw.gz"):
        if not os.path.isfile(os.path.join(data, name)):
            print(f"interop dicom: skipped: {os.path.join(data, name)} not found")
            return SKIP
    gdcmconv = shutil.which("gdcmconv")
    if not gdcmconv:
        print("interop dicom: skipped: gdcmconv not found (install libgdcm-tools)")
        return SKIP
    try:
        import gdcm  # noqa: F401  (pydicom's JPEG lossless decoder)
    except ImportError:
        print("interop dicom: skipped: python3-gdcm not found (pydicom needs it for JPEG lossless)")
        return SKIP

    vhm = read_vhm(data)
    work = tempfile.mkdtemp(prefix="wvol-interop-dicom-")
    try:
        study, frame = generate_uid(), generate_uid()
        series_uid = generate_uid()
        plain = os.path.join(work, "plain")
        names = write_series(plain, vhm, range(100, 140), series_uid, study, frame, "HEAD 1.25", seed=8)
        check_round_trip("uncompressed", plain, tools, work)

        jpeg = os.path.join(work, "jpeg")
        os.makedirs(jpeg)
        for n in names:
            run([gdcmconv, "--jpeg", os.path.join(plain, n), os.path.join(jpeg, n)])
        syntax = pydicom.dcmread(os.path.join(jpeg, names[0])).file_meta.TransferSyntaxUID
        if syntax != JPEG_LOSSLESS_SV1:
            fail(f"gdcmconv --jpeg wrote transfer syntax {syntax}, expected JPEG lossless {JPEG_LOSSLESS_SV1}")
        check_round_trip("jpeg-lossless", jpeg, tools, work)

        # The other native syntaxes (wvol reads their pixels itself, not through GDCM).
        crop = vhm[:, 192:320, 192:320]
        for label, syntax in (("implicit-little", ImplicitVRLittleEndian), ("explicit-big", ExplicitVRBigEndian)):
            d = os.path.join(work, label)
            write_series(d, crop, range(100, 110), generate_uid(), study, frame, "HEAD " + label, seed=4,
                         syntax=syntax)
            if pydicom.dcmread(os.path.join(d, os.listdir(d)[0])).file_meta.TransferSyntaxUID != syntax:
                fail(f"{label}: pydicom did not write transfer syntax {syntax}")
            check_round_trip(label, d, tools, work)

        # Two series in one directory: refused with a listing, then chosen by UID.
        two = os.path.join(work, "two")
        uid_a, uid_b = generate_uid(), generate_uid()
        write_series(two, crop, range(110, 116), uid_a, study, frame, "HEAD A", seed=1)
        write_series(two, crop, range(120, 124), uid_b, study, frame, "HEAD B", seed=2)
        out = os.path.join(work, "two.wvol")
        p = run([os.path.join(tools, "wvol-encode"), two, "-o", out, "--lossless", "-q"], expect_ok=False)
        if p.returncode == 0:
            fail("two series: wvol-encode succeeded without --series")
        for uid, count in ((uid_a, 6), (uid_b, 4)):
            if f"{uid} ({count} slices" not in p.stderr:
                fail(f"two series: the error does not list {uid} with {count} slices:\n{p.stderr}")
        if "--series" not in p.stderr:
            fail(f"two series: the error does not point to --series:\n{p.stderr}")
        run([os.path.join(tools, "wvol-encode"), two, "-o", out, "--lossless", "-q", "--series", uid_b])
        run([os.path.join(tools, "wvol-decode"), out, "-o", os.path.join(work, "two.nrrd"), "-q"])
        got, _ = read_nrrd(os.path.join(work, "two.nrrd"))
        if got.shape != (4, 128, 128):
            fail(f"two series: --series {uid_b} gave {got.shape} (z, y, x), expected (4, 128, 128)")
        print(f"interop dicom: two series: refused with both listed; --series chose {got.shape[0]} slices")

        # A missing slice: the gap is reported, the encode still succeeds.
        gap = os.path.join(work, "gap")
        gap_names = write_series(gap, crop, range(100, 110), generate_uid(), study, frame, "HEAD GAP", seed=3)
        os.remove(os.path.join(gap, gap_names[4]))  # instance 5
        p = run([os.path.join(tools, "wvol-encode"), gap, "-o", os.path.join(work, "gap.wvol"), "--lossless", "-q"])
        if "gap of 2.5 mm" not in p.stderr or "1 slice missing" not in p.stderr:
            fail(f"missing slice: wvol-encode did not warn about the 2.5 mm gap:\n{p.stderr}")
        print("interop dicom: missing slice: warned: " + p.stderr.strip().splitlines()[0])

        # The same series read on: the z spacing is the median gap, not the mean, and the
        # warning names the four slices beyond the gap, which that grid displaces.
        if "median 1.25 mm used; slices 6, 7, 8 and 9 of 9 (" not in p.stderr:
            fail(f"uneven spacing: wvol-encode did not name the displaced slices:\n{p.stderr}")
        run([os.path.join(tools, "wvol-decode"), os.path.join(work, "gap.wvol"), "-o", os.path.join(work, "gap.nrrd"),
             "-q"])
        _, fields = read_nrrd(os.path.join(work, "gap.nrrd"))
        if not np.allclose(vectors(fields["space directions"])[2], [0, 0, SLICE_GAP], atol=1e-6):
            fail(f"uneven spacing: space directions {fields['space directions']}, expected z {SLICE_GAP} mm")
        print(f"interop dicom: uneven spacing: z spacing the median gap, {SLICE_GAP} mm")

        # One slice file given alone, under its own name (no extension): a one-slice volume.
        one_file = os.path.join(plain, names[0])
        p = run([os.path.join(tools, "wvol-encode"), one_file, "-o", os.path.join(work, "one.wvol"), "--lossless"])
        if "z spacing is its SliceThickness, 1.25 mm" not in p.stderr:
            fail(f"one file: wvol-encode did not note the one-slice reading:\n{p.stderr}")
        run([os.path.join(tools, "wvol-decode"), os.path.join(work, "one.wvol"), "-o", os.path.join(work, "one.nrrd"),
             "-q"])
        got, fields = read_nrrd(os.path.join(work, "one.nrrd"))
        ds = pydicom.dcmread(one_file)
        want = ds.pixel_array.astype(np.float64) * float(ds.RescaleSlope) + float(ds.RescaleIntercept)
        if got.shape != (1,) + want.shape or np.abs(got[0].astype(np.float64) - want).max() != 0:
            fail(f"one file: wvol {got.shape} voxels differ from pydicom's {want.shape} slice")
        origin = vectors(fields["space origin"])[0]
        if not np.allclose(origin, [float(v) for v in ds.ImagePositionPatient], atol=1e-6):
            fail(f"one file: space origin {origin}, expected its IPP {list(ds.ImagePositionPatient)}")
        print(f"interop dicom: one file: {got.shape[2]}x{got.shape[1]}x1 exact, z spacing its SliceThickness")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
