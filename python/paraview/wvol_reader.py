"""ParaView reader for .wvol files (wavelet-compressed volumes with random access).

Usage
-----
GUI: Tools > Manage Plugins > Load New..., pick wvol_reader.py (`make install` puts it in
<prefix>/share/wvol/paraview; tick Auto Load to keep it), then File > Open any .wvol file.
Or start ParaView with PV_PLUGIN_PATH=<prefix>/share/wvol/paraview, which loads every
plugin in that directory at start-up.

pvpython:
    from paraview.simple import *
    LoadPlugin("/usr/local/share/wvol/paraview/wvol_reader.py", ns=globals())
    r = OpenDataFile("head.wvol")            # or wvolreader(FileName="head.wvol")
    r.Level = 1
    r.RegionOfInterest = [0, 127, 0, 127, 40, 80]

Debian's ParaView 5.11.0 cannot load any Python plugin on Python 3.11 as shipped: its
paraview/detail/pythonalgorithm.py imports inspect.getargspec, which Python 3.11 removed
(its .args, all it uses, is getfullargspec's too). So run this first (GUI: View > Python Shell, then
load the plugin; pvpython: before LoadPlugin); auto-loading through PV_PLUGIN_PATH at
start-up fails for the same reason:
    import inspect; inspect.getargspec = inspect.getfullargspec

ParaView's own Python must `import wvol`: `make install` puts the package in Debian's
dist-packages, which Debian's ParaView (built on /usr/bin/python3) searches; for a build
tree, set PYTHONPATH=<build>/python before starting ParaView.

Properties
----------
Level: 0 (full resolution), 1 or 2 (cell averages, spacing x2 and x4). An int range, not
an enumeration, so that scripts read back the number they set.
RegionOfInterest: x0 x1 y0 y1 z0 z1, inclusive voxel indices of the chosen level (like a
VTK extent). A -1 -1 pair means that axis whole (the default: all -1); other values are
clamped into the volume, with a warning; a region left empty is an error.

Geometry
--------
The output extent is the region's own indices (it starts at x0, y0, z0, not 0), so ORIGIN
stays the level's origin and a region lands exactly where it lies in the whole volume;
VTK's point (i, j, k) is at ORIGIN + DIRECTION @ (i*sx, j*sy, k*sz). Positions are
wvol's: DICOM LPS, mm. The direction matrix (vtkImageData has one since VTK 9.0; older
VTK drops it) is always set, identity too, so a reused output never keeps a stale one;
filters and views that ignore it show the volume axis-aligned.

Only the requested UPDATE_EXTENT is decoded (wvol decodes just the 4^3 cells it
covers), so slices and sub-extents through the pipeline stay cheap.
"""

import numpy as np
from paraview.util.vtkAlgorithm import VTKPythonAlgorithmBase, smdomain, smhint, smproperty, smproxy
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonCore import vtkCommand, vtkOutputWindow
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkImageData
from vtkmodules.vtkCommonExecutionModel import vtkAlgorithm, vtkStreamingDemandDrivenPipeline as SDDP

try:
    import wvol
    _WVOL_IMPORT_ERROR = None
except ImportError as e:  # the plugin still loads; every read then says why it can't
    wvol = None
    _WVOL_IMPORT_ERROR = str(e)

_DESCRIPTION = "wvol compressed volume"
_WHOLE = (-1,) * 6
_LEVELS = (0, 1, 2)
_HAS_DIRECTION = hasattr(vtkDataObject, "DIRECTION")  # VTK >= 9.0; ParaView 5.11 has 9.2


class _ReadError(Exception):
    """A failure already worded for the user; turned into a VTK error, never raised out."""


def region_extent(roi, shape):
    """The inclusive (x0, x1, y0, y1, z0, z1) extent a RegionOfInterest selects in a
    (z, y, x) shape, and whether it had to be clamped. Raises _ReadError when empty."""
    sizes = tuple(reversed(shape))
    extent, clamped = [], False
    for axis, name in enumerate("xyz"):
        lo, hi, n = int(roi[2 * axis]), int(roi[2 * axis + 1]), sizes[axis]
        if (lo, hi) == (-1, -1):
            lo, hi = 0, n - 1
        a, b = min(max(lo, 0), n - 1), min(max(hi, 0), n - 1)
        if a > b or hi < 0 or lo > n - 1:
            raise _ReadError("RegionOfInterest %s %d..%d is empty or outside 0..%d" % (name, lo, hi, n - 1))
        clamped |= (a, b) != (lo, hi)
        extent += [a, b]
    return tuple(extent), clamped


def vtk_direction(direction):
    """wvol's direction (column a = LPS direction of array axis a, axes z, y, x) as VTK's
    row-major 3x3 whose columns follow the point axes (x, y, z)."""
    return tuple(np.asarray(direction, dtype=float)[:, ::-1].ravel())


