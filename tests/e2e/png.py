"""PNG decoding in pure Python (zlib + numpy): non-interlaced gray, gray+alpha, RGB and RGBA
at 8 or 16 bits, and 8-bit palette images; enough for canvas.toDataURL(), Chromium's
screenshots and `wvol render` output. decode() returns uint8 RGBA, shape (height, width, 4)
(16-bit samples keep their high byte)."""
import base64
import struct
import zlib

import numpy as np

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


class PNGError(ValueError):
    pass


def _chunks(data):
    pos = len(_SIGNATURE)
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if len(body) != length:
            raise PNGError("truncated chunk")
        yield kind, body
        pos += 12 + length
        if kind == b"IEND":
            return
    raise PNGError("no IEND")


def _unfilter(raw, height, width, bpp):
    """The five PNG filters undone. A byte depends on its left, upper and upper-left
    neighbours, so the pixels of one anti-diagonal (x + y constant) are independent: the
    loop runs over width + height diagonals, each vectorised, whatever the rows' filters."""
    stride = width * bpp
    rows = np.frombuffer(raw, np.uint8)
    if rows.size != height * (stride + 1):
        raise PNGError(f"image data holds {rows.size} bytes, expected {height * (stride + 1)}")
    rows = rows.reshape(height, stride + 1)
    kinds = rows[:, 0].astype(np.int32)
    if kinds.size and kinds.max() > 4:
        raise PNGError(f"unknown filter type {kinds.max()}")
    line = rows[:, 1:].reshape(height, width, bpp).astype(np.int32)
    # out[y + 1, x + 1] is pixel (x, y); row 0 and column 0 are the zeros the filters assume.
    out = np.zeros((height + 1, width + 1, bpp), np.int32)
    if np.all(kinds <= 2):   # None, Sub and Up only: row by row, Sub as a running sum
        for y in range(height):
            cur = line[y]
            if kinds[y] == 1:
                cur = np.cumsum(cur, axis=0)
            elif kinds[y] == 2:
                cur = cur + out[y, 1:]
            out[y + 1, 1:] = cur & 0xFF
        return out[1:, 1:].astype(np.uint8).reshape(height, stride)
    is_sub, is_up, is_avg, is_paeth = ((kinds == k)[:, None] for k in (1, 2, 3, 4))
    for d in range(width + height - 1):
        y = np.arange(max(0, d - width + 1), min(d, height - 1) + 1)
        x = d - y
        a = out[y + 1, x]          # left
        b = out[y, x + 1]          # up
        c = out[y, x]              # up-left
        p = a + b - c
        pa, pb, pc = np.abs(p - a), np.abs(p - b), np.abs(p - c)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
        pred = np.where(is_paeth[y], paeth, np.where(is_avg[y], (a + b) >> 1,
                        np.where(is_up[y], b, np.where(is_sub[y], a, 0))))
        out[y + 1, x + 1] = (line[y, x] + pred) & 0xFF
    return out[1:, 1:].astype(np.uint8).reshape(height, stride)


def decode(data):
    """uint8 RGBA array (height, width, 4) of PNG bytes."""
    if not data.startswith(_SIGNATURE):
        raise PNGError("not a PNG")
    header = None
    palette = None
    transparency = None
    idat = []
    for kind, body in _chunks(data):
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"PLTE":
            palette = np.frombuffer(body, np.uint8).reshape(-1, 3)
        elif kind == b"tRNS":
            transparency = np.frombuffer(body, np.uint8)
        elif kind == b"IDAT":
            idat.append(body)
    if header is None:
        raise PNGError("no IHDR")
    width, height, depth, color, _, _, interlace = header
    if interlace:
        raise PNGError("interlaced PNG not supported")
    if color not in _CHANNELS or depth not in (8, 16) or (color == 3 and depth != 8):
        raise PNGError(f"unsupported PNG: colour type {color}, bit depth {depth}")
    channels = _CHANNELS[color]
    bpp = channels * depth // 8
    pixels = _unfilter(zlib.decompress(b"".join(idat)), height, width, bpp)
    if depth == 16:
        pixels = pixels[:, 0::2]
    pixels = pixels.reshape(height, width, channels)
    rgba = np.empty((height, width, 4), np.uint8)
    if color == 3:
        if palette is None:
            raise PNGError("palette image without PLTE")
        alpha = np.full(len(palette), 255, np.uint8)
        if transparency is not None:
            alpha[:len(transparency)] = transparency[:len(palette)]
        idx = pixels[..., 0]
        rgba[..., :3] = palette[idx]
        rgba[..., 3] = alpha[idx]
    elif channels <= 2:
        rgba[..., :3] = pixels[..., :1]
        rgba[..., 3] = pixels[..., 1] if channels == 2 else 255
    else:
        rgba[..., :3] = pixels[..., :3]
        rgba[..., 3] = pixels[..., 3] if channels == 4 else 255
    return rgba


def decode_data_url(url):
    """RGBA of a data:image/png;base64 URL."""
    prefix, _, payload = url.partition(",")
    if not prefix.startswith("data:image/png") or ";base64" not in prefix:
        raise PNGError(f"not a base64 PNG data URL: {prefix[:40]!r}")
    return decode(base64.b64decode(payload))


def encode(rgba):
    """PNG bytes of a uint8 RGBA array (filter 0); for the tests of decode() and for saving
    a difference image."""
    rgba = np.ascontiguousarray(rgba, np.uint8)
    h, w = rgba.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgba.reshape(h, w * 4)], axis=1).tobytes()

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return (_SIGNATURE + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def over_black(rgba):
    """8-bit sRGB RGB of straight-alpha RGBA composited over black (rgb * a / 255), float."""
    rgba = rgba.astype(np.float64)
    return rgba[..., :3] * rgba[..., 3:4] / 255.0


def psnr(a_rgba, b_rgba):
    """PSNR in dB (peak 255) between two RGBA images, both composited over black; inf when
    they are identical."""
    if a_rgba.shape != b_rgba.shape:
        raise ValueError(f"image sizes differ: {a_rgba.shape[1]}x{a_rgba.shape[0]} and "
                         f"{b_rgba.shape[1]}x{b_rgba.shape[0]}")
    mse = float(np.mean((over_black(a_rgba) - over_black(b_rgba)) ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)
