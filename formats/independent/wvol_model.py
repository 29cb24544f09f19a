"""Modelled chunks (formats/wvol.md "Modelled chunks (codec 2, major 3)"): the range
decoder, its adaptive bit models, the binarizations and the per-record contexts, which turn
a codec-2 chunk's stored bytes back into the records a zstd chunk would hold. Check 37a.

Plain ints and lists throughout (the inner loop is one call per coded bit). Every loop is
bounded by the record sizes of the block index and by the 48-bit cap of `uint`; bytes read
past the end of the stream are 0."""
from wvol_errors import corrupt

MASK32 = 0xFFFFFFFF
TOP = 1 << 24
SHIFT = (1, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5)
MAX_RESIDUAL = 1 << 32
MAX_AVERAGE = 1 << 32
MAX_DETAIL = 1 << 40
UINT_MAX_PREFIX = 48
# record kind -> the index of `prev` (5 at a chunk's start)
KIND_INDEX = {0: 0, 1: 1, 2: 2, 0x80: 3, 0x81: 4}
START_PREV = 5
CLASS = (None, 0, 0, 1, 0, 1, 1, 2)   # class(k): popcount(k) - 1
CHECK = "37a"


def _models(*shape):
    """Nested lists of fresh models, each [p0, seen] = [32768, 0]."""
    if not shape:
        return [32768, 0]
    return [_models(*shape[1:]) for _ in range(shape[0])]


def _uint_family():
    """The models of one `uint`: prefix[24], top[24], second[24][2]."""
    return (_models(24), _models(24), _models(24, 2))


def _uint_families(*shape):
    if not shape:
        return _uint_family()
    return [_uint_families(*shape[1:]) for _ in range(shape[0])]


class _Family:
    """The models of family 0 (kinds 0, 1) or 1 (kinds 0x80, 0x81), and its `last[64]`."""

    def __init__(self):
        self.avg_residual = _uint_families(8)
        self.avg_sign = _models(8)
        self.cell_sig = _models(8, 3)
        self.l2_sig = _models(7, 3, 3)
        self.l2_mag = _uint_families(3, 4)
        self.l2_sign = _models(7, 3)
        self.group_present = _models(4, 2, 3)
        self.l1_sig = _models(7, 3, 3, 2, 2)
        self.l1_mag = _uint_families(3, 4, 2)
        self.l1_sign = _models(7, 3)
        self.last = [0] * 64


class _RangeDecoder:
    def __init__(self, stream):
        self.stream = stream
        self.size = len(stream)
        self.pos = 0
        self.range = MASK32
        code = 0
        for _ in range(4):
            code = (code << 8) | self._next()
        self.code = code

    def _next(self):
        pos = self.pos
        self.pos = pos + 1
        return self.stream[pos] if pos < self.size else 0

    def bit(self, m):
        rng, code = self.range, self.code
        p0, seen = m
        bound = (rng >> 16) * p0
        shift = SHIFT[seen]
        if seen < 15:
            m[1] = seen + 1
        if code < bound:
            rng = bound
            m[0] = p0 + ((65536 - p0) >> shift)
            b = 0
        else:
            code -= bound
            rng -= bound
            m[0] = p0 - (p0 >> shift)
            b = 1
        if rng < TOP:
            rng, code = self._normalize(rng, code)
        self.range, self.code = rng, code
        return b

    def _normalize(self, rng, code):
        """Shifts in bytes (0 past the end) until range >= 2^24; called only below it."""
        stream, size, pos = self.stream, self.size, self.pos
        while rng < TOP:
            rng = (rng << 8) & MASK32
            code = ((code << 8) | (stream[pos] if pos < size else 0)) & MASK32
            pos += 1
        self.pos = pos
        return rng, code

    def direct(self):
        rng = self.range >> 1
        code = self.code
        if code >= rng:
            code -= rng
            b = 1
        else:
            b = 0
        if rng < TOP:
            rng, code = self._normalize(rng, code)
        self.range, self.code = rng, code
        return b

    def uint(self, family):
        """Elias gamma of u + 1: the prefix under prefix[min(i, 23)] (at most 48 ones),
        the top bit under top[c], the second under second[c][top bit], the rest direct."""
        prefix, top, second = family
        bit = self.bit
        n = 0
        while n < UINT_MAX_PREFIX and bit(prefix[n if n < 23 else 23]):
            n += 1
        if n == 0:
            return 0
        c = n if n < 23 else 23
        t1 = bit(top[c])
        r = 2 + t1
        if n >= 2:
            r = 2 * r + bit(second[c][t1])
            direct = self.direct
            for _ in range(n - 2):
                r = 2 * r + direct()
        return r - 1

    def residual(self, family, sign, where):
        a = self.uint(family)
        if a > MAX_RESIDUAL:
            raise corrupt(CHECK, f"{where}: residual magnitude {a} above 2^32")
        if a and self.bit(sign):
            return -a
        return a

    def detail(self, family, sign, where):
        a = self.uint(family) + 1
        if a > MAX_DETAIL:
            raise corrupt(CHECK, f"{where}: detail magnitude {a} above 2^40")
        return -a if self.bit(sign) else a


