"""Cell reconstruction (formats/wvol.md "Cell coefficients"): both transforms as a pyramid
of three levels per cell (level 0 voxels, level 1 group means G, level 2 cell averages A),
the voxel conversions, and the placement of cells, groups and blocks in the volume."""
import numpy as np

FLT_MAX = np.float32(np.finfo(np.float32).max)
_PAIRS = {bit: ([i for i in range(8) if not i & bit], [i | bit for i in range(8) if not i & bit])
          for bit in (1, 2, 4)}


def _passes(v, bits, butterfly):
    """Applies butterfly(low, high) to the pairs (i, i | bit) of the last axis, one pass
    per bit in the given order; the order of the pairs inside a pass does not matter."""
    v = v.copy()
    for bit in bits:
        lo, hi = _PAIRS[bit]
        v[..., lo], v[..., hi] = butterfly(v[..., lo], v[..., hi])
    return v


def wht8(v):
    """Unnormalized 8-point Walsh-Hadamard, binary32, passes x, y, z."""
    return _passes(v, (1, 2, 4), lambda a, b: (a + b, a - b))


def _lift_inv_pair(s, d):
    x1 = s - (d >> 1)  # floor(d / 2)
    return d + x1, x1


def lift_inv8(v):
    """LIFT_INV8, int64, passes z, y, x."""
    return _passes(v, (4, 2, 1), _lift_inv_pair)


def _lift_fwd_pair(x0, x1):
    d = x0 - x1
    return x1 + (d >> 1), d


def lift_fwd8(v):
    """The forward S-transform that LIFT_INV8 undoes: passes x, y, z, s low and d high."""
    return _passes(v, (1, 2, 4), _lift_fwd_pair)


def haar_pyramid(coef, steps, level):
    """Transform 1 for coef [..., cell, 64]: returns the level's binary32 values, shaped
    [..., cell] (level 2), [..., cell, g] (level 1) or [..., cell, g, p] (level 0).
    Overflow to +-inf and inf - inf = NaN are part of the format (to_voxel decides them)."""
    q = coef.astype(np.float32)  # f32(q): round to nearest, ties to even
    step_average, step_level2, step_level1 = (np.float32(s) for s in steps)
    with np.errstate(over="ignore", invalid="ignore"):
        averages = q[..., 0] * step_average
        if level == 2:
            return averages
        groups = wht8(np.concatenate([averages[..., None], q[..., 1:8] * step_level2], axis=-1))
        if level == 1:
            return groups
        level1 = q[..., 8:].reshape(q.shape[:-1] + (8, 7)) * step_level1
        return wht8(np.concatenate([groups[..., None], level1], axis=-1))


def lift_pyramid(coef, level):
    """Transform 2 (and lifting records) for coef [..., cell, 64], exact in int64."""
    if level == 2:
        return coef[..., 0].copy()
    groups = lift_inv8(coef[..., 0:8])
    if level == 1:
        return groups
    level1 = coef[..., 8:].reshape(coef.shape[:-1] + (8, 7))
    return lift_inv8(np.concatenate([groups[..., None], level1], axis=-1))


def lift_lows(ints, level):
    """The low passes of the forward lifting of blocks of ints [n, 16, 16, 16] (z, y, x),
    padding already edge-replicated: s[g] [n, cell, g] at level 1, A [n, cell] at level 2
    (the levels of a stored block in a transform-2 file)."""
    groups = lift_fwd8(_cells_from_voxels(ints))[..., 0]
    return groups if level == 1 else lift_fwd8(groups)[..., 0]


def haar_to_voxel(v, voxel):
    """to_voxel: binary32 clamp and round half away from zero; f32 returns its bits."""
    name, _, lo, hi = voxel
    if name == "f32":
        v = np.where(v > FLT_MAX, FLT_MAX, v)
        v = np.where(v < -FLT_MAX, -FLT_MAX, v)
        return v.astype(np.float32).view(np.uint32)
    lo, hi = np.float32(lo), np.float32(hi)
    v = np.where(v > lo, v, lo)  # NaN fails the comparison and becomes lo
    v = np.where(v < hi, v, hi)
    r = np.where(v >= 0, v + np.float32(0.5), v - np.float32(0.5))
    return np.trunc(r).astype(np.int64)


def lossless_voxel(v, voxel):
    """Integers clamp; f32 maps the low 32 bits back through the ordered-integer map."""
    name, _, lo, hi = voxel
    if name != "f32":
        return np.clip(v, lo, hi)
    i = (v & 0xFFFFFFFF).astype(np.uint32).view(np.int32)
    return np.where(i >= 0, i, i ^ np.int32(0x7FFFFFFF)).view(np.uint32)


def ordered_integers(bits):
    """f32 bit patterns (uint32) to ordered integers (int64); the map is its own inverse."""
    i = bits.view(np.int32)
    return np.where(i >= 0, i, i ^ np.int32(0x7FFFFFFF)).astype(np.int64)


def block_from_level(values, level):
    """Cell-ordered values of blocks, [n, 64] / [n, 64, 8] / [n, 64, 8, 8], to
    [n, e, e, e] (z, y, x) with e = 16 >> level. Cell, group and position indices hold
    x in their low bits, then y, then z (2 bits each for cells, 1 for groups and positions)."""
    n = values.shape[0]
    if level == 2:
        return values.reshape(n, 4, 4, 4)
    if level == 1:
        return values.reshape(n, 4, 4, 4, 2, 2, 2).transpose(0, 1, 4, 2, 5, 3, 6).reshape(n, 8, 8, 8)
    return values.reshape(n, 4, 4, 4, 2, 2, 2, 2, 2, 2).transpose(0, 1, 4, 7, 2, 5, 8, 3, 6, 9).reshape(
        n, 16, 16, 16)


def _cells_from_voxels(ints):
    """The inverse of block_from_level at level 0 (the permutation is an involution)."""
    n = ints.shape[0]
    return ints.reshape(n, 4, 2, 2, 4, 2, 2, 4, 2, 2).transpose(0, 1, 4, 7, 2, 5, 8, 3, 6, 9).reshape(
        n, 64, 8, 8)


def volume_from_blocks(blocks, blocks_along, dims):
    """Blocks [B, e, e, e] in block order to the volume [z, y, x], padding cropped."""
    nbx, nby, nbz = blocks_along
    e = blocks.shape[1]
    volume = blocks.reshape(nbz, nby, nbx, e, e, e).transpose(0, 3, 1, 4, 2, 5).reshape(
        nbz * e, nby * e, nbx * e)
    return volume[:dims[2], :dims[1], :dims[0]]
