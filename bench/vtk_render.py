#!/usr/bin/python3
"""The VTK peer of `wvol bench render`: times vtkFixedPointVolumeRayCastMapper (VTK's CPU ray
caster) on a NRRD volume, with the same camera, transfer function and image size as wvol's
renderer, and prints one JSON object on stdout.

Usage:
  /usr/bin/python3 bench/vtk_render.py VOLUME.nhdr|.nrrd [--preset skin|bone|muscle]
      [--view front|back|left|right|top|bottom] [--width 512] [--height 1024] [--threads 2]
      [--frames 15] [--sample-distance 1] [--fov 30] [--fit vertical|narrower]
      [--eye X,Y,Z --at X,Y,Z --up X,Y,Z] [--out IMAGE.png] [-f]
Needs VTK (on Debian 12 python3-paraview's VTK 9.2: it conflicts with python3-vtk9, and
ParaView's reader test needs it) and, with an X11 build (Debian's), xvfb: the script
re-runs itself under `xvfb-run -a` when DISPLAY is unset (scripts/install-deps.sh vtk
installs both).

World space: millimetres, voxel (i, j, k) at (i*sx, j*sy, k*sz); the VTK image's origin is
forced to 0 whatever the header says. Axes are read as DICOM LPS: +x patient's left, +y
posterior, +z superior. This is wvol's patient frame (render/include/wvol/render.h) for a
volume at the default placement (origin 0, identity direction), as the benchmark volumes
are; wvol applies a header's origin and direction, this script does not.

Camera rule (perspective, VTK's ViewAngle = vertical field of view `fov`, default 30 deg):
  c   = (dims - 1) * spacing / 2                  the centre of the voxel-centre box
  r   = |(dims - 1) * spacing| / 2                the radius of the sphere round that box
  fov_h = 2 * atan(tan(fov / 2) * width / height) horizontal field of view
  --fit vertical (default): d = r / sin(fov / 2): the sphere fits the image height. This is
                            wvol::render::camera_view (render/src/camera.cpp), which knows no
                            aspect; in a tall image (512x1024) the sides of the volume's box
                            fall outside the frame (vhm_head: d = 1473.51 mm; 395 of its
                            511 mm across show at the centre plane; the head is inside).
  --fit narrower:           d = r / sin(min(fov, fov_h) / 2): the sphere fits the narrower
                            image axis, so the whole box is in the frame whatever the aspect;
                            exactly the distance of VTK's vtkRenderer::ResetCamera()
                            (vhm_head at 512x1024: 2872.03 mm).
  eye = c + d * v, at = c, where v and up are, by view:
    front (0, -1, 0) up (0, 0, 1)    back   (0, 1, 0) up (0, 0, 1)
    left  (1, 0, 0)  up (0, 0, 1)    right  (-1, 0, 0) up (0, 0, 1)
    top   (0, 0, 1)  up (0, -1, 0)   bottom (0, 0, -1) up (0, -1, 0)
  ("left" looks at the patient's left side from +x; "top" looks down with the face up.)
  --eye/--at/--up/--fov pass an exact camera instead. The camera used is echoed in the JSON.
  The clipping range is VTK's ResetCameraClippingRange (it encloses the whole volume).

Rendering: composite blending, trilinear interpolation, shading on (ambient 0.1, diffuse 0.9,
specular 0.2, power 10) under VTK's default light (one white headlight at the camera, intensity
1), scalar opacity unit distance 0.8919 mm, ray sample distance --sample-distance mm (1 = one
voxel for vhm_head), one ray per pixel (image sample distance 1, automatic adjustment off),
black background. Presets (VTK's FixedPointVolumeRayCastMapperCT example, points as
(HU, value, midpoint, sharpness)):
  skin:   the example's opacity (-3024, 0) (-1000, 0) (-500, 1, .33, .45) (3071, 1), made 0
          below -800 HU as wvol's "skin" preset is (render/src/transfer_function.cpp), so
          that air noise near -1000 HU stays clear (it becomes fog otherwise). A node's
          midpoint and sharpness shape the segment after it, so VTK's ramp from -1000 to
          -500 is linear (0.4 at -800): the nodes are (-3024, 0) (-800.01, 0) (-800, 0.4)
          (-500, 1, .33, .45) (3071, 1), a jump from 0 to 0.4 at -800 HU.
          Colour (-3024: 0 0 0) (-1000: .62 .36 .18) (-500: .88 .60 .29, .33, .45)
          (3071: .83 .66 1).
  bone:   opacity (-3024, 0) (-16, 0, .49, .61) (641, .72) (3071, .71).
          Colour (-3024: 0 0 0) (-16: .73 .25 .30, .49, .61) (641: .90 .82 .56) (3071: 1 1 1).
  muscle: opacity (-3024, 0) (-155, 0, .5, .92) (217, .68, .33, .45) (420, .83) (3071, .80).
          Colour (-3024: 0 0 0) (-155: .55 .25 .15, .5, .92) (217: .88 .60 .29, .33, .45)
          (420: 1 .94 .95) (3071: .83 .66 1).
  (Points without a midpoint/sharpness have 0.5, 0.)

Loading: the NRRD header is parsed here and the voxels read with vtkImageReader2 (Debian's
MPI build of VTK replaces vtkNrrdReader by vtkPNrrdReader, which fails without MPI; and
vtkNrrdReader reads raw encoding only): gzip data is inflated to a temporary raw file first.
A few voxels are checked against the file's bytes (vtkImageReader2 flips y by default).

Timing: load_s is reading the volume. first_frame_s is the first Render(): OpenGL set-up and
the mapper's own set-up (gradient and min-max tables) plus one ray cast. Then --frames more
Render() calls, each after camera.Modified() so that VTK casts every ray again (the view
is unchanged; VTK re-casts on every Render() anyway, measured: a Render() with nothing
modified costs the same); frame_s lists them and median_frame_s is their median.
mapper_time_to_draw_s is the mapper's own clock for the last frame, and median_empty_frame_s
what a Render() costs with the volume hidden (clear and swap, ~1 ms): the rest is the ray
caster. Intermixing with opaque geometry is off (there is none) and multisampling is off
(Mesa's multisampled buffers cost ~20 ms a frame here). The PNG (--out) is
the last frame read back from the window: 8-bit RGB as VTK composited it over black, with no
sRGB encoding (VTK treats transfer-function colours as display values).
"""

