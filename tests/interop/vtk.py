#!/usr/bin/env python3
"""Interop with VTK (on Debian 12, python3-paraview's VTK 9.2): MetaImage and NRRD written
by wvol-decode read by VTK's readers, and MetaImage written by vtkMetaImageWriter read by
wvol-encode.

Usage: vtk.py TOOLDIR DATADIR. Exits 0 on pass, 1 on a difference (printed), 77 when
vtk, numpy or a data file is missing. VTK 9.1's MetaImage reader ignores TransformMatrix,
so directions are checked in the header text wvol writes, against a hand-written
ITK-style header.
"""
import os
import shutil
import sys
import tempfile

try:
    import numpy as np
    from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkIOImage import vtkMetaImageReader, vtkMetaImageWriter, vtkNrrdReader

    from interop_common import data_files, read_nrrd_numpy, script_context, write_nrrd
except ImportError as e:
    print(f"interop vtk: skipped: cannot import {e.name} ({e})")
    sys.exit(77)

TOOLS, DATA, fail, run = script_context("vtk", sys.argv)


def vtk_read(reader_class, path):
    """(array z,y,x, spacing, origin) as a VTK reader sees the file."""
    r = reader_class()
    r.SetFileName(path)
    r.Update()
    im = r.GetOutput()
    x, y, z = im.GetDimensions()
    if x * y * z == 0:
        raise RuntimeError(f"{reader_class.__name__} could not read {os.path.basename(path)}")
    a = vtk_to_numpy(im.GetPointData().GetScalars()).reshape(z, y, x)
    return a, im.GetSpacing(), im.GetOrigin()


def header_fields(path):
    """The "Key = Value" lines of a MetaImage header."""
    fields = {}
    with open(path, "rb") as f:
        for raw in f:
            key, _, value = raw.decode("latin-1").partition("=")
            fields[key.strip()] = value.strip()
            if key.strip() == "ElementDataFile":
                break
    return fields


def compare(case, got, want, spacing=None, want_spacing=None, origin=None, want_origin=None):
    """Prints the case's summary line; records a failure for any difference."""
    ok = True
    if got.shape != want.shape or got.dtype.kind != want.dtype.kind or got.itemsize != want.itemsize:
        fail(f"{case}: read {got.shape} {got.dtype}, expected {want.shape} {want.dtype}")
        return
    diff = int(np.max(np.abs(got.astype(np.int64) - want.astype(np.int64)))) if got.size else 0
    geometry = []
    for what, value, want_value in (("spacing", spacing, want_spacing), ("origin", origin, want_origin)):
        if value is None:
            continue
        d = max(abs(a - b) for a, b in zip(value, want_value))
        geometry.append(f"{what} {tuple(value)} (|d| {d:.3g})")
        if d > 1e-9:
            fail(f"{case}: {what} {tuple(value)}, expected {tuple(want_value)}")
            ok = False
    if diff != 0:
        fail(f"{case}: voxels differ, max |difference| {diff}")
        ok = False
    print(f"{'ok  ' if ok else 'FAIL'} {case}: {got.size} voxels, max |difference| {diff}, {', '.join(geometry)}")


def wvol_to_vtk(tmp, name, source, array, spacing):
    """wvol-encode --lossless, wvol-decode to .mha, .mhd and .nrrd, read each with VTK."""
    packed = os.path.join(tmp, name + ".wvol")
    run("wvol-encode", source, "-o", packed, "--lossless")
    for ext, reader in ((".mha", vtkMetaImageReader), (".mhd", vtkMetaImageReader), (".nrrd", vtkNrrdReader)):
        out = os.path.join(tmp, name + "-out" + ext)
        run("wvol-decode", packed, "-o", out)
        got, got_spacing, got_origin = vtk_read(reader, out)
        compare(f"wvol -> {reader.__name__} {name}{ext}", got, array, got_spacing, spacing,
                got_origin, (0.0, 0.0, 0.0))


def vtk_to_wvol(tmp, array, spacing, reference_raw):
    """vtkMetaImageWriter output (non-zero origin) through wvol-encode, decoded back."""
    origin = (-50.5, 20.0, 7.25)
    image = vtkImageData()
    z, y, x = array.shape
    image.SetDimensions(x, y, z)
    image.SetSpacing(*spacing)
    image.SetOrigin(*origin)
    image.GetPointData().SetScalars(numpy_to_vtk(array.ravel(), deep=True))
    for ext in (".mha", ".mhd"):
        for compressed in (False, True):
            name = f"vtk-{'z' if compressed else 'raw'}{ext[1:]}"
            path = os.path.join(tmp, name + ext)
            w = vtkMetaImageWriter()
            w.SetFileName(path)
            if ext == ".mhd":
                w.SetRAWFileName(os.path.join(tmp, name + (".zraw" if compressed else ".raw")))
            w.SetCompression(compressed)
            w.SetInputData(image)
            w.Write()
            packed = os.path.join(tmp, name + ".wvol")
            run("wvol-encode", path, "-o", packed, "--lossless")
            back = os.path.join(tmp, name + "-back.nrrd")
            run("wvol-decode", packed, "-o", back)
            # vtkMetaImageWriter stores spacing in single precision (3.2 as
            # 3.2000000476837158): the file's own numbers are what must come back.
            fields = header_fields(path)
            file_spacing = [float(v) for v in fields["ElementSpacing"].split()]
            file_origin = [float(v) for v in fields["Offset"].split()]
            got, got_spacing, got_origin = vtk_read(vtkNrrdReader, back)
            compare(f"vtkMetaImageWriter {ext} {'zlib' if compressed else 'raw'} -> wvol -> .nrrd", got, array,
                    got_spacing, file_spacing, got_origin, file_origin)
            if max(abs(a - b) for a, b in zip(file_origin, origin)) > 1e-6:
                fail(f"{name}{ext}: vtkMetaImageWriter wrote Offset {file_origin}, expected {origin}")
            # The same decoded voxels as wvol-encode of the source NRRD.
            raw = os.path.join(tmp, name + "-back.raw")
            run("wvol-decode", packed, "-o", raw)
            with open(raw, "rb") as f, open(reference_raw, "rb") as g:
                if f.read() != g.read():
                    fail(f"{name}{ext}: decoded voxels differ from those of the NRRD's encode")


