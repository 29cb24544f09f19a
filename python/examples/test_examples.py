#!/usr/bin/env python3
"""Runs every example of python/examples on small generated inputs and checks what it wrote.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/test_examples.py

Each example runs as a subprocess (sys.executable), in a temporary folder; its outputs are
then opened with wvol and compared with what the inputs hold, independently of the
example's own checks; with WVOL_TOOL set, the converters' files are also compared with what
`wvol encode` makes of the same input. Exit status: 0 pass, 1 fail, 77 skip (numpy,
nibabel, pydicom, imageio or PIL missing). ctest runs it as python_examples.
"""
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
NEEDED = ("numpy", "nibabel", "pydicom", "imageio", "PIL")

missing = [m for m in NEEDED if importlib.util.find_spec(m) is None]
if missing:
    print(f"skip: the examples need {', '.join(missing)} (not importable by {sys.executable})")
    sys.exit(77)

import nibabel as nib  # noqa: E402
import numpy as np  # noqa: E402
import pydicom  # noqa: E402
from pydicom.dataset import FileDataset, FileMetaDataset  # noqa: E402
from PIL import Image  # noqa: E402
try:
    import wvol  # noqa: E402
except ImportError as e:  # a failure, not a skip: the module is what is under test
    print(f"FAIL: cannot import wvol ({e}); PYTHONPATH should hold build/python")
    sys.exit(1)


def run(script, *args, rc=0):
    """Runs an example; its output, after checking its exit status is `rc`."""
    p = subprocess.run([sys.executable, os.path.join(HERE, script), *map(str, args)], capture_output=True,
                       text=True, timeout=120)
    out = p.stdout + p.stderr
    if p.returncode != rc:
        raise AssertionError(f"{script} exited {p.returncode}, expected {rc}:\n{out}")
    return out