import argparse
import gzip
import json
import math
import os
import shutil
import statistics
import struct
import sys
import tempfile
import time
import zlib

PRESETS = {
    "skin": {
        "opacity": [(-3024, 0, 0.5, 0.0), (-800.01, 0, 0.5, 0.0), (-800, 0.4, 0.5, 0.0),
                    (-500, 1.0, 0.33, 0.45), (3071, 1.0, 0.5, 0.0)],
        "color": [(-3024, 0, 0, 0, 0.5, 0.0), (-1000, .62, .36, .18, 0.5, 0.0),
                  (-500, .88, .60, .29, 0.33, 0.45), (3071, .83, .66, 1, 0.5, 0.0)],
    },
    "bone": {
        "opacity": [(-3024, 0, 0.5, 0.0), (-16, 0, .49, .61), (641, .72, .5, 0.0),
                    (3071, .71, 0.5, 0.0)],
        "color": [(-3024, 0, 0, 0, 0.5, 0.0), (-16, 0.73, 0.25, 0.30, 0.49, .61),
                  (641, .90, .82, .56, .5, 0.0), (3071, 1, 1, 1, .5, 0.0)],
    },
    "muscle": {
        "opacity": [(-3024, 0, 0.5, 0.0), (-155, 0, 0.5, 0.92), (217, .68, 0.33, 0.45),
                    (420, .83, 0.5, 0.0), (3071, .80, 0.5, 0.0)],
        "color": [(-3024, 0, 0, 0, 0.5, 0.0), (-155, .55, .25, .15, 0.5, .92),
                  (217, .88, .60, .29, 0.33, 0.45), (420, 1, .94, .95, 0.5, 0.0),
                  (3071, .83, .66, 1, 0.5, 0.0)],
    },
}

VIEWS = {  # direction from the centre to the eye, and the up vector
    "front": ((0, -1, 0), (0, 0, 1)),
    "back": ((0, 1, 0), (0, 0, 1)),
    "left": ((1, 0, 0), (0, 0, 1)),
    "right": ((-1, 0, 0), (0, 0, 1)),
    "top": ((0, 0, 1), (0, -1, 0)),
    "bottom": ((0, 0, -1), (0, -1, 0)),
}