def itk_direction(tmp, array):
    """An ITK-style oblique header: wvol keeps its TransformMatrix and Offset."""
    c, s = 3 ** 0.5 / 2, 0.5
    matrix = [c, s, 0.0, -s, c, 0.0, 0.0, 0.0, -1.0]  # axis 0's direction, then 1's, then 2's
    offset = [-101.25, 33.5, 12.0]
    z, y, x = array.shape
    header = ("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
              "CompressedData = False\nTransformMatrix = " + " ".join(map(repr, matrix)) + "\n"
              "Offset = " + " ".join(map(repr, offset)) + "\nCenterOfRotation = 0 0 0\n"
              "AnatomicalOrientation = RAS\nElementSpacing = 0.5 0.75 2\n"
              f"DimSize = {x} {y} {z}\nElementType = MET_SHORT\nElementDataFile = LOCAL\n")
    src = os.path.join(tmp, "itk-oblique.mha")
    with open(src, "wb") as f:
        f.write(header.encode() + array.astype("<i2").tobytes())
    packed = os.path.join(tmp, "itk-oblique.wvol")
    run("wvol-encode", src, "-o", packed, "--lossless")
    out = os.path.join(tmp, "itk-oblique-out.mha")
    run("wvol-decode", packed, "-o", out)
    fields = header_fields(out)
    got_matrix = [float(v) for v in fields.get("TransformMatrix", "").split()]
    got_offset = [float(v) for v in fields.get("Offset", "").split()]
    dm = max((abs(a - b) for a, b in zip(got_matrix, matrix)), default=float("inf"))
    do = max((abs(a - b) for a, b in zip(got_offset, offset)), default=float("inf"))
    if len(got_matrix) != 9 or dm > 1e-12:
        fail(f"ITK oblique .mha: TransformMatrix {fields.get('TransformMatrix')}, expected {matrix}")
    if len(got_offset) != 3 or do > 1e-9:
        fail(f"ITK oblique .mha: Offset {fields.get('Offset')}, expected {offset}")
    got, got_spacing, got_origin = vtk_read(vtkMetaImageReader, out)
    compare("ITK-style oblique .mha -> wvol -> .mha", got, array, got_spacing, (0.5, 0.75, 2.0), got_origin,
            offset)
    print(f"     TransformMatrix max |difference| {dm:.3g}, Offset max |difference| {do:.3g}")


def main():
    headsq, cthead = data_files("vtk", DATA, "headsq.nrrd", "cthead.nhdr")
    tmp = tempfile.mkdtemp(prefix="wvol-interop-vtk.")
    try:
        head, head_spacing = read_nrrd_numpy(headsq)
        ct, ct_spacing = read_nrrd_numpy(cthead)
        crop = ct[30:70, 40:200, 50:210]  # u16, 160x160x40
        crop_path = os.path.join(tmp, "cthead-crop.nrrd")
        write_nrrd(crop_path, crop, ct_spacing)
        reference = os.path.join(tmp, "headsq-reference.raw")

        def source_by_vtk():
            # headsq.nrrd says "space: 3D-left-handed", which vtkNrrdReader turns
            # right-handed by reversing y; the files wvol writes have no such line.
            got, got_spacing, _ = vtk_read(vtkNrrdReader, headsq)
            compare("vtkNrrdReader headsq.nrrd (the source itself, y reversed)", got[:, ::-1], head,
                    got_spacing, head_spacing)

        def reference_decode():
            run("wvol-encode", headsq, "-o", os.path.join(tmp, "reference.wvol"), "--lossless")
            run("wvol-decode", os.path.join(tmp, "reference.wvol"), "-o", reference)

        cases = [
            source_by_vtk,
            lambda: wvol_to_vtk(tmp, "headsq", headsq, head, head_spacing),
            lambda: wvol_to_vtk(tmp, "cthead-crop", crop_path, crop, ct_spacing),
            reference_decode,
            lambda: vtk_to_wvol(tmp, head, head_spacing, reference),
            lambda: itk_direction(tmp, head[20:52, 10:50, 8:56]),
        ]
        for case in cases:
            try:
                case()
            except (RuntimeError, OSError) as e:  # a tool failed: the other cases still run
                fail(str(e))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return fail.summary()


if __name__ == "__main__":
    sys.exit(main())
