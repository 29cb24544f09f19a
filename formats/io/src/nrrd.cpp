// NRRD reading (hand-written header parser, raw and gzip data) and header writing.
// Format: http://teem.sourceforge.net/nrrd/format.html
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
#include "inflate.h"
#include "text.h"
#include "voxel_data.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

using detail::is_space;
using detail::parse_double;
using detail::parse_int;
using detail::quote;
using detail::split_ws;
using detail::trim;
using detail::unsupported;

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

// One header line past the magic that is not a comment. "data file: LIST" is followed
// by file names, not fields: `list_follows` ends the header there; the form is refused
// later, with a clearer message than a parse error.
Status read_field(RawHeader& h, std::string_view line, int lineno, bool& list_follows) {
    // "key:=value" pairs carry no format information.
    const size_t field_sep = line.find(": ");
    const size_t kv_sep = line.find(":=");
    if (kv_sep != std::string_view::npos && (field_sep == std::string_view::npos || kv_sep < field_sep)) {
        return Status::Ok();
    }
    const size_t colon = field_sep != std::string_view::npos ? field_sep : line.find(':');
    if (colon == std::string_view::npos) {
        return Status::Corrupt("NRRD header line " + std::to_string(lineno) +
                               " is not a field: " + quote(line));
    }
    const std::string name = normalize(line.substr(0, colon));
    const std::string_view value = trim(line.substr(colon + 1));
    if (auto* slot = field_slot(h, name)) {
        if (*slot) return Status::Corrupt("duplicate NRRD field \"" + name + "\"");
        *slot = std::string(value);
        list_follows = slot == &h.data_file && value.substr(0, 4) == "LIST";
    }
    return Status::Ok();
}

Result<RawHeader> read_header(detail::InputFile& file) {
    detail::HeaderLines lines;
    WVOL_RETURN_IF_ERROR(lines.read(file, "NRRD"));
    RawHeader h;
    for (;;) {
        auto next = lines.next();
        if (!next.ok()) return next.status();
        std::string_view line = *next;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (lines.line_number() == 1) {
            WVOL_RETURN_IF_ERROR(check_magic(line));
        } else if (line.empty()) {
            // A blank line ends the header; an attached header's data follows it. A
            // header that simply ends at end of file has no attached data.
            break;
        } else if (line.front() != '#') {
            bool list_follows = false;
            WVOL_RETURN_IF_ERROR(read_field(h, line, lines.line_number(), list_follows));
            if (list_follows) break;
        }
        if (lines.last()) break;
    }
    h.header_end = lines.position();
    return h;
}

struct Header : detail::VolumeLayout {
    bool gzip = false;
    std::optional<std::string> data_file;
    uint64_t line_skip = 0;
    int64_t byte_skip = 0;
};

Result<double> parse_spacing(std::string_view token) {
    // NRRD writes "nan" for an axis without a known spacing.
    if (normalize(token) == "nan") return 1.0;
    auto v = parse_double(token);
    if (!v) return Status::Corrupt("bad spacing " + quote(token));
    if (std::isnan(*v)) return 1.0;
    if (!std::isfinite(*v) || *v == 0)
        return Status::Corrupt("spacing " + quote(token) + " must be finite and nonzero");
    return std::fabs(*v);  // a negative spacing only says which way the axis runs
}

// "(1,0,0)" at s[i]: up to 3 components (missing ones are 0), "nan" allowed.
// Returns the index after ')'.
Result<size_t> parse_vector(std::string_view s, size_t i, const char* field, double out[3], bool& any_nan) {
    const size_t close = s.find(')', i);
    if (close == std::string_view::npos) return Status::Corrupt(std::string(field) + " misses a ')'");
    std::string_view inner = s.substr(i + 1, close - i - 1);
    size_t start = 0;
    int components = 0;
    out[0] = out[1] = out[2] = 0;
    while (start <= inner.size()) {
        size_t comma = inner.find(',', start);
        if (comma == std::string_view::npos) comma = inner.size();
        std::string_view part = trim(inner.substr(start, comma - start));
        auto v = normalize(part) == "nan" ? std::optional<double>(NAN) : parse_double(part);
        if (!v) return Status::Corrupt(std::string("bad ") + field + " component " + quote(part));
        if (components == 3) return Status::Corrupt(std::string(field) + " vectors need 1 to 3 components");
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
        if (axis == 3) return Status::Corrupt("space directions has more than 3 vectors");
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
                return Status::Corrupt("space direction " + quote(s.substr(i, *next - i)) +
                                       " has no usable length");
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
            return Status::Corrupt("bad space directions " + quote(s));
        }
        ++axis;
    }
    if (axis != 3)
        return Status::Corrupt("space directions has " + std::to_string(axis) + " vectors, dimension is 3");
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

Status missing(const char* name) {
    return Status::Corrupt(std::string("missing NRRD field \"") + name + "\"");
}

