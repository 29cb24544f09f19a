"""Levels 1 and 2 of the exact blocks of a transform-1 file (formats/wvol.md "Levels of
detail", "Exact blocks of a transform-1 file"): the binary64 mean of each footprint's
edge-replicated voxels, rounded by to_voxel, with the spec's NaN rule for f32."""
import itertools

import numpy as np

from wvol_transform import haar_to_voxel

QUIET_BIT = np.uint32(0x00400000)
DEFAULT_NAN = np.uint32(0xFFC00000)  # what x86-64 gives for inf - inf


def edge_replicated(voxels):
    """The voxels of a block inside the volume [nz, ny, nx], each coordinate past the
    volume clamped to its last voxel: [16, 16, 16]."""
    return np.pad(voxels, [(0, 16 - n) for n in voxels.shape], mode="edge")


def voxel_means(blocks, level, voxel):
    """blocks [n, 16, 16, 16] (z, y, x) of edge-replicated voxels in their storage dtype
    (f32 as bits) to the level's values [n, e, e, e], e = 16 >> level."""
    is_f32 = voxel[0] == "f32"
    stored = _footprint_axes(blocks, level)
    with np.errstate(over="ignore", invalid="ignore"):  # signaling NaNs widened, inf - inf
        values = (stored.view(np.float32) if is_f32 else stored).astype(np.float64)
        total = np.zeros(values.shape[:1] + values.shape[1::2])  # +0.0
        for k, j, i in _footprint_order(level):
            total = total + values[:, :, k, :, j, :, i]
        mean = (total / 8 ** level).astype(np.float32)
    out = haar_to_voxel(mean, voxel)
    if is_f32:
        is_nan, nan_bits = _sum_nan(stored, values, level)
        out = np.where(is_nan, nan_bits, out)
    return out


def _footprint_axes(blocks, level):
    """[n, 16, 16, 16] to [n, Z, k, Y, j, X, i]: (Z, Y, X) the value, (k, j, i) the voxel
    of its footprint."""
    n, e = 1 << level, 16 >> level
    return blocks.reshape(blocks.shape[0], e, n, e, n, e, n)


def _footprint_order(level):
    """(k, j, i) in the order of the sum: z, then y, then x fastest."""
    return itertools.product(range(1 << level), repeat=3)


def _sum_nan(bits, values, level):
    """Where the sum is NaN, and its bits: it becomes NaN at the first voxel that is a NaN
    (that NaN, quieted) or an infinity opposite to one read before it (DEFAULT_NAN)."""
    shape = values.shape[:1] + values.shape[1::2]
    is_nan, nan_bits = np.zeros(shape, bool), np.zeros(shape, np.uint32)
    seen_pos, seen_neg = np.zeros(shape, bool), np.zeros(shape, bool)
    for k, j, i in _footprint_order(level):
        v, b = values[:, :, k, :, j, :, i], bits[:, :, k, :, j, :, i]
        quieted = ~is_nan & np.isnan(v)
        clash = ~is_nan & (((v == np.inf) & seen_neg) | ((v == -np.inf) & seen_pos))
        nan_bits = np.where(quieted, b | QUIET_BIT, np.where(clash, DEFAULT_NAN, nan_bits))
        is_nan |= quieted | clash
        seen_pos |= v == np.inf
        seen_neg |= v == -np.inf
    return is_nan, nan_bits