# NRRD type names (and synonyms) to VTK scalar type names.
NRRD_TYPES = {
    "VTK_SIGNED_CHAR": ["signed char", "int8", "int8_t"],
    "VTK_UNSIGNED_CHAR": ["uchar", "unsigned char", "uint8", "uint8_t"],
    "VTK_SHORT": ["short", "short int", "signed short", "signed short int", "int16", "int16_t"],
    "VTK_UNSIGNED_SHORT": ["ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"],
    "VTK_INT": ["int", "signed int", "int32", "int32_t"],
    "VTK_UNSIGNED_INT": ["uint", "unsigned int", "uint32", "uint32_t"],
    "VTK_FLOAT": ["float"],
    "VTK_DOUBLE": ["double"],
}
TYPE_BYTES = {"VTK_SIGNED_CHAR": 1, "VTK_UNSIGNED_CHAR": 1, "VTK_SHORT": 2, "VTK_UNSIGNED_SHORT": 2,
              "VTK_INT": 4, "VTK_UNSIGNED_INT": 4, "VTK_FLOAT": 4, "VTK_DOUBLE": 8}


def fail(message):
    print("vtk_render: " + message, file=sys.stderr)
    sys.exit(1)


def vec3(text):
    try:
        v = [float(p) for p in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        raise argparse.ArgumentTypeError("expected X,Y,Z, not '%s'" % text)
    return v


def parse_args(argv):
    p = argparse.ArgumentParser(description="Time VTK's fixed-point CPU ray caster (the peer of "
                                "`wvol bench render`); prints JSON.")
    p.add_argument("volume", help="NRRD volume (.nhdr or .nrrd; raw or gzip)")
    p.add_argument("--preset", choices=sorted(PRESETS), default="skin")
    p.add_argument("--view", choices=list(VIEWS), default="front")
    p.add_argument("--width", type=int, default=512)
    p.add_argument("--height", type=int, default=1024)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames", type=int, default=15, help="frames timed after the first (>= 5)")
    p.add_argument("--sample-distance", type=float, default=1.0, help="ray step in mm")
    p.add_argument("--fov", type=float, default=30.0, help="vertical view angle in degrees")
    p.add_argument("--fit", choices=["vertical", "narrower"], default="vertical",
                   help="which image axis the bounding sphere fits (see the header)")
    p.add_argument("--eye", type=vec3)
    p.add_argument("--at", type=vec3)
    p.add_argument("--up", type=vec3)
    p.add_argument("--out", help="write the last frame as PNG")
    p.add_argument("-f", "--force", action="store_true", help="overwrite --out")
    a = p.parse_args(argv)
    if a.frames < 5:
        p.error("--frames must be at least 5")
    if a.width < 1 or a.height < 1 or a.threads < 1 or a.sample_distance <= 0:
        p.error("--width, --height, --threads and --sample-distance must be positive")
    if not 0 < a.fov < 180:
        p.error("--fov must be in (0, 180)")
    if (a.eye is None) != (a.at is None):
        p.error("--eye and --at go together")
    if a.out and os.path.lexists(a.out) and not a.force:
        fail("%s: already exists (use -f to overwrite)" % a.out)
    return a


def ensure_display(argv):
    """Re-runs this script under xvfb-run when VTK's render window needs X and there is none.

    Checked before any window exists: an X11 VTK aborts the process when it cannot open the
    display, even with off-screen rendering on."""
    import vtk
    if os.environ.get("WVOL_VTK_UNDER_XVFB"):
        return "xvfb-run"
    if os.environ.get("DISPLAY"):
        return "DISPLAY=" + os.environ["DISPLAY"]
    window = vtk.vtkRenderWindow()
    cls = window.GetClassName()
    del window
    if "X" not in cls:  # EGL or OSMesa builds render off screen without a display
        return "offscreen-" + cls
    xvfb = shutil.which("xvfb-run")
    if not xvfb:
        fail("VTK's %s needs an X display and xvfb-run is missing "
             "(scripts/install-deps.sh vtk)" % cls)
    env = dict(os.environ, WVOL_VTK_UNDER_XVFB="1")
    sys.stdout.flush()
    os.execve(xvfb, [xvfb, "-a", "-s", "-screen 0 1280x1024x24 -nolisten tcp",
                     sys.executable, os.path.abspath(__file__)] + argv, env)
    return None  # not reached


def read_nrrd_header(path):
    """Returns (fields, data_offset or None for detached data, detached data path or None)."""
    with open(path, "rb") as f:
        magic = f.readline()
        if not magic.startswith(b"NRRD"):
            fail("%s: not a NRRD file" % path)
        fields = {}
        offset = None
        while True:
            line = f.readline()
            if not line:
                break
            text = line.decode("latin-1").rstrip("\r\n")
            if text == "":
                offset = f.tell()
                break
            if text.startswith("#"):
                continue
            if ":=" in text:  # key/value pairs carry no layout
                continue
            key, sep, value = text.partition(":")
            if not sep:
                fail("%s: bad header line '%s'" % (path, text))
            fields[key.strip().lower()] = value.strip()
    data_file = fields.get("data file", fields.get("datafile"))
    if data_file:
        if data_file.startswith("LIST") or " " in data_file and "%" in data_file:
            fail("%s: multi-file data is not supported" % path)
        if not os.path.isabs(data_file):
            data_file = os.path.join(os.path.dirname(os.path.abspath(path)), data_file)
        return fields, None, data_file
    if offset is None:
        fail("%s: attached NRRD without data" % path)
    return fields, offset, None


STRUCT_CODES = {"VTK_SIGNED_CHAR": "b", "VTK_UNSIGNED_CHAR": "B", "VTK_SHORT": "h",
                "VTK_UNSIGNED_SHORT": "H", "VTK_INT": "i", "VTK_UNSIGNED_INT": "I",
                "VTK_FLOAT": "f", "VTK_DOUBLE": "d"}


def check_voxels(image, raw_path, header_size, dims, vtk_type, big_endian, path):
    """Compares voxels VTK read with the file's own bytes at (i, j, k), x fastest: a reader
    that flips an axis (vtkImageReader2 flips y unless told otherwise) is caught here, before
    it turns the camera round."""
    size = TYPE_BYTES[vtk_type]
    code = (">" if big_endian else "<") + STRUCT_CODES[vtk_type]
    nx, ny, nz = dims
    points = [(0, 0, 0), (nx - 1, ny - 1, nz - 1), (nx // 3, ny // 5, nz // 2), (nx // 2, ny // 2, nz // 2),
              (nx - 1, 0, nz // 3), (nx // 7, ny - 1, 0), (nx // 2, ny // 4, nz - 1), (0, ny // 3, nz // 4)]
    with open(raw_path, "rb") as f:
        for i, j, k in points:
            f.seek(header_size + ((k * ny + j) * nx + i) * size)
            want = struct.unpack(code, f.read(size))[0]
            got = image.GetScalarComponentAsDouble(i, j, k, 0)
            if not (got == want or (want != want and got != got)):
                fail("%s: VTK read %r at voxel (%d, %d, %d), the file holds %r" % (path, got, i, j, k, want))


def load_volume(path, vtk):
    """Reads a NRRD volume into a vtkImageData with origin 0 (wvol's world space)."""
    fields, offset, data_file = read_nrrd_header(path)
    if fields.get("dimension") != "3":
        fail("%s: dimension %s, not 3" % (path, fields.get("dimension")))
    dims = [int(v) for v in fields["sizes"].split()]
    type_name = fields.get("type", "").lower()
    vtk_type = next((t for t, names in NRRD_TYPES.items() if type_name in names), None)
    if vtk_type is None:
        fail("%s: unsupported type '%s'" % (path, type_name))
    if "spacings" in fields:
        spacing = [float(v) for v in fields["spacings"].split()]
    elif "space directions" in fields:
        vectors = fields["space directions"].replace("(", " ").replace(")", " ").split()
        comps = [float(v) for v in " ".join(vectors).replace(",", " ").split()]
        spacing = [math.sqrt(sum(c * c for c in comps[3 * i:3 * i + 3])) for i in range(3)]
    else:
        spacing = [1.0, 1.0, 1.0]
    encoding = fields.get("encoding", "raw").lower()
    big_endian = fields.get("endian", "little").lower() == "big"
    byte_skip = int(fields.get("byte skip", fields.get("byteskip", "0")))
    data_bytes = dims[0] * dims[1] * dims[2] * TYPE_BYTES[vtk_type]
    temp = None
    try:
        if encoding in ("gzip", "gz"):
            # VTK reads raw voxels only: inflate to a temporary raw file.
            fd, temp = tempfile.mkstemp(prefix="wvol-vtk-", suffix=".raw")
            with os.fdopen(fd, "wb") as out:
                if data_file:
                    with gzip.open(data_file, "rb") as src:
                        shutil.copyfileobj(src, out, 1 << 22)
                else:
                    inflater = zlib.decompressobj(32 + zlib.MAX_WBITS)  # gzip or zlib
                    with open(path, "rb") as src:
                        src.seek(offset)
                        while True:
                            chunk = src.read(1 << 22)
                            if not chunk:
                                break
                            out.write(inflater.decompress(chunk))
                        out.write(inflater.flush())
            raw_path, header_size = temp, byte_skip
        elif encoding == "raw":
            raw_path = data_file or path
            header_size = (offset or 0) + byte_skip
        else:
            fail("%s: unsupported encoding '%s'" % (path, encoding))
        if byte_skip == -1:
            header_size = os.path.getsize(raw_path) - data_bytes
        if os.path.getsize(raw_path) - header_size < data_bytes:
            fail("%s: %s holds fewer bytes than the header declares" % (path, raw_path))

        # Debian's MPI build of VTK turns vtkNrrdReader into vtkPNrrdReader, which fails
        # without an MPI controller; the header is parsed here and the voxels read raw.
        reader = vtk.vtkImageReader2()
        reader.SetFileName(raw_path)
        reader.SetFileDimensionality(3)
        # By default vtkImageReader2 takes the first row for the top of the image and flips
        # y; NRRD stores y increasing, like wvol.
        reader.SetFileLowerLeft(1)
        reader.SetHeaderSize(header_size)
        reader.SetDataExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
        reader.SetDataSpacing(*spacing)
        reader.SetDataScalarType(getattr(vtk, vtk_type))
        reader.SetNumberOfScalarComponents(1)
        if big_endian:
            reader.SetDataByteOrderToBigEndian()
        else:
            reader.SetDataByteOrderToLittleEndian()
        change = vtk.vtkImageChangeInformation()
        change.SetInputConnection(reader.GetOutputPort())
        change.SetOutputOrigin(0, 0, 0)
        change.SetOutputSpacing(*spacing)
        change.Update()
        image = vtk.vtkImageData()
        image.DeepCopy(change.GetOutput())  # the temporary can go now
        got = image.GetDimensions()
        if list(got) != dims:
            fail("%s: VTK read %s voxels, the header says %s" % (path, list(got), dims))
        check_voxels(image, raw_path, header_size, dims, vtk_type, big_endian, path)
    finally:
        if temp:
            os.unlink(temp)
    return image, dims, spacing


def camera_for(a, dims, spacing):
    if a.eye is not None:
        up = a.up or [0.0, 0.0, 1.0]
        return a.eye, a.at, up, "explicit"
    ext = [(n - 1) * s for n, s in zip(dims, spacing)]
    c = [e / 2 for e in ext]
    r = math.sqrt(sum(e * e for e in ext)) / 2
    half_v = math.radians(a.fov) / 2
    half_h = math.atan(math.tan(half_v) * a.width / a.height)
    half = min(half_v, half_h) if a.fit == "narrower" else half_v
    d = r / math.sin(half)
    v, up = VIEWS[a.view]
    if a.up is not None:
        up = a.up
    eye = [c[i] + d * v[i] for i in range(3)]
    return eye, c, list(up), "%s, fit %s: d = %.6g mm" % (a.view, a.fit, d)


def main():
    argv = sys.argv[1:]
    a = parse_args(argv)
    display = ensure_display(argv)
    import vtk

    t0 = time.perf_counter()
    image, dims, spacing = load_volume(a.volume, vtk)
    load_s = time.perf_counter() - t0

    vtk.vtkMultiThreader.SetGlobalDefaultNumberOfThreads(a.threads)
    vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(a.threads)

    preset = PRESETS[a.preset]
    opacity = vtk.vtkPiecewiseFunction()
    for x, y, mid, sharp in preset["opacity"]:
        opacity.AddPoint(x, y, mid, sharp)
    color = vtk.vtkColorTransferFunction()
    for x, r, g, b, mid, sharp in preset["color"]:
        color.AddRGBPoint(x, r, g, b, mid, sharp)

    prop = vtk.vtkVolumeProperty()
    prop.SetIndependentComponents(True)
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOn()
    prop.SetAmbient(0.1)
    prop.SetDiffuse(0.9)
    prop.SetSpecular(0.2)
    prop.SetSpecularPower(10.0)
    prop.SetScalarOpacityUnitDistance(0.8919)

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputData(image)
    mapper.SetBlendModeToComposite()
    mapper.SetNumberOfThreads(a.threads)
    mapper.SetAutoAdjustSampleDistances(0)
    if hasattr(mapper, "SetLockSampleDistanceToInputSpacing"):
        mapper.SetLockSampleDistanceToInputSpacing(0)
    mapper.SetSampleDistance(a.sample_distance)
    mapper.SetInteractiveSampleDistance(a.sample_distance)
    mapper.SetImageSampleDistance(1.0)
    mapper.SetMinimumImageSampleDistance(1.0)
    mapper.SetMaximumImageSampleDistance(1.0)
    # Nothing else is in the scene: reading the depth buffer back each frame is wasted work.
    mapper.SetIntermixIntersectingGeometry(0)

    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    renderer = vtk.vtkRenderer()
    renderer.SetBackground(0, 0, 0)
    renderer.AddVolume(volume)
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)  # Mesa's multisampled buffers add ~20 ms a frame under Xvfb
    window.SetSize(a.width, a.height)
    window.AddRenderer(renderer)

    eye, at, up, rule = camera_for(a, dims, spacing)
    camera = renderer.GetActiveCamera()
    camera.SetPosition(*eye)
    camera.SetFocalPoint(*at)
    camera.SetViewUp(*up)
    camera.SetViewAngle(a.fov)
    camera.OrthogonalizeViewUp()
    renderer.ResetCameraClippingRange()

    t0 = time.perf_counter()
    window.Render()
    first_frame_s = time.perf_counter() - t0
    if tuple(window.GetSize()) != (a.width, a.height):
        fail("the render window is %s, not %dx%d" % (window.GetSize(), a.width, a.height))

    frame_s = []
    for _ in range(a.frames):
        camera.Modified()  # a new frame for VTK; the view stays the same
        t0 = time.perf_counter()
        window.Render()
        frame_s.append(time.perf_counter() - t0)
    time_to_draw_s = mapper.GetTimeToDraw()  # the mapper's own clock, last frame
    if a.out:
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        out_dir = os.path.dirname(os.path.abspath(a.out))
        fd, temp = tempfile.mkstemp(prefix="." + os.path.basename(a.out) + ".tmp.",
                                    suffix=".png", dir=out_dir)
        os.close(fd)
        try:
            writer = vtk.vtkPNGWriter()
            writer.SetFileName(temp)
            writer.SetInputConnection(grab.GetOutputPort())
            writer.Write()
            if writer.GetErrorCode() != 0 or os.path.getsize(temp) == 0:
                fail("%s: VTK could not write the PNG" % a.out)
            if not a.force and os.path.lexists(a.out):
                fail("%s: already exists (use -f to overwrite)" % a.out)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temp, 0o666 & ~umask)  # mkstemp made it private
            os.replace(temp, a.out)
            temp = None
        finally:
            if temp and os.path.exists(temp):
                os.unlink(temp)

    # What a frame costs without the volume (clear, buffer swap): not ray casting.
    volume.VisibilityOff()
    empty_s = []
    for _ in range(5):
        camera.Modified()
        t0 = time.perf_counter()
        window.Render()
        empty_s.append(time.perf_counter() - t0)
    volume.VisibilityOn()

    result = {
        "renderer": "vtkFixedPointVolumeRayCastMapper",
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "volume": os.path.abspath(a.volume),
        "dims": dims,
        "spacing": spacing,
        "preset": a.preset,
        "width": a.width,
        "height": a.height,
        "threads": a.threads,
        "mapper_threads": mapper.GetNumberOfThreads(),
        "sample_distance_mm": a.sample_distance,
        "camera": {"eye": eye, "at": at, "up": up, "fov_deg": a.fov, "rule": rule},
        "display": display,
        "render_window": window.GetClassName(),
        "load_s": round(load_s, 4),
        "first_frame_s": round(first_frame_s, 4),
        "frame_s": [round(t, 4) for t in frame_s],
        "median_frame_s": round(statistics.median(frame_s), 4),
        "mapper_time_to_draw_s": round(time_to_draw_s, 4),
        "median_empty_frame_s": round(statistics.median(empty_s), 4),
    }
    if a.out:
        result["out"] = os.path.abspath(a.out)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
