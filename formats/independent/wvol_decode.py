#!/usr/bin/python3
"""An independent .wvol reader, written from formats/wvol.md alone.

    WvolFile(data)          checks 1-45 of "Decoder validation" (raises WvolError)
    .decode(level=0)        the volume [z][y][x]: level 0 voxels, level 1 group means,
                            level 2 cell averages, each in the voxel type (f32 as bits)
    .validate()             check 46, the deep step
    digest(volume)          XXH64 (seed 0) of the voxels, x fastest, little-endian

Usage: wvol_decode.py FILE [--level N] [--validate] [-o RAW]   prints the digest.
"""
import math
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree

import numpy as np
import xxhash

from wvol_container import DEFAULT_MAX_VOXELS, parse_container
from wvol_errors import WvolError, corrupt
from wvol_levels import edge_replicated, voxel_means
from wvol_payload import check_chunk_checksums, chunk_payload
from wvol_records import HAAR, LIFT, STORED, STORAGE, parse_record
from wvol_transform import (block_from_level, haar_pyramid, haar_to_voxel, lift_lows, lift_pyramid,
                            lossless_voxel, ordered_integers, volume_from_blocks)

LEVELS = (0, 1, 2)


class WvolFile:
    def __init__(self, data, max_voxels=DEFAULT_MAX_VOXELS):
        container = parse_container(data, max_voxels)
        self.header, self.index = container.header, container.blocks
        self.blocks = []
        check_chunk_checksums(data, container.chunks)
        values = 0
        for ci, chunk in enumerate(container.chunks):
            sizes = [e.record_size for e in self.index[chunk.first_block:chunk.first_block + chunk.block_count]]
            stored_sizes = []
            for b in range(chunk.first_block, chunk.first_block + chunk.block_count):
                _, (nx, ny, nz) = self.header.block_extent(b)
                stored_sizes.append(1 + nx * ny * nz * self.header.voxel[1])
            payload = chunk_payload(data, chunk, ci, sizes, stored_sizes)
            for b in range(chunk.first_block, chunk.first_block + chunk.block_count):
                entry = self.index[b]
                block = parse_record(payload[entry.record_offset:entry.record_offset + entry.record_size],
                                     self.header, b)
                values += block.values
                self.blocks.append(block)
        if values != self.header.kept_details:
            raise corrupt(45, f"records hold {values} values, kept_details {self.header.kept_details}")

    def decode(self, level=0):
        """Every block at the level, then the volume cropped to ceil(dim / 2^level)."""
        if level not in LEVELS:
            raise ValueError(f"level {level} not in {LEVELS}")
        h = self.header
        edge = 16 >> level
        out = np.zeros((len(self.blocks), edge, edge, edge), dtype=STORAGE[h.voxel[0]])
        by_source = {}
        for b, block in enumerate(self.blocks):
            by_source.setdefault(self._source(block, level), []).append(b)
        for convert, ids in by_source.items():
            out[ids] = convert(ids, level)
        dims = tuple(-(-d // (1 << level)) for d in h.dims)
        return volume_from_blocks(out, h.blocks_along, dims)

    def validate(self):
        """Check 46: each block's min and max equal those of its decoded voxels inside the
        volume, NaN left out, compared in binary32 (so +0 equals -0)."""
        volume = self.decode(0)
        if self.header.voxel[0] == "f32":
            volume = volume.view(np.float32)
        for b, entry in enumerate(self.index):
            (x0, y0, z0), (nx, ny, nz) = self.header.block_extent(b)
            with np.errstate(invalid="ignore"):  # signaling NaNs widened to float64
                voxels = volume[z0:z0 + nz, y0:y0 + ny, x0:x0 + nx].astype(np.float64).ravel()
            voxels = voxels[~np.isnan(voxels)]
            if voxels.size == 0:
                ok = math.isnan(entry.min) and math.isnan(entry.max)
                actual = "all NaN"
            else:
                ok = entry.min == voxels.min() and entry.max == voxels.max()
                actual = f"[{voxels.min()}, {voxels.max()}]"
            if not ok:
                raise corrupt(46, f"block {b}: index says [{entry.min}, {entry.max}], voxels {actual}")

    def _source(self, block, level):
        """How a block gives the level (formats/wvol.md "Levels of detail", the table)."""
        if block.mode == HAAR:
            return self._haar_values
        if level > 0 and self.header.transform == 1:
            return self._exact_means
        return self._lift_values if block.mode == LIFT else self._stored_values

    def _haar_values(self, ids, level):
        coef = np.stack([self.blocks[b].coef for b in ids])
        v = haar_pyramid(coef, self.header.steps, level)
        if self.header.output_range is not None:
            lo, hi = (np.float32(x) for x in self.header.output_range)
            if self.header.voxel[0] == "f32":
                v = np.where(v < lo, lo, v)  # NaN passes on to to_voxel
                v = np.where(v > hi, hi, v)
            else:
                v = np.where(v > lo, v, lo)  # NaN becomes output_min
                v = np.where(v < hi, v, hi)
        values = haar_to_voxel(v, self.header.voxel)
        return block_from_level(values, level)

    def _lift_values(self, ids, level):
        coef = np.stack([self.blocks[b].coef for b in ids])
        return block_from_level(lossless_voxel(lift_pyramid(coef, level), self.header.voxel), level)

    def _stored_values(self, ids, level):
        """Level 0: the voxels (padding replicated, then cropped). Levels 1 and 2 of a
        transform-2 file: the low passes of the forward lifting of the replicated voxels."""
        padded = np.stack([edge_replicated(self.blocks[b].voxels) for b in ids])
        if level == 0:
            return padded
        ints = ordered_integers(padded) if self.header.voxel[0] == "f32" else padded.astype(np.int64)
        return block_from_level(lossless_voxel(lift_lows(ints, level), self.header.voxel), level)

    def _exact_means(self, ids, level):
        """Levels 1 and 2 of the exact blocks of a transform-1 file: means of the level-0
        voxels inside the volume, edge-replicated (a lifting record's padding is not read)."""
        blocks = np.stack([edge_replicated(self._voxels_inside(b)) for b in ids])
        return voxel_means(blocks, level, self.header.voxel)

    def _voxels_inside(self, b):
        block = self.blocks[b]
        if block.mode == STORED:
            return block.voxels
        _, (nx, ny, nz) = self.header.block_extent(b)
        return self._lift_values([b], 0)[0, :nz, :ny, :nx]


def digest(volume):
    return f"{xxhash.xxh64_intdigest(np.ascontiguousarray(volume).tobytes()):016x}"


def main(argv):
    import argparse
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--level", type=int, default=0, choices=LEVELS)
    parser.add_argument("--validate", action="store_true", help="also apply check 46")
    parser.add_argument("-o", "--output", help="write the raw voxels (x fastest, little-endian)")
    args = parser.parse_args(argv)
    with open(args.file, "rb") as f:
        data = f.read()
    try:
        wvol = WvolFile(data)
        if args.validate:
            wvol.validate()
    except WvolError as e:
        print(f"{args.file}: {e}", file=sys.stderr)
        return 1
    volume = wvol.decode(args.level)
    if args.output:
        with open(args.output, "wb") as f:
            f.write(np.ascontiguousarray(volume).tobytes())
    h = wvol.header
    print(f"{digest(volume)} {args.file} {h.major}.{h.minor} {h.voxel[0]} "
          f"{'x'.join(map(str, volume.shape[::-1]))} transform {h.transform}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