def _svarint(n, out):
    """Appends the zigzag LEB128 varint of n (|n| < 2^63) to the bytearray out."""
    u = (n << 1) ^ (n >> 63)
    while u >= 0x80:
        out.append((u & 0x7F) | 0x80)
        u >>= 7
    out.append(u)


def _mag4(v):
    v = -v if v < 0 else v
    return v if v < 3 else 3


def _sign3(v):
    return 0 if v == 0 else (1 if v > 0 else 2)


# Neighbours of cell c = x + 4y + 16z: the already decoded cells c-1 (x > 0), c-4 (y > 0),
# c-16 (z > 0), in that order.
NEIGHBOURS = tuple(tuple(n for n, present in ((c - 1, c & 3), (c - 4, c >> 2 & 3), (c - 16, c >> 4))
                         if present) for c in range(64))
LEFT = tuple(c - 1 if c & 3 else -1 for c in range(64))


def decode_modelled_chunk(stream, record_sizes, where, stored_sizes):
    """The chunk's records, concatenated, from the stored bytes of a codec-2 chunk;
    record_sizes are the block index's `record_size` of the chunk's blocks, in order."""
    if stream and stream[-1] == 0:
        raise corrupt(CHECK, f"{where} the stream ends in a 0 byte")
    rd = _RangeDecoder(stream)
    is_stored = _models(6)
    is_lifting = _models(6)
    is_general = _models(6, 2)
    stored = _models(4, 256)
    families = (_Family(), _Family())
    prev = START_PREV
    payload = bytearray()
    for i, size in enumerate(record_sizes):
        at = f"{where} record {i}"
        if rd.bit(is_stored[prev]):
            kind = 2
            if size == 0 or size != stored_sizes[i]:
                raise corrupt(CHECK, f"{at}: a stored record of record_size {size}, its block's is {stored_sizes[i]}")
            record = _stored_record(rd, stored, size - 1)
        else:
            lifting = rd.bit(is_lifting[prev])
            general = rd.bit(is_general[prev][lifting])
            kind = general + 0x80 * lifting
            family = families[lifting]
            if general:
                record = _general_record(rd, family, kind, at)
            else:
                record = _constant_record(rd, family, kind, at)
        if len(record) != size:
            raise corrupt(CHECK, f"{at}: decodes to {len(record)} bytes (kind {kind:#x}), "
                               f"record_size {size}")
        payload += record
        prev = KIND_INDEX[kind]
    if rd.pos < len(stream):
        raise corrupt(CHECK, f"{where} {len(stream) - rd.pos} stream bytes left unread after the last record")
    return bytes(payload)


def _stored_record(rd, stored, count):
    """Kind 2: `count` bytes, each 8 bits, most significant first, under stored[i mod 4][node]."""
    record = bytearray(count + 1)
    record[0] = 2
    bit = rd.bit
    for i in range(count):
        models = stored[i & 3]
        node = 1
        for _ in range(8):
            node = 2 * node + bit(models[node])
        record[i + 1] = node - 256
    return record


def _constant_record(rd, family, kind, at):
    v = family.last[3] + rd.residual(family.avg_residual[7], family.avg_sign[7], at)
    if abs(v) > MAX_AVERAGE:
        raise corrupt(CHECK, f"{at}: constant average {v} of magnitude above 2^32")
    family.last = [v] * 64
    record = bytearray((kind,))
    _svarint(v, record)
    return record


def _general_record(rd, family, kind, at):
    bit = rd.bit
    averages, activity = _averages(rd, family, at)
    flags = [0] * 64
    cell_sig = family.cell_sig
    for c in range(64):
        x, y, z = c & 3, c >> 2 & 3, c >> 4
        context = ((flags[c - 1] if x else 0) + 2 * (flags[c - 4] if y else 0)
                   + 4 * (flags[c - 16] if z else 0))
        a = activity[c]
        flags[c] = bit(cell_sig[context][0 if a < 2 else (1 if a < 4 else 2)])
    coefficients = [None] * 64
    for c in range(64):
        if flags[c]:
            left = LEFT[c]
            coefficients[c] = _cell(rd, family, coefficients[left] if left >= 0 and flags[left] else None,
                                    f"{at} cell {c}")
    family.last = averages
    return _general_bytes(kind, averages, flags, coefficients)


