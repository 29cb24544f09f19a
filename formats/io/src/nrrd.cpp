// NRRD reading (hand-written header parser, raw and gzip data) and header writing.
// Format: http://teem.sourceforge.net/nrrd/format.html
#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "endian.h"
#include "text.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

using detail::corrupt;
using detail::is_space;
using detail::parse_double;
using detail::parse_int;
using detail::quote;
using detail::split_ws;
using detail::trim;
using detail::unsupported;

// Real headers are a few hundred bytes; the bounds only stop hostile or binary input
// from being scanned (and buffered) without end.
constexpr size_t kMaxHeaderBytes = size_t(1) << 20;
constexpr size_t kMaxLineBytes = size_t(1) << 16;

// Lower case with runs of blanks folded to one space, so "unsigned  Short" matches.
std::string normalize(std::string_view s) {
    std::string out;
    for (std::string_view word : split_ws(s)) {
        if (!out.empty()) out += ' ';
        for (char c : word) out += (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
    }
    return out;
}

std::optional<VoxelType> nrrd_type(const std::string& t) {
    if (t == "uchar" || t == "unsigned char" || t == "uint8" || t == "uint8_t") {
        return VoxelType::kU8;
    }
    if (t == "short" || t == "short int" || t == "signed short" || t == "signed short int" ||
        t == "int16" || t == "int16_t") {
        return VoxelType::kI16;
    }
    if (t == "ushort" || t == "unsigned short" || t == "unsigned short int" || t == "uint16" ||
        t == "uint16_t") {
        return VoxelType::kU16;
    }
    if (t == "float") return VoxelType::kF32;
    return std::nullopt;
}

const char* nrrd_type_name(VoxelType t) {
    switch (t) {
        case VoxelType::kU8: return "unsigned char";
        case VoxelType::kI16: return "short";
        case VoxelType::kU16: return "unsigned short";
        case VoxelType::kF32: return "float";
    }
    return "unknown";
}

// The fields we act on, as written; everything else in a header is ignored.
struct RawHeader {
    std::optional<std::string> dimension, type, sizes, encoding, endian, spacings, directions,
        space, space_origin, data_file, line_skip, byte_skip;
    uint64_t header_end = 0;  // offset of attached data
};

std::optional<std::string>* field_slot(RawHeader& h, const std::string& name) {
    if (name == "dimension") return &h.dimension;
    if (name == "type") return &h.type;
    if (name == "sizes") return &h.sizes;
    if (name == "encoding") return &h.encoding;
    if (name == "endian") return &h.endian;
    if (name == "spacings") return &h.spacings;
    if (name == "space directions") return &h.directions;
    if (name == "space") return &h.space;
    if (name == "space origin") return &h.space_origin;
    if (name == "data file" || name == "datafile") return &h.data_file;
    if (name == "line skip" || name == "lineskip") return &h.line_skip;
    if (name == "byte skip" || name == "byteskip") return &h.byte_skip;
    return nullptr;
}

Status check_magic(std::string_view line) {
    if (line.size() == 8 && line.substr(0, 7) == "NRRD000" && line[7] >= '1' && line[7] <= '5') {
        return Status::Ok();
    }
    if (line.size() == 8 && line.substr(0, 4) == "NRRD" &&
        std::all_of(line.begin() + 4, line.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return Status(ErrorCode::kUnsupportedVersion,
                      "NRRD format version " + std::string(line) +
                          " is not supported (NRRD0001 to NRRD0005 are)");
    }
    return Status(ErrorCode::kBadMagic, "not a NRRD file (no NRRD0001..NRRD0005 magic)");
}

Result<RawHeader> read_header(detail::InputFile& file) {
    std::string buf;
    try {
        buf.resize(size_t(std::min<uint64_t>(file.size(), kMaxHeaderBytes)));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the NRRD header");
    }
    auto got = file.read_at(0, buf.data(), buf.size());
    if (!got.ok()) return got.status();
    buf.resize(*got);
    const bool whole_file = buf.size() == file.size();

    RawHeader h;
    size_t pos = 0;
    for (int lineno = 1;; ++lineno) {
        const size_t nl = buf.find('\n', pos);
        const size_t end = nl == std::string::npos ? buf.size() : nl;
        if (end - pos > kMaxLineBytes) {
            return corrupt("NRRD header line " + std::to_string(lineno) + " is longer than " +
                           std::to_string(kMaxLineBytes) + " bytes");
        }
        if (nl == std::string::npos && !whole_file) {
            return Status(ErrorCode::kTooLarge, "NRRD header is longer than " +
                                                    std::to_string(kMaxHeaderBytes) + " bytes");
        }
        std::string_view line(buf.data() + pos, end - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        pos = nl == std::string::npos ? buf.size() : nl + 1;

        if (lineno == 1) {
            WVOL_RETURN_IF_ERROR(check_magic(line));
        } else if (line.empty()) {
            // A blank line ends the header; an attached header's data follows it. A
            // header that simply ends at end of file has no attached data.
            break;
        } else if (line.front() != '#') {
            // "key:=value" pairs carry no format information.
            const size_t field_sep = line.find(": ");
            const size_t kv_sep = line.find(":=");
            if (kv_sep != std::string_view::npos &&
                (field_sep == std::string_view::npos || kv_sep < field_sep)) {
                // ignored
            } else {
                const size_t colon =
                    field_sep != std::string_view::npos ? field_sep : line.find(':');
                if (colon == std::string_view::npos) {
                    return corrupt("NRRD header line " + std::to_string(lineno) +
                                   " is not a field: " + quote(line));
                }
                const std::string name = normalize(line.substr(0, colon));
                const std::string_view value = trim(line.substr(colon + 1));
                if (auto* slot = field_slot(h, name)) {
                    if (*slot) return corrupt("duplicate NRRD field \"" + name + "\"");
                    *slot = std::string(value);
                    // "data file: LIST" is followed by file names, not fields; the
                    // form is refused later, with a clearer message than a parse error.
                    if (slot == &h.data_file && value.substr(0, 4) == "LIST") break;
                }
            }
        }
        if (nl == std::string::npos) break;
    }
    h.header_end = pos;
    return h;
}

struct Header {
    VoxelType type = VoxelType::kU8;
    uint64_t sizes[3] = {0, 0, 0};
    size_t bytes = 0;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    bool gzip = false;
    bool big_endian = false;
    std::optional<std::string> data_file;
    uint64_t line_skip = 0;
    int64_t byte_skip = 0;
};

Result<double> parse_spacing(std::string_view token) {
    // NRRD writes "nan" for an axis without a known spacing.
    if (normalize(token) == "nan") return 1.0;
    auto v = parse_double(token);
    if (!v) return corrupt("bad spacing " + quote(token));
    if (std::isnan(*v)) return 1.0;
    if (!std::isfinite(*v) || *v == 0) return corrupt("spacing " + quote(token) + " must be finite and nonzero");
    return std::fabs(*v);  // a negative spacing only says which way the axis runs
}

// "(1,0,0)" at s[i]: up to 3 components (missing ones are 0), "nan" allowed.
// Returns the index after ')'.
Result<size_t> parse_vector(std::string_view s, size_t i, const char* field, double out[3], bool& any_nan) {
    const size_t close = s.find(')', i);
    if (close == std::string_view::npos) return corrupt(std::string(field) + " misses a ')'");
    std::string_view inner = s.substr(i + 1, close - i - 1);
    size_t start = 0;
    int components = 0;
    out[0] = out[1] = out[2] = 0;
    while (start <= inner.size()) {
        size_t comma = inner.find(',', start);
        if (comma == std::string_view::npos) comma = inner.size();
        std::string_view part = trim(inner.substr(start, comma - start));
        auto v = normalize(part) == "nan" ? std::optional<double>(NAN) : parse_double(part);
        if (!v) return corrupt(std::string("bad ") + field + " component " + quote(part));
        if (components == 3) return corrupt(std::string(field) + " vectors need 1 to 3 components");
        if (std::isnan(*v)) any_nan = true;
        out[components++] = *v;
        start = comma + 1;
    }
    return close + 1;
}

// "space directions: (1,0,0) (0,1,0) (0,0,2.5)": the spacings are the vector lengths and
// the directions the unit vectors. An axis given as "none" or with NaN has a spacing of 1,
// and then no direction is known for the volume (identity).
Status parse_directions(std::string_view s, double spacing[3], double direction[9], bool& have_direction) {
    int axis = 0;
    size_t i = 0;
    double columns[3][3] = {};
    have_direction = true;
    while (true) {
        while (i < s.size() && is_space(s[i])) ++i;
        if (i == s.size()) break;
        if (axis == 3) return corrupt("space directions has more than 3 vectors");
        if (s[i] == '(') {
            bool any_nan = false;
            auto next = parse_vector(s, i, "space direction", columns[axis], any_nan);
            if (!next.ok()) return next.status();
            const double* v = columns[axis];
            const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (any_nan) {
                spacing[axis] = 1;
                have_direction = false;
            } else if (!std::isfinite(len) || len == 0) {
                return corrupt("space direction " + quote(s.substr(i, *next - i)) + " has no usable length");
            } else {
                spacing[axis] = len;
                for (int r = 0; r < 3; ++r) columns[axis][r] = v[r] / len;
            }
            i = *next;
        } else if (s.substr(i, 4) == "none") {
            spacing[axis] = 1;
            have_direction = false;
            i += 4;
        } else {
            return corrupt("bad space directions " + quote(s));
        }
        ++axis;
    }
    if (axis != 3) return corrupt("space directions has " + std::to_string(axis) + " vectors, dimension is 3");
    if (have_direction)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) direction[3 * r + c] = columns[c][r];
    return Status::Ok();
}

// Signs that take a named NRRD space to LPS (x, y, z); 1 for spaces not tied to a patient.
Result<std::array<double, 3>> space_to_lps(const std::optional<std::string>& space) {
    if (!space) return std::array<double, 3>{1, 1, 1};
    const std::string n = normalize(*space);
    if (n == "left-posterior-superior" || n == "lps") return std::array<double, 3>{1, 1, 1};
    if (n == "right-anterior-superior" || n == "ras") return std::array<double, 3>{-1, -1, 1};
    if (n == "left-anterior-superior" || n == "las") return std::array<double, 3>{1, -1, 1};
    if (n == "scanner-xyz" || n == "3d-right-handed" || n == "3d-left-handed") return std::array<double, 3>{1, 1, 1};
    return unsupported("space " + quote(*space) + " is not supported (a 3D space without time)");
}

Result<Header> interpret(const RawHeader& raw, const ReadLimits& limits) {
    Header h;
    auto missing = [](const char* name) {
        return corrupt(std::string("missing NRRD field \"") + name + "\"");
    };

    if (!raw.dimension) return missing("dimension");
    auto dim = parse_int<int64_t>(trim(*raw.dimension));
    if (!dim) return corrupt("bad dimension " + quote(*raw.dimension));
    if (*dim != 3) {
        return unsupported("dimension " + std::to_string(*dim) + " is not supported (only 3)");
    }

    if (!raw.type) return missing("type");
    const std::string type_name = normalize(*raw.type);
    auto type = nrrd_type(type_name);
    if (!type) {
        return unsupported("unsupported NRRD type \"" + type_name +
                           "\" (supported: uchar, short, ushort, float)");
    }
    h.type = *type;

    if (!raw.encoding) return missing("encoding");
    const std::string encoding = normalize(*raw.encoding);
    if (encoding == "gzip" || encoding == "gz") {
        h.gzip = true;
    } else if (encoding != "raw") {
        return unsupported("unsupported NRRD encoding \"" + encoding +
                           "\" (supported: raw, gzip)");
    }

    if (!raw.sizes) return missing("sizes");
    auto size_tokens = split_ws(*raw.sizes);
    if (size_tokens.size() != 3) {
        return corrupt("sizes has " + std::to_string(size_tokens.size()) +
                       " values, dimension is 3");
    }
    for (int i = 0; i < 3; ++i) {
        std::string_view t = size_tokens[i];
        uint64_t v = 0;
        auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (ec == std::errc::result_out_of_range) {
            return Status(ErrorCode::kTooLarge, "size " + std::string(t) + " on axis " +
                                                    std::to_string(i) + " is too large");
        }
        if (ec != std::errc() || p != t.data() + t.size()) return corrupt("bad size " + quote(t));
        if (v == 0) return corrupt("size 0 on axis " + std::to_string(i));
        h.sizes[i] = v;
    }
    // Before anything is allocated or read.
    auto bytes = detail::checked_volume_bytes(h.sizes, h.type, limits);
    if (!bytes.ok()) return bytes.status();
    h.bytes = *bytes;

    if (raw.endian) {
        const std::string e = normalize(*raw.endian);
        if (e == "big") {
            h.big_endian = true;
        } else if (e != "little") {
            return corrupt("bad endian " + quote(*raw.endian) + " (little or big)");
        }
    } else if (voxel_size(h.type) > 1) {
        return corrupt(std::string("missing NRRD field \"endian\", needed for type ") +
                       nrrd_type_name(h.type));
    }

    if (raw.spacings) {
        auto tokens = split_ws(*raw.spacings);
        if (tokens.size() != 3) {
            return corrupt("spacings has " + std::to_string(tokens.size()) +
                           " values, dimension is 3");
        }
        for (int i = 0; i < 3; ++i) {
            auto v = parse_spacing(tokens[i]);
            if (!v.ok()) return v.status();
            h.spacing[i] = *v;
        }
    }
    // space directions carry spacing and direction; NRRD forbids both fields on one axis,
    // and when a file has both anyway the directions win.
    if (raw.directions) {
        auto signs = space_to_lps(raw.space);
        if (!signs.ok()) return signs.status();
        bool have_direction = false;
        WVOL_RETURN_IF_ERROR(parse_directions(*raw.directions, h.spacing, h.direction, have_direction));
        if (have_direction) {
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) h.direction[3 * r + c] *= (*signs)[r];
            const double* d = h.direction;
            const double det = d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6]) +
                               d[2] * (d[3] * d[7] - d[4] * d[6]);
            if (!(std::fabs(det) > 1e-9)) return corrupt("space directions are linearly dependent");
        }
        if (raw.space_origin) {
            const std::string_view o = trim(*raw.space_origin);
            bool any_nan = false;
            if (o.empty() || o[0] != '(') return corrupt("bad space origin " + quote(*raw.space_origin));
            auto end = parse_vector(o, 0, "space origin", h.origin, any_nan);
            if (!end.ok()) return end.status();
            if (*end != o.size()) return corrupt("bad space origin " + quote(*raw.space_origin));
            if (any_nan) {
                h.origin[0] = h.origin[1] = h.origin[2] = 0;
            } else {
                for (int i = 0; i < 3; ++i) {
                    if (!std::isfinite(h.origin[i])) return corrupt("space origin " + quote(*raw.space_origin) + " is not finite");
                    h.origin[i] *= (*signs)[i];
                }
            }
        }
    }

    if (raw.line_skip) {
        auto v = parse_int<int64_t>(trim(*raw.line_skip));
        if (!v || *v < 0) return corrupt("bad line skip " + quote(*raw.line_skip));
        h.line_skip = uint64_t(*v);
    }
    if (raw.byte_skip) {
        auto v = parse_int<int64_t>(trim(*raw.byte_skip));
        if (!v || *v < -1) return corrupt("bad byte skip " + quote(*raw.byte_skip));
        h.byte_skip = *v;
        if (h.gzip && h.byte_skip < 0) {
            return unsupported("byte skip -1 (data at end of file) cannot be used with gzip encoding");
        }
    }

    if (raw.data_file) {
        const std::string_view value = trim(*raw.data_file);
        const auto tokens = split_ws(value);
        if (!tokens.empty() && tokens[0] == "LIST") {
            return unsupported("data file LIST form (several data files) is not supported");
        }
        // "data file: <printf format> <min> <max> <step> [<subdim>]"
        if (tokens.size() >= 4 && tokens.size() <= 5 &&
            tokens[0].find('%') != std::string_view::npos &&
            std::all_of(tokens.begin() + 1, tokens.end(),
                        [](std::string_view t) { return parse_int<int64_t>(t).has_value(); })) {
            return unsupported("data file pattern " + quote(tokens[0]) +
                               " (several data files) is not supported");
        }
        if (value.empty()) return corrupt("empty data file name");
        h.data_file = std::string(value);
    }
    return h;
}