// Dimension, type, encoding, sizes and byte order: what the voxels are.
Status interpret_format(const RawHeader& raw, const ReadLimits& limits, Header& h) {
    if (!raw.dimension) return missing("dimension");
    auto dim = parse_int<int64_t>(trim(*raw.dimension));
    if (!dim) return Status::Corrupt("bad dimension " + quote(*raw.dimension));
    if (*dim != 3) return unsupported("dimension " + std::to_string(*dim) + " is not supported (only 3)");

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
        return unsupported("unsupported NRRD encoding \"" + encoding + "\" (supported: raw, gzip)");
    }

    if (!raw.sizes) return missing("sizes");
    WVOL_RETURN_IF_ERROR(
        detail::parse_sizes(*raw.sizes, {"sizes", "dimension", "size", "bad size"}, h.sizes));
    // Before anything is allocated or read.
    auto bytes = detail::checked_volume_bytes(h.sizes, h.type, limits);
    if (!bytes.ok()) return bytes.status();
    h.bytes = *bytes;

    if (raw.endian) {
        const std::string e = normalize(*raw.endian);
        if (e == "big") {
            h.big_endian = true;
        } else if (e != "little") {
            return Status::Corrupt("bad endian " + quote(*raw.endian) + " (little or big)");
        }
    } else if (voxel_size(h.type) > 1) {
        return Status::Corrupt(std::string("missing NRRD field \"endian\", needed for type ") +
                               nrrd_type_name(h.type));
    }
    return Status::Ok();
}

// "space origin: (x,y,z)" in the file's space, to LPS by `signs`; NaN: unknown, 0.
Status parse_origin(const std::string& text, const std::array<double, 3>& signs, double origin[3]) {
    const std::string_view o = trim(text);
    bool any_nan = false;
    if (o.empty() || o[0] != '(') return Status::Corrupt("bad space origin " + quote(text));
    auto end = parse_vector(o, 0, "space origin", origin, any_nan);
    if (!end.ok()) return end.status();
    if (*end != o.size()) return Status::Corrupt("bad space origin " + quote(text));
    if (any_nan) {
        origin[0] = origin[1] = origin[2] = 0;
        return Status::Ok();
    }
    for (int i = 0; i < 3; ++i) {
        if (!std::isfinite(origin[i]))
            return Status::Corrupt("space origin " + quote(text) + " is not finite");
        origin[i] *= signs[i];
    }
    return Status::Ok();
}

// Spacings, or space directions (which carry spacing and direction) with the origin.
Status interpret_geometry(const RawHeader& raw, Header& h) {
    if (raw.spacings) {
        auto tokens = split_ws(*raw.spacings);
        if (tokens.size() != 3) {
            return Status::Corrupt("spacings has " + std::to_string(tokens.size()) +
                                   " values, dimension is 3");
        }
        for (int i = 0; i < 3; ++i) {
            auto v = parse_spacing(tokens[i]);
            if (!v.ok()) return v.status();
            h.spacing[i] = *v;
        }
    }
    // NRRD forbids spacings and directions on one axis; when a file has both anyway the
    // directions win.
    if (!raw.directions) return Status::Ok();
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
        if (!(std::fabs(det) > 1e-9)) return Status::Corrupt("space directions are linearly dependent");
    }
    if (raw.space_origin) WVOL_RETURN_IF_ERROR(parse_origin(*raw.space_origin, *signs, h.origin));
    return Status::Ok();
}

// Line skip, byte skip and the data file: where the voxels are.
Status interpret_location(const RawHeader& raw, Header& h) {
    if (raw.line_skip) {
        auto v = parse_int<int64_t>(trim(*raw.line_skip));
        if (!v || *v < 0) return Status::Corrupt("bad line skip " + quote(*raw.line_skip));
        h.line_skip = uint64_t(*v);
    }
    if (raw.byte_skip) {
        auto v = parse_int<int64_t>(trim(*raw.byte_skip));
        if (!v || *v < -1) return Status::Corrupt("bad byte skip " + quote(*raw.byte_skip));
        h.byte_skip = *v;
        if (h.gzip && h.byte_skip < 0) {
            return unsupported("byte skip -1 (data at end of file) cannot be used with gzip encoding");
        }
    }
    if (!raw.data_file) return Status::Ok();
    const std::string_view value = trim(*raw.data_file);
    const auto tokens = split_ws(value);
    if (!tokens.empty() && tokens[0] == "LIST") {
        return unsupported("data file LIST form (several data files) is not supported");
    }
    // "data file: <printf format> <min> <max> <step> [<subdim>]"
    if (tokens.size() >= 4 && tokens.size() <= 5 && tokens[0].find('%') != std::string_view::npos &&
        std::all_of(tokens.begin() + 1, tokens.end(),
                    [](std::string_view t) { return parse_int<int64_t>(t).has_value(); })) {
        return unsupported("data file pattern " + quote(tokens[0]) +
                           " (several data files) is not supported");
    }
    if (value.empty()) return Status::Corrupt("empty data file name");
    h.data_file = std::string(value);
    return Status::Ok();
}