def _averages(rd, family, at):
    averages = [0] * 64
    activity = [0] * 64
    avg_residual, avg_sign, last = family.avg_residual, family.avg_sign, family.last
    for c in range(64):
        neighbours = NEIGHBOURS[c]
        if not neighbours:
            prediction, a = last[3], 7
        else:
            n0 = averages[neighbours[0]]
            if len(neighbours) == 1:
                prediction, spread = n0, 0
            else:
                n1 = averages[neighbours[1]]
                if len(neighbours) == 2:
                    prediction = (n0 + n1) >> 1
                    spread = abs(n1 - n0)
                else:
                    n2 = averages[neighbours[2]]
                    prediction = max(min(n0, n1), min(max(n0, n1), n2))
                    spread = abs(n1 - n0) + abs(n2 - n0)
            a = min(7, spread.bit_length())
        v = prediction + rd.residual(avg_residual[a], avg_sign[a], at)
        if abs(v) > MAX_AVERAGE:
            raise corrupt(CHECK, f"{at}: average {v} of cell {c} of magnitude above 2^32")
        averages[c] = v
        activity[c] = a
    return averages, activity


def _cell(rd, family, left, at):
    """The 64 coefficients (index 0 unused) of a flagged cell: D2[k] at k, D1[g][k] at
    8 + 7g + k - 1."""
    bit = rd.bit
    co = [0] * 64
    s = 0
    l2_sig, l2_mag, l2_sign = family.l2_sig, family.l2_mag, family.l2_sign
    for k in range(1, 8):
        if left is None:
            ell = m = t = 0
        else:
            lv = left[k]
            ell, m, t = (2 if lv else 1), _mag4(lv), _sign3(lv)
        if bit(l2_sig[k - 1][ell][s if s < 2 else 2]):
            co[k] = rd.detail(l2_mag[CLASS[k]][m], l2_sign[k - 1][t], at)
            s += 1
    big_p = s if s < 2 else (2 if s < 4 else 3)
    group_present = family.group_present[big_p]
    l1_sig, l1_mag, l1_sign = family.l1_sig, family.l1_mag, family.l1_sign
    present = 0
    for g in range(8):
        base = 8 + 7 * g - 1    # D1[g][k] at base + k
        if left is None:
            lam = 0
        else:
            lam = 2 if any(left[base + 1:base + 8]) else 1
        present = bit(group_present[present][lam])
        if not present:
            continue
        n = 0
        for k in range(1, 8):
            d2 = co[k]
            md = _mag4(d2)
            if k == 7 and n == 0:
                flag = 1
            else:
                q = 1 if g > 0 and co[base - 7 + k] else 0
                r = 1 if left is not None and left[base + k] else 0
                flag = bit(l1_sig[k - 1][md if md < 2 else 2][n if n < 2 else 2][q][r])
            if flag:
                co[base + k] = rd.detail(l1_mag[CLASS[k]][md][1 if n >= 2 else 0],
                                         l1_sign[k - 1][_sign3(d2)], at)
                n += 1
    return co


def _general_bytes(kind, averages, flags, coefficients):
    """The general record of these values ("General record (kind 1)")."""
    out = bytearray((kind,))
    previous = 0
    for v in averages:
        _svarint(v - previous, out)
        previous = v
    cell_mask = 0
    for c in range(64):
        if flags[c]:
            cell_mask |= 1 << c
    out += cell_mask.to_bytes(8, "little")
    values = []
    for c in range(64):
        co = coefficients[c]
        if co is None:
            continue
        l2_mask = 0
        for k in range(1, 8):
            if co[k]:
                l2_mask |= 1 << (k - 1)
        presence, masks = 0, []
        for g in range(8):
            group_mask = 0
            for k in range(1, 8):
                if co[7 + 7 * g + k]:
                    group_mask |= 1 << (k - 1)
            if group_mask:
                presence |= 1 << g
                masks.append(group_mask)
        out.append(l2_mask)
        out.append(presence)
        out += bytes(masks)
        values.extend(v for v in co[1:] if v)
    for v in values:
        _svarint(v, out)
    return out