// Offset just past `lines` newlines from `offset`.
Result<uint64_t> skip_lines(detail::InputFile& file, uint64_t offset, uint64_t lines,
                            const std::string& what) {
    std::vector<char> chunk(size_t(1) << 16);
    while (lines > 0) {
        auto got = file.read_at(offset, chunk.data(), chunk.size());
        if (!got.ok()) return got.status();
        if (*got == 0) {
            return Status(ErrorCode::kTruncated, what + " ends within the lines to skip");
        }
        size_t i = 0;
        while (lines > 0 && i < *got) {
            const void* nl = std::memchr(chunk.data() + i, '\n', *got - i);
            if (!nl) {
                i = *got;
                break;
            }
            i = size_t(static_cast<const char*>(nl) - chunk.data()) + 1;
            --lines;
        }
        offset += i;
    }
    return offset;
}

std::string need_message(const std::string& what, uint64_t have, size_t need) {
    return what + " has " + std::to_string(have) + " bytes, sizes need " + std::to_string(need);
}

// Inflates from `offset` to end of file; the first `skip` decompressed bytes are dropped
// (NRRD applies byte skip after decompression), the next `size` fill `out`.
Status inflate_data(detail::InputFile& file, uint64_t offset, uint64_t skip, uint8_t* out,
                    size_t size, const std::string& what) {
    z_stream zs{};
    // 15 + 32: accept gzip and zlib headers alike.
    int rc = inflateInit2(&zs, 15 + 32);
    if (rc != Z_OK) return Status(ErrorCode::kOutOfMemory, "cannot start gzip decompression");
    struct End {
        z_stream* zs;
        ~End() { inflateEnd(zs); }
    } end{&zs};

    std::vector<uint8_t> in, scratch;
    try {
        in.resize(size_t(1) << 20);
        scratch.resize(size_t(1) << 16);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate gzip buffers");
    }
    const uint64_t target = skip + size;
    uint64_t produced = 0;  // decompressed bytes so far, skipped ones included
    bool in_eof = false;
    auto refill = [&]() -> Status {
        if (zs.avail_in > 0 || in_eof) return Status::Ok();
        auto got = file.read_at(offset, in.data(), in.size());
        if (!got.ok()) return got.status();
        if (*got == 0) in_eof = true;
        offset += *got;
        zs.next_in = in.data();
        zs.avail_in = uInt(*got);
        return Status::Ok();
    };
    auto short_data = [&]() {
        const uint64_t have = produced > skip ? produced - skip : 0;
        return Status(ErrorCode::kTruncated,
                      what + " decompresses to " + std::to_string(have) +
                          (skip ? " bytes after the byte skip" : " bytes") + ", sizes need " +
                          std::to_string(size));
    };

    for (;;) {
        WVOL_RETURN_IF_ERROR(refill());
        uInt avail = 0;
        if (produced < skip) {
            zs.next_out = scratch.data();
            avail = uInt(std::min<uint64_t>(scratch.size(), skip - produced));
        } else if (produced < target) {
            zs.next_out = out + (produced - skip);
            avail = uInt(std::min<uint64_t>(target - produced, uint64_t(1) << 30));
        } else {
            // Every voxel is in; go on only to reach (and so check) the gzip trailer.
            zs.next_out = scratch.data();
            avail = uInt(scratch.size());
        }
        zs.avail_out = avail;
        rc = inflate(&zs, Z_NO_FLUSH);
        const uint64_t made = avail - zs.avail_out;
        // More data than the sizes need: NRRD allows that.
        if (produced >= target && made > 0) return Status::Ok();
        produced += made;

        if (rc == Z_STREAM_END) {
            if (produced >= target) return Status::Ok();
            // Concatenated gzip members form one stream of data.
            WVOL_RETURN_IF_ERROR(refill());
            if (zs.avail_in == 0) return short_data();
            if (inflateReset(&zs) != Z_OK) return corrupt(what + " is not valid gzip data");
            continue;
        }
        if (rc == Z_BUF_ERROR || (rc == Z_OK && made == 0 && zs.avail_in == 0)) {
            if (in_eof) {
                if (produced >= target) {
                    return Status(ErrorCode::kTruncated, what + " ends before its gzip trailer");
                }
                return short_data();
            }
            continue;
        }
        if (rc == Z_MEM_ERROR) return Status(ErrorCode::kOutOfMemory, "out of memory in gzip decompression");
        if (rc != Z_OK) {
            return corrupt(what + " is not valid gzip data" +
                           (zs.msg ? std::string(" (") + zs.msg + ")" : std::string()));
        }
    }
}

}  // namespace

