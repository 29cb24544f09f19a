"""Chunk payloads (formats/wvol.md "Chunk table" and "Checksums"): the chunk checksums
(check 35, every chunk before any frame is read), the zstd frame of codec 1 (checks
36, 36a and 37, in that order) and the modelled stream of codec 2 (check 37a,
wvol_model.py)."""
import struct
from dataclasses import dataclass

import xxhash
import zstandard

from wvol_errors import CHECKSUM_MISMATCH, CORRUPT, corrupt, require
from wvol_model import decode_modelled_chunk

ZSTD_MAGIC = 0xFD2FB528
ZSTD_MAX_WINDOW = 1 << 27


@dataclass
class FrameHeader:
    content_size: int       # Frame_Content_Size, None when absent
    window_size: int        # Window_Size (Frame_Content_Size for a single-segment frame)
    dictionary: int         # Dictionary_ID, 0 when absent
    content_checksum: int   # the frame's Content_Checksum, None when absent


def stored_bytes(data, chunk):
    return data[chunk.file_offset:chunk.file_offset + chunk.stored_size]


def check_chunk_checksums(data, chunks):
    """Check 35 for every chunk, lowest first, before any chunk's frame is looked at."""
    for ci, chunk in enumerate(chunks):
        computed = xxhash.xxh64_intdigest(stored_bytes(data, chunk))
        require(computed == chunk.checksum, 35, CHECKSUM_MISMATCH,
                f"chunk {ci}: checksum {chunk.checksum:016x}, computed {computed:016x}")


def chunk_payload(data, chunk, ci, record_sizes, stored_sizes):
    """Checks 36-37a: the uncompressed payload of a chunk whose checksum was verified;
    record_sizes are the block index's `record_size` of its blocks and stored_sizes the size
    a stored record of each has (codec 2 needs both)."""
    stored = stored_bytes(data, chunk)
    if chunk.codec == 0:
        return stored
    where = f"chunk {ci}:"
    if chunk.codec == 2:
        return decode_modelled_chunk(stored, record_sizes, where, stored_sizes)
    frame = _frame_header(stored, where)
    require(frame.content_size == chunk.raw_size, 36, CORRUPT,
            f"{where} Frame_Content_Size {frame.content_size}, raw_size {chunk.raw_size}")
    require(frame.window_size <= ZSTD_MAX_WINDOW, "36a", CORRUPT,
            f"{where} Window_Size {frame.window_size} above 2^27")
    require(frame.dictionary == 0, 37, CORRUPT, f"{where} the frame needs dictionary {frame.dictionary}")
    try:
        payload = zstandard.ZstdDecompressor(max_window_size=ZSTD_MAX_WINDOW).decompress(
            _without_checksum(stored, frame), max_output_size=chunk.raw_size)
    except zstandard.ZstdError as e:
        raise corrupt(37, f"{where} zstd: {e}")
    require(len(payload) == chunk.raw_size, 37, CORRUPT,
            f"{where} {len(payload)} bytes decompressed, raw_size {chunk.raw_size}")
    if frame.content_checksum is not None:
        computed = xxhash.xxh64_intdigest(payload) & 0xFFFFFFFF
        require(computed == frame.content_checksum, 37, CORRUPT,
                f"{where} Content_Checksum {frame.content_checksum:08x}, computed {computed:08x}")
    return payload


def _without_checksum(stored, frame):
    """The frame with its Content_Checksum flag and field taken out, so that this reader's
    own check, not libzstd's default, is what verifies it."""
    if frame.content_checksum is None:
        return stored
    return stored[:4] + bytes([stored[4] & ~0x04]) + stored[5:-4]


def _frame_header(frame, where):
    """Walks one zstd frame (RFC 8878 section 3.1.1) to check that the stored bytes are
    exactly one frame (check 36), and returns its header fields."""
    require(len(frame) >= 5 and struct.unpack_from("<I", frame)[0] == ZSTD_MAGIC, 36, CORRUPT,
            f"{where} not a zstd frame (skippable frames are not allowed)")
    descriptor = frame[4]
    fcs_flag, single_segment, checksum_flag, dict_flag = (descriptor >> 6, descriptor >> 5 & 1,
                                                          descriptor >> 2 & 1, descriptor & 3)
    require(not descriptor & 0x08, 36, CORRUPT, f"{where} reserved bit of the frame header set")
    pos = 5 + (not single_segment)
    dict_bytes = (0, 1, 2, 4)[dict_flag]
    fcs_bytes = (1 if single_segment else 0, 2, 4, 8)[fcs_flag]
    require(pos + dict_bytes + fcs_bytes <= len(frame), 36, CORRUPT, f"{where} frame header truncated")
    dictionary = int.from_bytes(frame[pos:pos + dict_bytes], "little")
    pos += dict_bytes
    content_size = None
    if fcs_bytes:
        content_size = int.from_bytes(frame[pos:pos + fcs_bytes], "little") + (256 if fcs_bytes == 2 else 0)
        pos += fcs_bytes
    require(content_size is not None, 36, CORRUPT, f"{where} no Frame_Content_Size")
    window_size = content_size if single_segment else _window_size(frame[5])
    pos = _skip_blocks(frame, pos, where)
    checksum = None
    if checksum_flag:
        require(pos + 4 <= len(frame), 36, CORRUPT, f"{where} Content_Checksum truncated")
        checksum = int.from_bytes(frame[pos:pos + 4], "little")
        pos += 4
    require(pos == len(frame), 36, CORRUPT,
            f"{where} the frame takes {pos} of {len(frame)} stored bytes (not exactly one frame)")
    return FrameHeader(content_size, window_size, dictionary, checksum)


def _window_size(descriptor):
    """RFC 8878 section 3.1.1.1.2."""
    window_log = 10 + (descriptor >> 3)
    return (1 << window_log) + ((1 << window_log) >> 3) * (descriptor & 7)


def _skip_blocks(frame, pos, where):
    while True:
        require(pos + 3 <= len(frame), 36, CORRUPT, f"{where} block header truncated")
        block_header = int.from_bytes(frame[pos:pos + 3], "little")
        last, block_type, size = block_header & 1, block_header >> 1 & 3, block_header >> 3
        require(block_type != 3, 36, CORRUPT, f"{where} reserved block type")
        pos += 3 + (1 if block_type == 1 else size)
        require(pos <= len(frame), 36, CORRUPT, f"{where} block runs past the stored bytes")
        if last:
            return pos
