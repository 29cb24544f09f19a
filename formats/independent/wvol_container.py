"""Frame parsing of a .wvol file: header, geometry, scene, block index, chunk table and
the index checksum (formats/wvol.md, "Header" to "Checksums"). Applies checks 1-34 of
"Decoder validation" in the spec's order; wvol_payload.py has checks 35-37a."""
import math
import struct
from dataclasses import dataclass, field

import xxhash

from wvol_errors import (BAD_MAGIC, CHECKSUM_MISMATCH, CORRUPT, TRUNCATED, TOO_LARGE,
                         UNSUPPORTED_VERSION, corrupt, require)

MAGIC = b"\x89WVOL\r\n\x1a"
READER_MINOR = 2
BLOCK_EDGE = 16
MAX_RECORD_BYTES = 41609
DETAILS_PER_BLOCK = 4032
MAX_BLOCKS_PER_CHUNK = 1024
MAX_SCENE_BYTES = 65536
MIN_SCENE_BYTES = 28  # one interval, no text
MAX_INTERVALS = 1024
DEFAULT_MAX_VOXELS = 1 << 34
DEFAULT_MAX_FILE_BYTES = 1 << 40

# voxel_type -> (name, bytes, lo, hi); f32 has no clamping range.
VOXEL_TYPES = {1: ("u8", 1, 0, 255), 2: ("i16", 2, -32768, 32767), 3: ("u16", 2, 0, 65535),
               4: ("f32", 4, None, None)}