Result<Volume> read_nrrd(const std::string& path, const ReadLimits& limits) {
    detail::InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    if (!file.regular()) return unsupported("NRRD input must be a regular file");
    auto raw = read_header(file);
    if (!raw.ok()) return raw.status();
    auto header = interpret(*raw, limits);
    if (!header.ok()) return header.status();
    const Header& h = *header;

    // The voxels live after the header or in the named data file, which is relative
    // to the header's directory.
    detail::InputFile data_file;
    detail::InputFile* src = &file;
    uint64_t start = raw->header_end;
    std::string what = "data after the header";
    if (h.data_file) {
        std::string data_path = *h.data_file;
        const size_t slash = path.rfind('/');
        if (data_path.front() != '/' && slash != std::string::npos) {
            data_path = path.substr(0, slash + 1) + data_path;
        }
        what = "data file " + *h.data_file;
        WVOL_RETURN_IF_ERROR(data_file.open(data_path, what));
        if (!data_file.regular()) return unsupported(what + " is not a regular file");
        src = &data_file;
        start = 0;
    }
    if (h.gzip) what = "gzip " + what;
    if (h.line_skip > 0) {
        auto skipped = skip_lines(*src, start, h.line_skip, what);
        if (!skipped.ok()) return skipped.status();
        start = *skipped;
    }

    Volume v;
    v.type = h.type;
    v.dims = Dims{uint32_t(h.sizes[0]), uint32_t(h.sizes[1]), uint32_t(h.sizes[2])};
    for (int i = 0; i < 3; ++i) v.spacing[i] = h.spacing[i];
    for (int i = 0; i < 3; ++i) v.origin[i] = h.origin[i];
    for (int i = 0; i < 9; ++i) v.direction[i] = h.direction[i];

    if (h.gzip) {
        WVOL_RETURN_IF_ERROR(detail::allocate(v.data, h.bytes));
        WVOL_RETURN_IF_ERROR(
            inflate_data(*src, start, uint64_t(h.byte_skip), v.data.data(), h.bytes, what));
    } else {
        const uint64_t file_size = src->size();
        uint64_t offset = 0;
        if (h.byte_skip < 0) {
            // byte skip -1: the data are the last bytes of the file.
            if (file_size - std::min(file_size, start) < h.bytes) {
                return Status(ErrorCode::kTruncated,
                              need_message(what, file_size - std::min(file_size, start), h.bytes));
            }
            offset = file_size - h.bytes;
        } else {
            offset = start + uint64_t(h.byte_skip);
            const uint64_t have = file_size > offset ? file_size - offset : 0;
            if (have < h.bytes) {
                return Status(ErrorCode::kTruncated,
                              need_message(what, have, h.bytes) +
                                  (h.byte_skip > 0 || h.line_skip > 0 ? " (after the skips)" : ""));
            }
        }
        WVOL_RETURN_IF_ERROR(detail::allocate(v.data, h.bytes));
        auto got = src->read_at(offset, v.data.data(), h.bytes);
        if (!got.ok()) return got.status();
        if (*got < h.bytes) {  // the file shrank under us
            return Status(ErrorCode::kTruncated, need_message(what, *got, h.bytes));
        }
    }
    if (h.big_endian != detail::kHostBigEndian) {
        detail::swap_bytes(v.data.data(), h.bytes / voxel_size(h.type), voxel_size(h.type));
    }
    return v;
}

