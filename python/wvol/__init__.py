"""wvol: wavelet-compressed 3D volumes that slice like numpy arrays.

    import wvol
    v = wvol.open("head.wvol")          # reads the file; nothing is decoded yet
    v.shape, v.dtype, v.spacing          # (z, y, x) order, as numpy's
    axial = v[120]                       # decodes only the cells that slice crosses
    roi = v[100:132, 200:264, ::2]       # any slice, step or negative index
    coarse = v.level(2)[...]             # 4^3 cell averages: one coefficient per cell
    wvol.encode(array, "out.wvol", keep=7, spacing=(2.0, 0.5, 0.5))
    image = wvol.render(v, tf="bone", size=(512, 512), view="front")   # (h, w, 4) uint8

Geometry follows numpy's axis order for everything indexed by array axis (`spacing`, the
columns of `direction`) and the patient frame (DICOM LPS, mm) for world points
(`origin`); `affine` is nibabel's 4x4, (z, y, x, 1) indices to RAS+ mm. Library errors
raise `wvol.Error` (its `.code` names the error); bad arguments raise ValueError.
"""

import numpy as _np

from ._wvol import Error, Volume, camera, format_version, metrics, open, read  # noqa: F401
from . import _wvol

__all__ = ["Error", "Volume", "Renderer", "open", "read", "encode", "metrics", "render", "camera", "format_version"]
__version__ = "0.1.0"


def _geometry_from_affine(affine):
    """nibabel's affine ((z, y, x, 1) -> RAS) as spacing, LPS origin and LPS direction."""
    a = _np.asarray(affine, dtype=float)
    if a.shape != (4, 4):
        raise ValueError("affine must be 4x4")
    lps = _np.diag([-1.0, -1.0, 1.0]) @ a[:3, :]
    spacing = _np.linalg.norm(lps[:, :3], axis=0)
    if not _np.all(spacing > 0):
        raise ValueError("affine has a zero column")
    return tuple(spacing), tuple(lps[:, 3]), lps[:, :3] / spacing


def encode(array, path, keep=7.0, lossless=False, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0),
           direction=None, affine=None, scene=(), spend_on_visible=False, threads=0, zstd_level=1,
           overwrite=False):
    """Compresses a 3-D array (z, y, x) of uint8, int16, uint16 or float32 into a .wvol file.

    Any memory order is taken (C, Fortran, strided) and anything with __array__. `keep` is
    the percentage of detail coefficients kept (0 < keep <= 100); `lossless` keeps every
    voxel bit for bit instead. Geometry: `spacing` per array axis (z, y, x) in mm, `origin`
    the LPS position of array[0, 0, 0], `direction` a 3x3 matrix whose column a is the LPS
    direction of array axis a (default: z superior, y posterior, x to the patient's left,
    the anti-diagonal [[0, 0, 1], [0, 1, 0], [1, 0, 0]], which a file without geometry
    reports); or `affine`, nibabel's 4x4 (z, y, x, 1) -> RAS, in their place. `scene` names the transfer functions (presets or files) the file will be shown
    with: blocks none of them can show keep only their averages. The file is written
    atomically and an existing one is refused unless `overwrite`. Returns the encoder's
    figures (ratio, rmse, psnr_db, seconds, ...).
    """
    if affine is not None:
        spacing, origin, direction = _geometry_from_affine(affine)
    if direction is None:  # the file's default placement: array axes z, y, x along LPS z, y, x
        direction = _np.eye(3)[:, ::-1]
    direction = _np.asarray(direction, dtype=float)
    if direction.shape != (3, 3):
        raise ValueError("direction must be a 3x3 matrix")
    if isinstance(scene, str):
        scene = [scene]
    return _wvol._encode(array, str(path), float(keep), bool(lossless), [float(s) for s in spacing],
                         [float(o) for o in origin], [float(d) for d in direction.ravel()], list(scene),
                         bool(spend_on_visible), int(threads), int(zstd_level), bool(overwrite))


def render(volume, tf="skin", size=(512, 512), view="front", camera=None, lod=None, lod_error=1.0, step=1.0,
           fov=30.0, orthographic=False, tf_name="", threads=0):
    """Ray-casts an open Volume into an (height, width, 4) uint8 image: sRGB, straight alpha,
    the pixels `wvol render` writes to a PNG.

    `tf` is a preset ("skin", "bone", "muscle") or a ParaView JSON / Slicer XML file
    (`tf_name` picks one preset in it). `size` is (width, height). `view` is a side
    ("front", "back", "left", "right", "top", "bottom") or (azimuth, elevation) degrees;
    `camera` (a dict as wvol.camera returns) overrides it. `lod` is 0, 1, 2 or "auto"
    (default: the Volume's own level). For many frames of one volume, a Renderer is about
    twice as fast a frame.
    """
    return Renderer(volume).render(tf=tf, size=size, view=view, camera=camera, lod=lod, lod_error=lod_error,
                                   step=step, fov=fov, orthographic=orthographic, tf_name=tf_name, threads=threads)


class Renderer:
    """wvol.render for many frames of one Volume (a turntable, a transfer-function sweep):
    it keeps the renderer's octree, block ranges and scratch memory between frames.
    `render()` takes wvol.render's arguments but the volume; one frame at a time per
    Renderer (other threads wait), separate Renderers render at once. vhm_head at 256^2:
    52 ms a frame against 95 ms for wvol.render, and 38 ms when the Volume was opened with
    cell_ranges=True (finer culling, for 0.1 s more at open)."""

    def __init__(self, volume):
        self.volume = volume
        self._renderer = _wvol._Renderer(volume)

    def render(self, tf="skin", size=(512, 512), view="front", camera=None, lod=None, lod_error=1.0, step=1.0,
               fov=30.0, orthographic=False, tf_name="", threads=0):
        if camera is None:
            camera = _wvol.camera(self.volume, view, fov, orthographic)
        if lod is None:
            lod = self.volume.lod
        if lod == "auto":
            lod = -1
        elif lod not in (0, 1, 2):
            raise ValueError("lod must be 0, 1, 2 or 'auto'")
        width, height = (int(s) for s in size)
        if width <= 0 or height <= 0:
            raise ValueError("size must be two positive integers (width, height)")
        return self._renderer.render(str(tf), tf_name, width, height, dict(camera), int(lod), float(lod_error),
                                     float(step), int(threads))
