"""Block records (formats/wvol.md "Block records"): varints, constant, general, stored and
lifting records, parsed into each block's 64 x 64 integer coefficients. Checks 38-44."""
from dataclasses import dataclass

import numpy as np

from wvol_errors import corrupt

HAAR, LIFT, STORED = "haar", "lift", "stored"
I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1
MAX_DELTA = (1 << 32) - 1
MAX_VALUE = 1 << 40
CELLS = 64
COEFFICIENTS = 64

# Voxel storage per voxel_type name; f32 is kept as its bit pattern so NaN payloads survive.
STORAGE = {"u8": np.dtype("<u1"), "i16": np.dtype("<i2"), "u16": np.dtype("<u2"), "f32": np.dtype("<u4")}


@dataclass
class Block:
    mode: str                 # HAAR (transform 1), LIFT (transform 2 or kind bit 7) or STORED
    coef: np.ndarray = None   # int64 [cell][coefficient index], HAAR and LIFT
    voxels: np.ndarray = None  # STORED: voxels inside the volume, [z][y][x], STORAGE dtype
    values: int = 0           # detail values of a general record (counted in kept_details)


class _RecordReader:
    def __init__(self, record, where):
        self.record, self.pos, self.where = record, 0, where

    def byte(self):
        if self.pos >= len(self.record):
            raise corrupt(42, f"{self.where}: record too short at byte {self.pos}")
        self.pos += 1
        return self.record[self.pos - 1]

    def u64(self):
        if self.pos + 8 > len(self.record):
            raise corrupt(42, f"{self.where}: record too short for the cell mask")
        self.pos += 8
        return int.from_bytes(self.record[self.pos - 8:self.pos], "little")

    def uvarint(self):
        value = 0
        for j in range(10):
            b = self.byte()
            if j == 9 and b != 0x01:
                raise corrupt(42, f"{self.where}: 10th varint byte {b:#04x} sets bits above 63")
            value |= (b & 0x7F) << (7 * j)
            if not b & 0x80:
                if j > 0 and b == 0:
                    raise corrupt(42, f"{self.where}: varint not in shortest form at byte {self.pos - 1}")
                return value
        raise AssertionError("unreachable: the 10th byte has bit 7 clear")

    def svarint(self):
        u = self.uvarint()
        return (u >> 1) ^ -(u & 1)

    def end(self):
        if self.pos != len(self.record):
            extra = len(self.record) - self.pos
            raise corrupt(44, f"{self.where}: {extra} bytes after the record's contents")


def parse_record(record, header, b):
    """Parses the record of block b (checks 38-44)."""
    where = f"block {b}"
    kind = record[0]
    known = {0, 1}
    if header.major >= 2:
        known |= {2} | ({0x80, 0x81} if header.transform == 1 else set())
    if kind not in known:
        raise corrupt(38, f"{where}: record kind {kind} in a {header.major}.x file of "
                          f"transform {header.transform}")
    if kind == 2:
        return _stored_record(record, header, b, where)
    mode = LIFT if (kind & 0x80 or header.transform == 2) else HAAR
    reader = _RecordReader(record, where)
    reader.byte()
    coef = np.zeros((CELLS, COEFFICIENTS), dtype=np.int64)
    values = 0
    if kind & 0x7F == 0:
        coef[:, 0] = _constant_average(reader, where)
    else:
        coef[:, 0] = _average_deltas(reader, where)
        values = _details(reader, coef, where)
    reader.end()
    return Block(mode, coef=coef, values=values)


def _stored_record(record, header, b, where):
    _, (nx, ny, nz) = header.block_extent(b)
    storage = STORAGE[header.voxel[0]]
    expected = 1 + nx * ny * nz * storage.itemsize
    if len(record) != expected:
        raise corrupt("38a", f"{where}: stored record of {len(record)} bytes, expected {expected}")
    voxels = np.frombuffer(record, dtype=storage, offset=1).reshape(nz, ny, nx)
    return Block(STORED, voxels=voxels)


def _constant_average(reader, where):
    a = reader.svarint()
    if not I32_MIN <= a <= I32_MAX:
        raise corrupt(39, f"{where}: constant average {a} outside i32")
    return a


def _average_deltas(reader, where):
    averages, total = [], 0
    for c in range(CELLS):
        d = reader.svarint()
        if abs(d) > MAX_DELTA:
            raise corrupt(39, f"{where}: average delta {d} of cell {c}")
        total += d
        if not I32_MIN <= total <= I32_MAX:
            raise corrupt(39, f"{where}: average {total} of cell {c} outside i32")
        averages.append(total)
    return averages


def _details(reader, coef, where):
    """The cell mask, the significance of each listed cell, then the values; returns
    their count."""
    cell_mask = reader.u64()
    masks = [(c, _coefficient_mask(reader, c, where)) for c in range(CELLS) if cell_mask >> c & 1]
    count = 0
    for c, mask in masks:
        for i in range(1, COEFFICIENTS):
            if mask >> i & 1:
                q = reader.svarint()
                if q == 0 or abs(q) > MAX_VALUE:
                    raise corrupt(43, f"{where}: value {q} of cell {c} coefficient {i}")
                coef[c, i] = q
                count += 1
    return count


def _coefficient_mask(reader, c, where):
    """M = (l2_mask << 1) | sum over g of group_mask[g] << (8 + 7 g)."""
    l2_mask = reader.byte()
    if l2_mask & 0x80:
        raise corrupt(40, f"{where}: reserved bit 7 of l2_mask of cell {c}")
    presence = reader.byte()
    if l2_mask == 0 and presence == 0:
        raise corrupt(41, f"{where}: listed cell {c} without details")
    mask = l2_mask << 1
    for g in range(8):
        if presence >> g & 1:
            group_mask = reader.byte()
            if group_mask == 0 or group_mask & 0x80:
                raise corrupt(40, f"{where}: group_mask {group_mask:#04x} of cell {c} group {g}")
            mask |= group_mask << (8 + 7 * g)
    return mask