namespace detail {

std::string nrrd_header(const VolumeView& volume, const std::string& data_file) {
    // Shortest text that reads back as the same double: 1 -> "1", 0.1 -> "0.1".
    auto number = [](double d) {
        char buf[64];
        auto [p, ec] = std::to_chars(buf, buf + sizeof buf, d);
        return ec == std::errc() ? std::string(buf, p) : std::string("nan");
    };
    std::string h = "NRRD0004\n";
    h += "# Complete NRRD file format specification at:\n";
    h += "# http://teem.sourceforge.net/nrrd/format.html\n";
    h += std::string("type: ") + nrrd_type_name(volume.type) + "\n";
    h += "dimension: 3\n";
    h += "sizes: " + std::to_string(volume.dims.x) + " " + std::to_string(volume.dims.y) + " " +
         std::to_string(volume.dims.z) + "\n";
    if (is_default_placement(volume.origin, volume.direction)) {
        h += "spacings: " + number(volume.spacing[0]) + " " + number(volume.spacing[1]) + " " +
             number(volume.spacing[2]) + "\n";
    } else {
        // A placed volume: each axis's vector is its direction times its spacing.
        h += "space: left-posterior-superior\n";
        h += "space directions:";
        for (int c = 0; c < 3; ++c) {
            h += " (";
            for (int r = 0; r < 3; ++r) {
                if (r) h += ",";
                h += number(volume.direction[3 * r + c] * volume.spacing[c]);
            }
            h += ")";
        }
        h += "\nspace origin: (" + number(volume.origin[0]) + "," + number(volume.origin[1]) + "," +
             number(volume.origin[2]) + ")\n";
    }
    h += "endian: little\n";
    h += "encoding: raw\n";
    if (data_file.empty()) {
        h += "\n";
    } else {
        h += "data file: " + data_file + "\n";
    }
    return h;
}

}  // namespace detail
}  // namespace wvol::io
