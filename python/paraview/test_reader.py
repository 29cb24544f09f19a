"""Headless test of the ParaView wvol reader plugin (wvol_reader.py beside this file).

    WVOL_VHM_HEAD_WVOL=/tmp/vhm_head_keep7.wvol PYTHONPATH=build/python \
        xvfb-run -a pvpython python/paraview/test_reader.py

Checks, against wvol's own answers: vhm_head at Level 1 (extent, spacing, origin, world
positions by the affine, every value, the pipeline keys), a RegionOfInterest and a clamped
one, the file kept open across a Level change, an anisotropic rotated volume (where x/z
mix-ups show), bad files / region / Level failing with an error and no crash, and an
offscreen slice render that is not blank. Exit status: 0 pass, 1 fail (each failure
printed), 77 skip (no fixture file).
"""

import contextlib
import inspect
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
FAILURES = []


def check(ok, what):
    if not ok:
        FAILURES.append(what)
        print("FAIL:", what)


def close(a, b):
    return len(a) == len(b) and all(abs(x - y) < 1e-9 for x, y in zip(a, b))


@contextlib.contextmanager
def captured_stderr(sink):
    """VTK writes its errors to fd 2 from C++; capture that, not sys.stderr."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+") as f:
        os.dup2(f.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            f.seek(0)
            sink.append(f.read())


def load_plugin():
    # Debian's ParaView 5.11.0 imports inspect.getargspec, gone in Python 3.11; without
    # this every Python plugin fails to load (see wvol_reader.py's docstring).
    if not hasattr(inspect, "getargspec"):
        inspect.getargspec = inspect.getfullargspec
    from paraview import simple
    simple.LoadPlugin(os.path.join(HERE, "wvol_reader.py"), ns=globals())
    return simple


def new_reader(**properties):
    return globals()["wvolreader"](**properties)  # LoadPlugin defined it here


def fetch(simple, reader):
    reader.UpdatePipeline()
    return simple.servermanager.Fetch(reader)


def values_of(image):
    """The point scalars as a (z, y, x) array, VTK's x-fastest order."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    nx, ny, nz = image.GetDimensions()
    return vtk_to_numpy(image.GetPointData().GetScalars()).reshape(nz, ny, nx)


def world_of(volume, k, j, i):
    """LPS position of voxel (k, j, i) by wvol's affine (RAS), independent of the reader."""
    import numpy as np
    ras = np.asarray(volume.affine) @ [k, j, i, 1.0]
    return (-ras[0], -ras[1], ras[2])


def check_geometry(image, lvl, extent, what):
    nz, ny, nx = lvl.shape
    x0, x1, y0, y1, z0, z1 = extent
    check(image.GetExtent() == extent, "%s: extent %s != %s" % (what, image.GetExtent(), extent))
    check(image.GetDimensions() == (x1 - x0 + 1, y1 - y0 + 1, z1 - z0 + 1), "%s: dims %s" % (what, image.GetDimensions()))
    check(close(image.GetSpacing(), lvl.spacing[::-1]), "%s: spacing %s, want %s" % (what, image.GetSpacing(), lvl.spacing[::-1]))
    check(close(image.GetOrigin(), lvl.origin), "%s: origin %s, want %s" % (what, image.GetOrigin(), lvl.origin))
    for i, j, k in ((x0, y0, z0), (x1, y1, z1), (x1, y0, z1)):
        got = [0.0, 0.0, 0.0]
        image.TransformIndexToPhysicalPoint(i, j, k, got)
        want = world_of(lvl, k, j, i)
        check(close(got, want), "%s: voxel (%d %d %d) at %s, want %s" % (what, i, j, k, got, want))


def check_pipeline(reader, image, what):
    """The keys RequestInformation set, which downstream filters plan with, match the data."""
    from vtkmodules.vtkCommonDataModel import vtkDataObject
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as SDDP
    info = reader.GetClientSideObject().GetOutputInformation(0)
    direction = [image.GetDirectionMatrix().GetElement(r, c) for r in range(3) for c in range(3)]
    for key, want in ((SDDP.WHOLE_EXTENT(), image.GetExtent()), (vtkDataObject.SPACING(), image.GetSpacing()),
                      (vtkDataObject.ORIGIN(), image.GetOrigin()), (vtkDataObject.DIRECTION(), direction)):
        got = info.Get(key)
        check(got is not None and close(got, want), "%s: pipeline %s %s, data %s" % (what, key.GetName(), got, want))