@smproxy.reader(name="WvolReader", label="wvol reader", extensions="wvol", file_description=_DESCRIPTION)
class WvolReader(VTKPythonAlgorithmBase):
    def __init__(self):
        VTKPythonAlgorithmBase.__init__(self, nInputPorts=0, nOutputPorts=1, outputType="vtkImageData")
        self._filename = None
        self._level = 0
        self._roi = _WHOLE
        self._volume = None  # the open file, level 0; kept across updates
        self._volume_name = None

    @smproperty.stringvector(name="FileName")
    @smdomain.filelist()
    @smhint.filechooser(extensions="wvol", file_description=_DESCRIPTION)
    def SetFileName(self, name):
        if name != self._filename:
            self._filename = name
            self.Modified()

    @smproperty.intvector(name="Level", default_values=0)
    @smdomain.intrange(min=0, max=2)
    def SetLevel(self, level):
        if level != self._level:
            self._level = level
            self.Modified()

    @smproperty.intvector(name="RegionOfInterest", number_of_elements=6, default_values=list(_WHOLE))
    def SetRegionOfInterest(self, x0, x1, y0, y1, z0, z1):
        roi = (x0, x1, y0, y1, z0, z1)
        if roi != self._roi:
            self._roi = roi
            self.Modified()

    def _report(self, event, text):
        """What vtkErrorMacro / vtkWarningMacro do: an observer gets it, else the output window."""
        text = "wvol reader: %s\n" % text
        if self.HasObserver(event):
            self.InvokeEvent(event, text)
        elif event == vtkCommand.ErrorEvent:
            vtkOutputWindow.GetInstance().DisplayErrorText(text)
        else:
            vtkOutputWindow.GetInstance().DisplayWarningText(text)

    def _level_volume(self):
        """The chosen level of the file, opening it only when FileName changed."""
        if wvol is None:
            raise _ReadError("cannot import the wvol Python module (%s); see this plugin's docstring" % _WVOL_IMPORT_ERROR)
        if not self._filename:
            raise _ReadError("no FileName set")
        if self._level not in _LEVELS:
            raise _ReadError("Level %r is not 0, 1 or 2" % (self._level,))
        if self._volume_name != self._filename:
            self._volume, self._volume_name = None, None
            try:
                self._volume = wvol.open(self._filename)
            except (wvol.Error, ValueError, OSError) as e:
                raise _ReadError("cannot open '%s': %s" % (self._filename, e))
            self._volume_name = self._filename
        return self._volume.level(self._level)

    def RequestInformation(self, request, inInfo, outInfo):
        try:
            v = self._level_volume()
            extent, clamped = region_extent(self._roi, v.shape)
        except _ReadError as e:
            self._report(vtkCommand.ErrorEvent, str(e))
            return 0
        if clamped:
            self._report(vtkCommand.WarningEvent, "RegionOfInterest clamped to %s" % (extent,))
        info = outInfo.GetInformationObject(0)
        info.Set(SDDP.WHOLE_EXTENT(), extent, 6)
        info.Set(vtkDataObject.SPACING(), tuple(v.spacing[::-1]), 3)
        info.Set(vtkDataObject.ORIGIN(), tuple(v.origin), 3)
        if _HAS_DIRECTION:
            info.Set(vtkDataObject.DIRECTION(), vtk_direction(v.direction), 9)
        # Sub-extents are what wvol decodes cheaply: let the pipeline ask for just those.
        info.Set(vtkAlgorithm.CAN_PRODUCE_SUB_EXTENT(), 1)
        return 1

    def RequestData(self, request, inInfo, outInfo):
        extent = tuple(outInfo.GetInformationObject(0).Get(SDDP.UPDATE_EXTENT()))
        output = vtkImageData.GetData(outInfo)
        try:
            v = self._level_volume()
            # Checked again: a failed RequestInformation leaves the last good extent behind.
            region_extent(self._roi, v.shape)
            values = self._decode(v, extent)
        except _ReadError as e:
            self._report(vtkCommand.ErrorEvent, str(e))
            return 0
        self._set_geometry(output, v, extent)
        if values is not None:
            self._set_scalars(output, values)
        return 1

    def _decode(self, v, extent):
        """The (z, y, x) values of an inclusive extent; None for an empty piece (more
        pieces than slabs)."""
        x0, x1, y0, y1, z0, z1 = extent
        if x0 > x1 or y0 > y1 or z0 > z1:
            return None
        try:
            return v[z0:z1 + 1, y0:y1 + 1, x0:x1 + 1]
        except (wvol.Error, ValueError, OSError) as e:
            raise _ReadError("cannot decode '%s': %s" % (self._filename, e))

    @staticmethod
    def _set_geometry(output, v, extent):
        # Set here too, not only in the pipeline keys: the output object is reused.
        output.SetExtent(extent)
        output.SetSpacing(tuple(v.spacing[::-1]))
        output.SetOrigin(tuple(v.origin))
        if _HAS_DIRECTION:
            output.SetDirectionMatrix(vtk_direction(v.direction))

    @staticmethod
    def _set_scalars(output, values):
        # C order (z, y, x) with x fastest is VTK's point order; deep=0 shares the buffer
        # and numpy_to_vtk keeps the array alive with the VTK one.
        array = numpy_to_vtk(np.ascontiguousarray(values).ravel(), deep=0)
        array.SetName("values")
        output.GetPointData().SetScalars(array)