def same_as_tool(source, path, tmp):
    """With WVOL_TOOL set: `wvol encode` (the C++ readers) must give `path`'s geometry and values."""
    tool = os.environ.get("WVOL_TOOL")
    if not tool or not os.path.exists(tool):
        print(f"      (no WVOL_TOOL: {os.path.basename(path)} not compared with `wvol encode`)")
        return
    p = subprocess.run([tool, "encode", source, "-o", f"{tmp}/tool.wvol", "--lossless", "-q", "-f"],
                       capture_output=True, text=True, timeout=60)
    if "no DICOM support" in p.stderr:  # a build without GDCM
        print(f"      ({tool} reads no DICOM: {os.path.basename(path)} not compared with it)")
        return
    check(p.returncode == 0, f"wvol encode {source} failed:\n{p.stdout}{p.stderr}")
    a, b = wvol.open(f"{tmp}/tool.wvol"), wvol.open(path)
    check(a.shape == b.shape and np.allclose(a.affine, b.affine, atol=1e-4),
          f"`wvol encode` places {source} otherwise:\n{a.affine}\nthe example:\n{b.affine}")
    check(np.array_equal(np.asarray(a), np.asarray(b)), f"`wvol encode` reads other values from {source}")
    print(f"      {os.path.basename(path)}: the geometry and values `wvol encode` gives")


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def import_example(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(HERE, name + ".py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rotation():
    """An oblique rotation with exact decimal entries (3-4-5 and 7-24-25 triangles)."""
    rz = np.array([[0.6, -0.8, 0], [0.8, 0.6, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, 0.28, -0.96], [0, 0.96, 0.28]])
    return rz @ rx


def smooth(shape, rng):
    """Smooth int16-range values (lossy coding keeps them well), with a little noise."""
    grids = np.meshgrid(*[np.linspace(0, 3, n) for n in shape], indexing="ij")
    return 800 * np.sin(grids[0]) * np.cos(grids[1]) + 300 * grids[2] + rng.normal(0, 3, shape)


def test_nifti(tmp):
    rng = np.random.default_rng(1)
    ijk_shape = (40, 28, 18)  # nibabel's (i, j, k): x, y, z
    affine = np.eye(4)
    affine[:3, :3] = rotation() @ np.diag([0.9, 1.3, 2.5])
    affine[:3, 3] = (-40.5, 22.25, 13.0)
    data = np.rint(smooth(ijk_shape, rng)).astype(np.int16)
    nib.save(nib.Nifti1Image(data, affine), f"{tmp}/t1.nii.gz")
    out = run("nifti_to_wvol.py", f"{tmp}/t1.nii.gz", f"{tmp}/t1.wvol")
    check("geometry ok" in out, f"no geometry check in the output:\n{out}")

    v = wvol.open(f"{tmp}/t1.wvol")
    zyx = affine[:, [2, 1, 0, 3]]
    check(v.shape == ijk_shape[::-1] and v.dtype == np.int16, f"{v.shape} {v.dtype}")
    check(np.allclose(v.affine, zyx, atol=1e-6), f"affine\n{v.affine}\nexpected\n{zyx}")
    check(not np.allclose(v.affine, affine, atol=1e-3), "this affine cannot tell (i, j, k) from (z, y, x)")
    check(np.allclose(v.spacing, (2.5, 1.3, 0.9)) and np.allclose(v.origin, (40.5, -22.25, 13.0)),
          f"spacing {v.spacing}, origin (LPS) {v.origin}")
    for i, j, k in rng.integers(0, 18, size=(5, 3)):  # nibabel's voxel (i, j, k) is wvol's [k, j, i]
        check(np.allclose(v.affine @ (k, j, i, 1), affine @ (i, j, k, 1)), f"voxel {(i, j, k)} misplaced")
    m = wvol.metrics(data.T, v)
    check(m["psnr_db"] > 30, f"PSNR {m['psnr_db']:.1f} dB: the values are not the NIfTI's")
    # The example's own check must catch a wrong affine: nibabel's (i, j, k) one.
    example = import_example("nifti_to_wvol")
    check(example.geometry_matches(f"{tmp}/t1.wvol", zyx), "geometry_matches refuses the right affine")
    check(not example.geometry_matches(f"{tmp}/t1.wvol", affine), "geometry_matches takes a wrong affine")

    # Scaled integers become float32 values raw * slope + inter (lossless: exactly).
    img = nib.Nifti1Image(data, affine)
    img.header.set_slope_inter(0.5, -10)
    nib.save(img, f"{tmp}/scaled.nii")
    out = run("nifti_to_wvol.py", f"{tmp}/scaled.nii", f"{tmp}/scaled.wvol", "--lossless")
    check("float32" in out and "geometry ok" in out, out)
    same_as_tool(f"{tmp}/scaled.nii", f"{tmp}/scaled.wvol", tmp)
    s = wvol.open(f"{tmp}/scaled.wvol")
    check(s.dtype == np.float32 and s.lossless, f"{s.dtype} lossless={s.lossless}")
    check(np.array_equal(np.asarray(s), (data.T * 0.5 - 10).astype(np.float32)), "scaled values differ")

    nib.save(nib.Nifti1Image(data.astype(np.int32), affine), f"{tmp}/i32.nii")
    out = run("nifti_to_wvol.py", f"{tmp}/i32.nii", f"{tmp}/i32.wvol", rc=1)
    check("int32" in out and "Traceback" not in out and not os.path.exists(f"{tmp}/i32.wvol"), out)


def write_slice(path, pixels, position, row, col, instance, series_uid):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = pydicom.uid.CTImageStorage
    meta.MediaStorageSOPInstanceUID = pydicom.uid.generate_uid()
    meta.TransferSyntaxUID = pydicom.uid.ExplicitVRLittleEndian
    ds = FileDataset(path, {}, file_meta=meta, preamble=b"\0" * 128)
    ds.is_little_endian, ds.is_implicit_VR = True, False
    ds.SOPClassUID, ds.SOPInstanceUID = meta.MediaStorageSOPClassUID, meta.MediaStorageSOPInstanceUID
    ds.Modality, ds.PatientName, ds.SeriesInstanceUID = "CT", "Test^Oblique", series_uid
    ds.InstanceNumber = instance
    ds.ImagePositionPatient = [f"{p:.4f}" for p in position]
    ds.ImageOrientationPatient = [f"{d:g}" for d in (*row, *col)]
    ds.PixelSpacing = ["0.8", "0.6"]  # between rows (y), between columns (x)
    ds.RescaleSlope, ds.RescaleIntercept = "1", "-1024"
    ds.Rows, ds.Columns = pixels.shape
    ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
    ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 0
    ds.PixelData = pixels.astype("<u2").tobytes()
    ds.save_as(path, write_like_original=False)


def test_dicom(tmp):
    rng = np.random.default_rng(2)
    r = rotation()
    row, col, normal = r[:, 0], r[:, 1], r[:, 2]  # normal = row x col
    first, n = np.array([-120.5, 35.25, 410.0]), 12
    raw = rng.integers(0, 3000, size=(n, 24, 32)).astype(np.uint16)  # (z, y, x); stored = HU + 1024
    series = f"{tmp}/series"
    os.makedirs(series)
    order = rng.permutation(n)  # file names in another order than the positions
    uid = pydicom.uid.generate_uid()
    for k in range(n):
        write_slice(f"{series}/IM{order[k]:04d}", raw[k], first + 2.5 * k * normal, row, col, n - k, uid)
    with open(f"{series}/README.txt", "w") as f:
        f.write("not DICOM: skipped\n")
    out = run("dicom_to_wvol.py", series, f"{tmp}/ct.wvol", "--lossless")

    v = wvol.open(f"{tmp}/ct.wvol")
    check(v.shape == (12, 24, 32) and v.dtype == np.int16, f"{v.shape} {v.dtype}\n{out}")
    check(np.allclose(v.spacing, (2.5, 0.8, 0.6)), f"spacing {v.spacing}")
    check(np.allclose(v.origin, first, atol=1e-4), f"origin {v.origin}, expected {first}")
    direction = np.column_stack([normal, col, row])
    check(np.allclose(v.direction, direction, atol=1e-6), f"direction\n{v.direction}\nexpected\n{direction}")
    hu = raw.astype(np.int16) - 1024
    check(np.array_equal(np.asarray(v), hu), "HU values differ from what was written")
    # Pixel (j, i) of slice k sits at ImagePositionPatient_k + j * dy * col + i * dx * row.
    for k, j, i in ((0, 0, 0), (11, 23, 31), (5, 7, 30)):
        lps = first + 2.5 * k * normal + 0.8 * j * col + 0.6 * i * row
        check(np.allclose(v.affine @ (k, j, i, 1), (-lps[0], -lps[1], lps[2], 1), atol=1e-4),
              f"voxel {(k, j, i)} misplaced")

    same_as_tool(series, f"{tmp}/ct.wvol", tmp)

    os.remove(f"{series}/IM{order[5]:04d}")  # a gap: the spacing is no longer uniform
    out = run("dicom_to_wvol.py", series, f"{tmp}/gap.wvol", rc=1)
    check("not uniform" in out and "Traceback" not in out and not os.path.exists(f"{tmp}/gap.wvol"), out)


def test_slice_loop(tmp):
    out = run("slice_loop.py", "--size", 64, "--work", tmp, "--regions", 20)
    check("encoded" in out and "axial slices" in out and "regions" in out and "MB/s" in out, out)
    path = f"{tmp}/head_64_keep7.wvol"
    check(sorted(os.listdir(tmp)) == ["head_64_keep7.wvol"], f"left behind: {os.listdir(tmp)}")
    v = wvol.open(path)
    check(v.shape == (64, 64, 64) and v.dtype == np.int16 and v.keep == 7, repr(v))
    air, brain, bone = int(v[0, 0, 0]), int(v[32, 48, 32]), int(v[32, 32].max())  # lossy: near -1000, 32, 960
    check(abs(air + 1000) < 20 and abs(brain - 32) < 20 and bone > 500,
          f"air {air}, brain {brain}, bone {bone}")
    check(np.allclose(v.direction[:, 0], (0, 0, 1)), f"array axis z is not superior: {v.direction}")
    out = run("slice_loop.py", "--size", 64, "--work", tmp, "--regions", 20)
    check("reusing" in out and "encoded" not in out, out)


def test_turntable(tmp):
    # Asymmetric (an off-centre ball beside an ellipsoid), so that frames of the turn differ.
    z, y, x = np.meshgrid(*[np.linspace(-1, 1, 40)] * 3, indexing="ij")
    inside = ((x / 0.5) ** 2 + (y / 0.7) ** 2 + (z / 0.8) ** 2 < 1) | ((x - 0.6) ** 2 + y ** 2 + z ** 2 < 0.1)
    volume = np.where(inside, 40, -1000).astype(np.int16)
    wvol.encode(volume, f"{tmp}/blob.wvol", direction=np.eye(3)[:, ::-1])
    out = run("turntable_gif.py", f"{tmp}/blob.wvol", f"{tmp}/turn.gif", "--frames", 3, "--size", 48)
    check("ms per frame" in out, out)
    gif = Image.open(f"{tmp}/turn.gif")
    check(gif.n_frames == 3 and gif.size == (48, 48), f"{gif.n_frames} frames of {gif.size}")
    frames = []
    for f in range(gif.n_frames):
        gif.seek(f)
        frames.append(np.asarray(gif.convert("RGB"), dtype=int))
    check(all(f.max() > 100 and (f.sum(axis=2) == 0).mean() > 0.2 for f in frames),
          "frames blank, or not over black")
    check(np.abs(frames[0] - frames[1]).sum(axis=2).astype(bool).mean() > 0.02, "the volume did not turn")


def main():
    failed = 0
    start = time.perf_counter()
    for test in (test_nifti, test_dicom, test_slice_loop, test_turntable):
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix=f"wvol_{test.__name__}_") as tmp:
            try:
                test(tmp)
                print(f"ok    {test.__name__} ({time.perf_counter() - t0:.1f} s)")
            except Exception:
                failed += 1
                print(f"FAIL  {test.__name__} ({time.perf_counter() - t0:.1f} s)\n{traceback.format_exc()}")
    print(f"{4 - failed} of 4 passed in {time.perf_counter() - start:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