@dataclass
class Header:
    major: int = 0
    minor: int = 0
    header_size: int = 0
    dims: tuple = ()                # (dim_x, dim_y, dim_z)
    voxel_type: int = 0
    transform: int = 0
    spacing: tuple = ()
    steps: tuple = ()               # (step_average, step_level2, step_level1), binary32 values
    max_error: float = 0.0          # major 3: the recorded error bound, 0 for none
    output_range: tuple = None      # major 3, flag clamp_output: (output_min, output_max)
    keep_percent: float = 0.0
    kept_details: int = 0
    blocks_per_chunk: int = 0
    chunk_count: int = 0
    payload_bytes: int = 0
    file_bytes: int = 0
    origin: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    intervals: list = field(default_factory=list)
    scene_text: bytes = b""

    @property
    def blocks_along(self):
        return tuple(-(-d // BLOCK_EDGE) for d in self.dims)

    @property
    def block_count(self):
        nbx, nby, nbz = self.blocks_along
        return nbx * nby * nbz

    @property
    def voxel(self):
        return VOXEL_TYPES[self.voxel_type]

    def block_extent(self, b):
        """Origin and size inside the volume of block b: (x0, y0, z0), (nx, ny, nz)."""
        nbx, nby, _ = self.blocks_along
        origin = (BLOCK_EDGE * (b % nbx), BLOCK_EDGE * (b // nbx % nby), BLOCK_EDGE * (b // (nbx * nby)))
        return origin, tuple(min(BLOCK_EDGE, d - o) for d, o in zip(self.dims, origin))


@dataclass
class BlockEntry:
    record_offset: int
    record_size: int
    min: float
    max: float


@dataclass
class ChunkEntry:
    file_offset: int
    stored_size: int
    raw_size: int
    checksum: int
    codec: int
    first_block: int
    block_count: int


@dataclass
class Container:
    header: Header
    blocks: list
    chunks: list


def _unpack(fmt, data, offset):
    return struct.unpack_from("<" + fmt, data, offset)


def parse_container(data, max_voxels=DEFAULT_MAX_VOXELS):
    """Checks 1-34."""
    require(len(data) <= DEFAULT_MAX_FILE_BYTES, 0, TOO_LARGE, f"file of {len(data)} bytes")
    h = Header()
    _check_magic(data)
    _read_version_and_size(data, h)
    _read_volume(data, h, max_voxels)
    _read_placement(data, h)
    if h.minor >= 2:
        _read_scene(data, h)
    _read_coding(data, h)
    index_end = _check_sizes_and_index_checksum(data, h)
    chunks = _read_chunk_table(data, h, index_end)
    blocks = _read_block_index(data, h, chunks)
    return Container(h, blocks, chunks)


def _check_magic(data):
    if len(data) < len(MAGIC):
        require(data != MAGIC[:len(data)], 1, TRUNCATED, f"{len(data)} bytes, a prefix of the magic")
    require(data[:8] == MAGIC, 2, BAD_MAGIC, f"first bytes {data[:8].hex()}")
    require(len(data) >= 136, 3, TRUNCATED, f"{len(data)} bytes, shorter than a minor-0 header")


def _read_version_and_size(data, h):
    h.major, h.minor, h.header_size = _unpack("HHI", data, 8)
    require(h.major in (1, 2, 3), 4, UNSUPPORTED_VERSION, f"version_major {h.major}")
    if h.minor <= 1:
        known = 128 if h.minor == 0 else 224
        require(h.header_size == known, 5, CORRUPT, f"header_size {h.header_size} at minor {h.minor}")
    else:
        require(h.header_size >= 232 and h.header_size % 8 == 0, 5, CORRUPT,
                f"header_size {h.header_size} at minor {h.minor}")
    require(h.header_size <= len(data), 6, TRUNCATED, f"header_size {h.header_size} past the file")
    if h.minor >= 2:
        (scene_size,) = _unpack("I", data, 224)
        require(scene_size % 8 == 0 and scene_size <= MAX_SCENE_BYTES, "6a", CORRUPT,
                f"scene_size {scene_size}")
        if h.minor == 2:
            require(h.header_size == 232 + scene_size, "6a", CORRUPT,
                    f"header_size {h.header_size} with scene_size {scene_size}")
        else:
            require(h.header_size >= 232 + scene_size, "6a", CORRUPT,
                    f"header_size {h.header_size} with scene_size {scene_size}")


def _read_volume(data, h, max_voxels):
    h.dims = _unpack("III", data, 16)
    voxel_type, transform, block_log2, reserved0 = _unpack("BBBB", data, 28)
    require(min(h.dims) >= 1, 7, CORRUPT, f"dimensions {h.dims}")
    voxels = h.dims[0] * h.dims[1] * h.dims[2]
    require(voxels <= max_voxels, 8, TOO_LARGE, f"{voxels} voxels above the limit {max_voxels}")
    require(voxel_type in VOXEL_TYPES, 9, CORRUPT, f"voxel_type {voxel_type}")
    require(transform in (1, 2), 10, CORRUPT, f"transform {transform}")
    require(block_log2 == 4, 11, CORRUPT, f"block_log2 {block_log2}")
    h.voxel_type, h.transform = voxel_type, transform
    (flags,) = _unpack("I", data, 104)
    major3 = h.major >= 3
    if h.minor <= READER_MINOR:
        reserved1 = data[124:128] if major3 else data[108:128]
        known = 1 if major3 else 0
        require(reserved0 == 0 and flags & ~known == 0 and not any(reserved1), 12, CORRUPT,
                f"reserved0 {reserved0}, flags {flags:#x}, reserved1 {reserved1.hex()}")
    if not major3:
        return
    (h.max_error,) = _unpack("d", data, 108)
    require(math.isfinite(h.max_error) and h.max_error >= 0, "12a", CORRUPT, f"max_error {h.max_error}")
    lo, hi = _unpack("ff", data, 116)
    if flags & 1:
        require(math.isfinite(lo) and math.isfinite(hi) and lo <= hi, "12a", CORRUPT,
                f"output range [{lo}, {hi}]")
        h.output_range = (lo, hi)
    else:
        require(h.minor > READER_MINOR or not any(data[116:124]), "12a", CORRUPT,
                "output range set without clamp_output")


def _read_placement(data, h):
    h.spacing = _unpack("ddd", data, 32)
    require(all(math.isfinite(s) and s > 0 for s in h.spacing), 13, CORRUPT, f"spacing {h.spacing}")
    if h.minor < 1:
        return
    h.origin = _unpack("ddd", data, 128)
    h.direction = _unpack("9d", data, 152)
    require(all(math.isfinite(o) for o in h.origin), 13, CORRUPT, f"origin {h.origin}")
    require(all(math.isfinite(d) for d in h.direction), 13, CORRUPT, f"direction {h.direction}")
    det = determinant(h.direction)
    require(math.isfinite(det) and det != 0, 13, CORRUPT, f"direction {h.direction}: determinant {det}")


def determinant(d):
    """The cofactor expansion along the first row, in the spec's order (Python floats are
    binary64 and never fused)."""
    return (d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6])) + d[2] * (
        d[3] * d[7] - d[4] * d[6])


def _read_scene(data, h):
    """Check 13a. At a minor above 2 only this reader's fields are read and checked."""
    own_minor = h.minor == 2
    scene_size, reserved2 = _unpack("II", data, 224)
    require(not (own_minor and reserved2), "13a", CORRUPT, f"reserved2 {reserved2}")
    require(scene_size >= MIN_SCENE_BYTES, "13a", CORRUPT, f"scene_size {scene_size}")
    count, reserved3 = _unpack("II", data, 232)
    require(1 <= count <= MAX_INTERVALS, "13a", CORRUPT, f"interval_count {count}")
    require(8 + 16 * count + 4 <= scene_size, "13a", CORRUPT,
            f"{count} intervals do not fit scene_size {scene_size}")
    require(not (own_minor and reserved3), "13a", CORRUPT, f"reserved3 {reserved3}")
    for i in range(count):
        lo, hi = _unpack("dd", data, 240 + 16 * i)
        require(not (math.isnan(lo) or math.isnan(hi)) and lo <= hi, "13a", CORRUPT,
                f"interval {i} [{lo}, {hi}]")
        h.intervals.append((lo, hi))
    (text_bytes,) = _unpack("I", data, 240 + 16 * count)
    require(text_bytes <= scene_size - 12 - 16 * count, "13a", CORRUPT,
            f"text_bytes {text_bytes} past scene_size {scene_size}")
    text_start = 244 + 16 * count
    h.scene_text = data[text_start:text_start + text_bytes]
    require(0 not in h.scene_text, "13a", CORRUPT, "a NUL byte in the scene text")
    padding = data[text_start + text_bytes:232 + scene_size]
    require(not (own_minor and any(padding)), "13a", CORRUPT, f"scene padding {padding.hex()}")


def _read_coding(data, h):
    h.steps = _unpack("fff", data, 56)
    (h.keep_percent,) = _unpack("f", data, 68)
    h.kept_details, h.blocks_per_chunk, h.chunk_count, h.payload_bytes, h.file_bytes = _unpack(
        "QIIQQ", data, 72)
    require(all(math.isfinite(s) and s > 0 for s in h.steps), 14, CORRUPT, f"steps {h.steps}")
    require(0 <= h.keep_percent <= 100, 15, CORRUPT, f"keep_percent {h.keep_percent}")
    blocks = h.block_count
    require(h.kept_details <= DETAILS_PER_BLOCK * blocks, 16, CORRUPT,
            f"kept_details {h.kept_details} above {DETAILS_PER_BLOCK} x {blocks} blocks")
    require(1 <= h.blocks_per_chunk <= MAX_BLOCKS_PER_CHUNK, 17, CORRUPT,
            f"blocks_per_chunk {h.blocks_per_chunk}")
    expected_chunks = -(-blocks // h.blocks_per_chunk)
    require(h.chunk_count == expected_chunks, 18, CORRUPT,
            f"chunk_count {h.chunk_count}, expected {expected_chunks}")


def _check_sizes_and_index_checksum(data, h):
    """Checks 19-22; returns T, the offset of the index checksum."""
    require(len(data) >= h.file_bytes, 19, TRUNCATED, f"{len(data)} bytes, file_bytes {h.file_bytes}")
    require(len(data) <= h.file_bytes, 20, CORRUPT, f"{len(data)} bytes, file_bytes {h.file_bytes}")
    index_end = h.header_size + 16 * h.block_count + 32 * h.chunk_count
    require(len(data) >= index_end + 8, 21, TRUNCATED, f"{len(data)} bytes, index ends at {index_end + 8}")
    (stored,) = _unpack("Q", data, index_end)
    computed = xxhash.xxh64_intdigest(data[:index_end])
    require(stored == computed, 22, CHECKSUM_MISMATCH,
            f"index checksum {stored:016x}, computed {computed:016x}")
    return index_end


def _read_chunk_table(data, h, index_end):
    """Checks 23-31."""
    blocks = h.block_count
    require(h.payload_bytes <= MAX_RECORD_BYTES * blocks, 23, CORRUPT, f"payload_bytes {h.payload_bytes}")
    table = h.header_size + 16 * blocks
    expected_offset = index_end + 8
    chunks = []
    for ci in range(h.chunk_count):
        file_offset, stored, raw, checksum, codec = _unpack("QIIQB", data, table + 32 * ci)
        reserved = data[table + 32 * ci + 25:table + 32 * ci + 32]
        first = ci * h.blocks_per_chunk
        count = min(blocks, first + h.blocks_per_chunk) - first
        where = f"chunk {ci}:"
        require(file_offset == expected_offset, 24, CORRUPT,
                f"{where} file_offset {file_offset}, expected {expected_offset}")
        require(file_offset + stored <= len(data), 25, TRUNCATED,
                f"{where} stored_size {stored} past the end")
        require(raw <= MAX_RECORD_BYTES * count, 26, CORRUPT, f"{where} raw_size {raw} for {count} blocks")
        require(codec in (0, 1) or (codec == 2 and h.major == 3), 27, CORRUPT,
                f"{where} codec {codec} in a major-{h.major} file")
        require(codec != 0 or stored == raw, 28, CORRUPT, f"{where} stored {stored} != raw {raw}")
        require(h.minor > READER_MINOR or not any(reserved), 29, CORRUPT,
                f"{where} reserved {reserved.hex()}")
        chunks.append(ChunkEntry(file_offset, stored, raw, checksum, codec, first, count))
        expected_offset = file_offset + stored
    require(expected_offset == len(data), 30, CORRUPT,
            f"chunks end at {expected_offset}, the file at {len(data)}")
    total_raw = sum(c.raw_size for c in chunks)
    require(total_raw == h.payload_bytes, 31, CORRUPT,
            f"sum of raw_size {total_raw}, payload_bytes {h.payload_bytes}")
    return chunks


def _read_block_index(data, h, chunks):
    """Checks 32-34."""
    _, _, lo, hi = h.voxel
    entries = []
    for b in range(h.block_count):
        offset, size, vmin, vmax = _unpack("IIff", data, h.header_size + 16 * b)
        chunk = chunks[b // h.blocks_per_chunk]
        expected = 0 if b == chunk.first_block else entries[-1].record_offset + entries[-1].record_size
        where = f"block {b}:"
        require(offset == expected and size > 0 and offset + size <= chunk.raw_size, 32, CORRUPT,
                f"{where} record at {offset} size {size}, expected offset {expected}, "
                f"raw_size {chunk.raw_size}")
        if b == chunk.first_block + chunk.block_count - 1:
            require(offset + size == chunk.raw_size, 33, CORRUPT,
                    f"{where} last record ends at {offset + size}, raw_size {chunk.raw_size}")
        require(_min_max_well_formed(vmin, vmax, lo, hi), 34, CORRUPT, f"{where} min {vmin} max {vmax}")
        entries.append(BlockEntry(offset, size, vmin, vmax))
    return entries


def _min_max_well_formed(vmin, vmax, lo, hi):
    if lo is None:
        return vmin <= vmax or (math.isnan(vmin) and math.isnan(vmax))

    def integral(v):
        return math.isfinite(v) and v == math.floor(v) and lo <= v <= hi

    return integral(vmin) and integral(vmax) and vmin <= vmax