Result<Header> interpret(const RawHeader& raw, const ReadLimits& limits) {
    Header h;
    WVOL_RETURN_IF_ERROR(interpret_format(raw, limits, h));
    WVOL_RETURN_IF_ERROR(interpret_geometry(raw, h));
    WVOL_RETURN_IF_ERROR(interpret_location(raw, h));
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
// (NRRD applies byte skip after decompression), the next `size` fill `out`. More data
// than the sizes need are allowed, as NRRD does.
Status inflate_data(detail::InputFile& file, uint64_t offset, uint64_t skip, uint8_t* out,
                    size_t size, const std::string& what) {
    detail::Inflater::Options options;
    options.invalid = what + " is not valid gzip data";
    detail::Inflater gzip(file, offset, std::move(options));
    WVOL_RETURN_IF_ERROR(gzip.start());
    auto short_data = [&](uint64_t have) {
        return Status(ErrorCode::kTruncated,
                      what + " decompresses to " + std::to_string(have) +
                          (skip ? " bytes after the byte skip" : " bytes") + ", sizes need " +
                          std::to_string(size));
    };
    auto skipped = gzip.skip(skip);
    if (!skipped.ok()) return skipped.status();
    if (*skipped < skip) return short_data(0);
    auto got = gzip.read(out, size);
    if (!got.ok()) return got.status();
    if (*got < size) return short_data(*got);
    // Every voxel is in; go on only to reach (and so check) the gzip trailer.
    auto end = gzip.finish();
    if (!end.ok()) return end.status();
    if (*end == detail::Inflater::End::kCutShort) {
        return Status(ErrorCode::kTruncated, what + " ends before its gzip trailer");
    }
    return Status::Ok();
}

// Raw voxels at `start` after the skips; byte skip -1: the last bytes of the file.
Status read_raw(detail::InputFile& src, uint64_t start, const Header& h, const std::string& what, Volume& v) {
    const uint64_t file_size = src.size();
    auto need = [&](uint64_t have) { return need_message(what, have, h.bytes); };
    uint64_t offset = 0;
    if (h.byte_skip < 0) {
        const uint64_t have = file_size - std::min(file_size, start);
        if (have < h.bytes) return Status(ErrorCode::kTruncated, need(have));
        offset = file_size - h.bytes;
    } else {
        offset = start + uint64_t(h.byte_skip);
        const uint64_t have = file_size > offset ? file_size - offset : 0;
        if (have < h.bytes) {
            return Status(ErrorCode::kTruncated,
                          need(have) + (h.byte_skip > 0 || h.line_skip > 0 ? " (after the skips)" : ""));
        }
    }
    return detail::read_voxels(src, offset, h, v, need);
}

// After the header or in the data file, past the line skip; byte skip applies after
// decompression.
Status read_data(detail::VoxelSource& src, const Header& h, Volume& v) {
    if (h.gzip) src.what = "gzip " + src.what;
    uint64_t start = src.start;
    if (h.line_skip > 0) {
        auto skipped = skip_lines(*src.file, start, h.line_skip, src.what);
        if (!skipped.ok()) return skipped.status();
        start = *skipped;
    }
    if (!h.gzip) return read_raw(*src.file, start, h, src.what, v);
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, h.bytes));
    return inflate_data(*src.file, start, uint64_t(h.byte_skip), v.data.data(), h.bytes, src.what);
}

}  // namespace

namespace detail {

Status open_nrrd_stream(const std::string& path, const ReadLimits& limits, VolumeLayout& layout,
                        StreamSource& src) {
    auto h = open_header_stream<Header>(path, limits, "NRRD", read_header, interpret, src);
    if (!h.ok()) return h.status();
    layout = *h;
    uint64_t start = src.voxels.start;
    if (h->line_skip > 0) {
        auto skipped = skip_lines(*src.voxels.file, start, h->line_skip, src.voxels.what);
        if (!skipped.ok()) return skipped.status();
        start = *skipped;
    }
    src.compressed = h->gzip;
    if (h->gzip) {
        src.voxels.what = "gzip " + src.voxels.what;
        src.offset = start;
        src.skip = uint64_t(h->byte_skip);
        src.inflate.invalid = src.voxels.what + " is not valid gzip data";
        return Status::Ok();
    }
    // As read_raw: byte skip -1 takes the last bytes of the file; the size is checked now.
    const uint64_t file_size = src.voxels.file->size();
    uint64_t have = 0;
    if (h->byte_skip < 0) {
        have = file_size - std::min(file_size, start);
        src.offset = file_size - std::min<uint64_t>(file_size, h->bytes);
    } else {
        src.offset = start + uint64_t(h->byte_skip);
        have = file_size > src.offset ? file_size - src.offset : 0;
    }
    if (have < h->bytes) return Status(ErrorCode::kTruncated, need_message(src.voxels.what, have, h->bytes));
    return Status::Ok();
}

}  // namespace detail

Result<Volume> read_nrrd(const std::string& path, const ReadLimits& limits) {
    return detail::read_header_and_voxels(path, limits, "NRRD", read_header, interpret, read_data);
}

namespace detail {

std::string nrrd_header(const VolumeView& volume, const std::string& data_file) {
    constexpr auto number = shortest_number;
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