def check_values(image, lvl, extent, what):
    import numpy as np
    x0, x1, y0, y1, z0, z1 = extent
    scalars = image.GetPointData().GetScalars()
    check(scalars is not None and scalars.GetName() == "values", "%s: no active scalars 'values'" % what)
    if scalars is None:
        return
    for i, j, k in ((x0, y0, z0), (x1, y1, z1), ((x0 + x1) // 2, y0 + (y1 - y0) // 3, (z0 + z1) // 2), (x1, y0, z0)):
        got, want = image.GetScalarComponentAsDouble(i, j, k, 0), float(lvl[k, j, i])
        check(got == want, "%s: value at (%d %d %d) %s, want %s" % (what, i, j, k, got, want))
    want = lvl[z0:z1 + 1, y0:y1 + 1, x0:x1 + 1]
    got = values_of(image)
    check(got.dtype == want.dtype and np.array_equal(got, want), "%s: values differ from wvol's" % what)


def whole(lvl):
    nz, ny, nx = lvl.shape
    return (0, nx - 1, 0, ny - 1, 0, nz - 1)


def test_level(simple, path, vol):
    reader = simple.OpenDataFile(path)
    check(reader is not None and reader.GetXMLName() == "WvolReader", "OpenDataFile did not pick the wvol reader")
    reader.Level = 1
    image, lvl = fetch(simple, reader), vol.level(1)
    check_geometry(image, lvl, whole(lvl), "level 1")
    check_pipeline(reader, image, "level 1")
    check_values(image, lvl, whole(lvl), "level 1")
    return reader


def test_region(simple, reader, vol):
    lvl = vol.level(1)
    roi = (30, 93, 100, 140, 50, 61)
    reader.RegionOfInterest = list(roi)
    image = fetch(simple, reader)
    check_geometry(image, lvl, roi, "region")
    check_pipeline(reader, image, "region")
    check_values(image, lvl, roi, "region")
    reader.RegionOfInterest = [-5, 10 ** 6, -1, -1, 60, 60]  # clamped: a warning, x whole
    image = fetch(simple, reader)
    check(image.GetExtent() == (0, lvl.shape[2] - 1, 0, lvl.shape[1] - 1, 60, 60), "clamped region: extent %s" % (image.GetExtent(),))
    reader.RegionOfInterest = [-1] * 6


def test_keeps_file_open(reader):
    algorithm = reader.GetClientSideObject()
    opened = getattr(algorithm, "_volume", None)
    reader.Level = 2
    reader.UpdatePipeline()
    check(opened is not None and algorithm._volume is opened, "changing Level reopened the file")
    reader.Level = 1


def test_oriented(simple, tmp):
    """Anisotropic spacing and a rotated frame, where any x/z mix-up shows."""
    import numpy as np
    import wvol
    c, s = np.cos(0.5), np.sin(0.5)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    array = np.arange(21 * 26 * 35, dtype=np.float32).reshape(21, 26, 35)
    path = os.path.join(tmp, "oriented.wvol")
    wvol.encode(array, path, lossless=True, spacing=(2.5, 0.7, 0.4), origin=(10.0, -20.0, 30.0), direction=rotation)
    vol = wvol.open(path)
    reader = new_reader(FileName=path)
    for level in (0, 1):
        reader.Level = level
        image, lvl = fetch(simple, reader), vol.level(level)
        check_geometry(image, lvl, whole(lvl), "oriented level %d" % level)
        check_pipeline(reader, image, "oriented level %d" % level)
        check_values(image, lvl, whole(lvl), "oriented level %d" % level)
    simple.Delete(reader)


def test_bad_inputs(simple, tmp, good):
    bad = os.path.join(tmp, "truncated.wvol")
    with open(good, "rb") as src, open(bad, "wb") as dst:
        dst.write(src.read(4096))
    # The errors come as soon as the proxy exists (ParaView asks for the information then).
    for name in (bad, os.path.join(tmp, "missing.wvol")):
        text = []
        with captured_stderr(text):
            reader = new_reader(FileName=name)
            image = fetch(simple, reader)
        check(image.GetNumberOfPoints() == 0, "bad file %s gave %d points" % (name, image.GetNumberOfPoints()))
        check("cannot open '%s'" % name in text[0], "bad file %s: no error naming it in %r" % (name, text[0][:300]))
        simple.Delete(reader)
    text = []
    with captured_stderr(text):
        reader = new_reader(FileName=good, Level=1, RegionOfInterest=[500, 600, 0, 10, 0, 10])
        image = fetch(simple, reader)
    check(image.GetNumberOfPoints() == 0 and "RegionOfInterest x 500..600" in text[0], "empty region: %r" % text[0][:300])
    simple.Delete(reader)
    text = []
    with captured_stderr(text):  # the int range domain binds the GUI only, not scripts
        reader = new_reader(FileName=good, Level=3)
        image = fetch(simple, reader)
    check(image.GetNumberOfPoints() == 0 and "Level 3 is not" in text[0], "Level 3: %r" % text[0][:300])
    simple.Delete(reader)


def test_render(simple, reader, tmp):
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOImage import vtkPNGReader
    view = simple.CreateView("RenderView")
    view.OrientationAxesVisibility = 0
    display = simple.Show(reader, view)
    display.SetRepresentationType("Slice")
    simple.ColorBy(display, ("POINTS", "values"))
    display.RescaleTransferFunctionToDataRange(True)
    view.ResetCamera()
    png = os.path.join(tmp, "slice.png")
    simple.SaveScreenshot(png, view, ImageResolution=[320, 240])
    # Left to exit, the view's teardown fails in Xvfb (GLXBadContext) and pvpython exits 1.
    simple.Hide(reader, view)
    simple.Delete(view)
    check(os.path.isfile(png), "no screenshot written")
    if not os.path.isfile(png):
        return
    image = vtkPNGReader()
    image.SetFileName(png)
    image.Update()
    pixels = vtk_to_numpy(image.GetOutput().GetPointData().GetScalars())
    distinct = np.unique(pixels, axis=0)
    background = (pixels == pixels[0]).all(axis=1).mean()
    check(len(distinct) > 16 and background < 0.95, "screenshot looks blank: %d colours, %.0f%% background" % (len(distinct), 100 * background))


def main():
    path = os.environ.get("WVOL_VHM_HEAD_WVOL", "")
    if not os.path.isfile(path):
        print("skip: fixture file WVOL_VHM_HEAD_WVOL=%r not found" % path)
        return 77
    import wvol
    simple = load_plugin()
    vol = wvol.open(path)
    with tempfile.TemporaryDirectory(prefix="wvol_pv_") as tmp:
        reader = test_level(simple, path, vol)
        test_region(simple, reader, vol)
        test_keeps_file_open(reader)
        test_oriented(simple, tmp)
        test_bad_inputs(simple, tmp, path)
        test_render(simple, reader, tmp)
    print("%d failure(s)" % len(FAILURES) if FAILURES else "paraview reader: all checks passed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
