// MetaImage reading (hand-written header parser; raw and zlib data, inline or in a data
// file) and writing (.mha inline, .mhd with a .raw beside it).
// Format: https://itk.org/Wiki/ITK/MetaIO/Documentation
//
// Geometry follows ITK's MetaImageIO: Offset is the LPS position of voxel (0,0,0) and
// TransformMatrix lists the direction of index axis 0, then axis 1, then axis 2, i.e.
// TransformMatrix[3 * axis + component] = direction[3 * component + axis].
#include <algorithm>
#include <charconv>
#include <cmath>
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
using detail::lower;
using detail::parse_int;
using detail::quote;
using detail::split_ws;
using detail::trim;
using detail::unsupported;

// Finite numbers only: MetaIO fields have no use for inf or nan.
std::optional<double> parse_double(std::string_view s) {
    auto v = detail::parse_double(s);
    if (!v || !std::isfinite(*v)) return std::nullopt;
    return v;
}

// Exactly `count` finite numbers.
Status parse_numbers(const std::string& key, std::string_view value, size_t count, double* out) {
    const auto tokens = split_ws(value);
    if (tokens.size() != count) {
        return Status::Corrupt(key + " has " + std::to_string(tokens.size()) + " values, needs " +
                               std::to_string(count));
    }
    for (size_t i = 0; i < count; ++i) {
        auto v = parse_double(tokens[i]);
        if (!v) return Status::Corrupt(key + " value " + quote(tokens[i]) + " is not a finite number");
        out[i] = *v;
    }
    return Status::Ok();
}

// MetaIO reads a boolean by its first character.
Result<bool> parse_bool(const std::string& key, std::string_view value) {
    const std::string v = lower(value);
    if (v == "true" || v == "t" || v == "1") return true;
    if (v == "false" || v == "f" || v == "0") return false;
    return Status::Corrupt(key + " " + quote(value) + " is not True or False");
}

Result<VoxelType> element_type(std::string_view name) {
    if (name == "MET_UCHAR") return VoxelType::kU8;
    if (name == "MET_SHORT") return VoxelType::kI16;
    if (name == "MET_USHORT") return VoxelType::kU16;
    if (name == "MET_FLOAT") return VoxelType::kF32;
    if (name.substr(0, 4) == "MET_") {
        return unsupported("ElementType " + std::string(name.substr(0, 60)) +
                           " is not supported (use MET_UCHAR, MET_SHORT, MET_USHORT or MET_FLOAT)");
    }
    return Status::Corrupt("unknown ElementType " + quote(name));
}

const char* element_type_name(VoxelType t) {
    switch (t) {
        case VoxelType::kU8: return "MET_UCHAR";
        case VoxelType::kI16: return "MET_SHORT";
        case VoxelType::kU16: return "MET_USHORT";
        case VoxelType::kF32: return "MET_FLOAT";
    }
    return "MET_OTHER";
}

// The fields we act on, as written; everything else in a header is ignored. Synonyms
// share a slot; `*_key` keeps the spelling used, for messages.
struct RawHeader {
    std::optional<std::string> object_type, ndims, dim_size, element_type, spacing, size,
        offset, matrix, binary, msb, compressed, compressed_size, channels, header_size,
        data_file;
    std::string offset_key = "Offset", matrix_key = "TransformMatrix",
                msb_key = "BinaryDataByteOrderMSB";
    uint64_t header_end = 0;  // where LOCAL data begin
};

struct Slot {
    std::optional<std::string>* value = nullptr;
    std::string* spelling = nullptr;  // for fields with synonyms
};

Slot field_slot(RawHeader& h, std::string_view key) {
    if (key == "ObjectType") return {&h.object_type};
    if (key == "NDims") return {&h.ndims};
    if (key == "DimSize") return {&h.dim_size};
    if (key == "ElementType") return {&h.element_type};
    if (key == "ElementSpacing") return {&h.spacing};
    if (key == "ElementSize") return {&h.size};
    if (key == "Offset" || key == "Position" || key == "Origin") return {&h.offset, &h.offset_key};
    if (key == "TransformMatrix" || key == "Rotation" || key == "Orientation") {
        return {&h.matrix, &h.matrix_key};
    }
    if (key == "BinaryData") return {&h.binary};
    if (key == "BinaryDataByteOrderMSB" || key == "ElementByteOrderMSB") return {&h.msb, &h.msb_key};
    if (key == "CompressedData") return {&h.compressed};
    if (key == "CompressedDataSize") return {&h.compressed_size};
    if (key == "ElementNumberOfChannels") return {&h.channels};
    if (key == "HeaderSize") return {&h.header_size};
    if (key == "ElementDataFile") return {&h.data_file};
    return {};
}

// One "Key = Value" line; returns false when it ends the header.
Result<bool> read_field(RawHeader& h, std::string_view line, int lineno) {
    const size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
        if (lineno == 1)
            return Status(ErrorCode::kBadMagic, "not a MetaImage file (no \"Key = Value\" header)");
        return Status::Corrupt("MetaImage header line " + std::to_string(lineno) +
                               " is not \"Key = Value\": " + quote(line));
    }
    const std::string_view key = trim(line.substr(0, eq));
    const std::string_view value = trim(line.substr(eq + 1));
    const Slot slot = field_slot(h, key);
    if (slot.value) {
        if (*slot.value) {
            const std::string first = slot.spelling ? *slot.spelling : std::string(key);
            return Status::Corrupt("MetaImage field " + std::string(key) + " is given twice" +
                                   (first != key ? " (also as " + first + ")" : ""));
        }
        *slot.value = std::string(value);
        if (slot.spelling) *slot.spelling = std::string(key);
    }
    // MetaIO stops at ElementDataFile: LOCAL data follow its line directly.
    return key != "ElementDataFile";
}

Result<RawHeader> read_header(detail::InputFile& file) {
    detail::HeaderLines lines;
    WVOL_RETURN_IF_ERROR(lines.read(file, "MetaImage"));
    if (lines.empty()) return Status(ErrorCode::kTruncated, "file is empty");
    RawHeader h;
    for (;;) {
        if (lines.at_end()) {
            if (!lines.whole_file()) return lines.too_long();
            return Status::Corrupt("MetaImage header has no ElementDataFile line (it must end the header)");
        }
        auto next = lines.next();
        if (!next.ok()) return next.status();
        const std::string_view line = trim(*next);
        if (line.empty()) continue;
        auto more = read_field(h, line, lines.line_number());
        if (!more.ok()) return more.status();
        if (!*more) break;
    }
    h.header_end = lines.position();
    return h;
}

struct Header : detail::VolumeLayout {
    bool compressed = false;
    std::optional<uint64_t> compressed_size;
    int64_t header_size = 0;  // -1: the data are the last bytes of the file
    std::optional<std::string> data_file;  // none: LOCAL
};

Status parse_direction(const RawHeader& raw, double direction[9]) {
    double m[9];
    WVOL_RETURN_IF_ERROR(parse_numbers(raw.matrix_key, *raw.matrix, 9, m));
    for (int axis = 0; axis < 3; ++axis) {
        const double* column = m + 3 * axis;
        const double norm = std::sqrt(column[0] * column[0] + column[1] * column[1] + column[2] * column[2]);
        // Files written in single precision are a few ulps off unit length.
        if (!(std::fabs(norm - 1) <= 1e-3)) {
            return Status::Corrupt(raw.matrix_key + " direction of axis " + std::to_string(axis) +
                                   " is not a unit vector (length " + std::to_string(norm) + ")");
        }
        for (int c = 0; c < 3; ++c) direction[3 * c + axis] = column[c];
    }
    const double* d = direction;
    const double det = d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6]) +
                       d[2] * (d[3] * d[7] - d[4] * d[6]);
    if (std::fabs(det) < 1e-6) return Status::Corrupt(raw.matrix_key + " is degenerate (axes are parallel)");
    return Status::Ok();
}

Status missing(const char* name) {
    return Status::Corrupt(std::string("missing MetaImage field ") + name);
}

// ObjectType, NDims, ElementType, channels and DimSize: what the voxels are.
Status interpret_format(const RawHeader& raw, const ReadLimits& limits, Header& h) {
    if (raw.object_type && *raw.object_type != "Image") {
        return unsupported("ObjectType " + quote(*raw.object_type) + " is not supported (only Image)");
    }
    if (!raw.ndims) return missing("NDims");
    auto ndims = parse_int<int64_t>(*raw.ndims);
    if (!ndims || *ndims < 1) return Status::Corrupt("bad NDims " + quote(*raw.ndims));
    if (*ndims != 3) return unsupported("NDims " + std::to_string(*ndims) + " is not supported (only 3)");

    if (!raw.element_type) return missing("ElementType");
    auto type = element_type(*raw.element_type);
    if (!type.ok()) return type.status();
    h.type = *type;
    if (raw.channels) {
        auto n = parse_int<int64_t>(*raw.channels);
        if (!n || *n < 1) return Status::Corrupt("bad ElementNumberOfChannels " + quote(*raw.channels));
        if (*n != 1)
            return unsupported("ElementNumberOfChannels " + std::to_string(*n) +
                               " is not supported (only 1)");
    }

    if (!raw.dim_size) return missing("DimSize");
    WVOL_RETURN_IF_ERROR(
        detail::parse_sizes(*raw.dim_size, {"DimSize", "NDims", "DimSize", "bad DimSize value"}, h.sizes));
    // Before anything is allocated or read.
    auto bytes = detail::checked_volume_bytes(h.sizes, h.type, limits);
    if (!bytes.ok()) return bytes.status();
    h.bytes = *bytes;
    return Status::Ok();
}

// BinaryData, byte order and compression: how the voxels are stored.
Status interpret_encoding(const RawHeader& raw, Header& h) {
    if (raw.binary) {
        auto binary = parse_bool("BinaryData", *raw.binary);
        if (!binary.ok()) return binary.status();
        if (!*binary) return unsupported("BinaryData False (voxels as text) is not supported");
    }
    if (raw.msb) {
        auto msb = parse_bool(raw.msb_key, *raw.msb);
        if (!msb.ok()) return msb.status();
        h.big_endian = *msb;
    }
    if (raw.compressed) {
        auto compressed = parse_bool("CompressedData", *raw.compressed);
        if (!compressed.ok()) return compressed.status();
        h.compressed = *compressed;
    }
    if (raw.compressed_size && h.compressed) {
        auto n = parse_int<uint64_t>(*raw.compressed_size);
        if (!n) return Status::Corrupt("bad CompressedDataSize " + quote(*raw.compressed_size));
        // 0 is what MetaIO writes for "unknown": the data run to the end of the file.
        if (*n > 0) h.compressed_size = *n;
    }
    return Status::Ok();
}

Status interpret_geometry(const RawHeader& raw, Header& h) {
    // ElementSize is the voxel's physical extent; MetaIO uses it only for the spacing
    // when no ElementSpacing is given.
    const std::optional<std::string>& spacing = raw.spacing ? raw.spacing : raw.size;
    if (spacing) {
        const std::string key = raw.spacing ? "ElementSpacing" : "ElementSize";
        WVOL_RETURN_IF_ERROR(parse_numbers(key, *spacing, 3, h.spacing));
        for (double s : h.spacing) {
            if (s == 0) return Status::Corrupt(key + " must be nonzero");
        }
    }
    if (raw.offset) WVOL_RETURN_IF_ERROR(parse_numbers(raw.offset_key, *raw.offset, 3, h.origin));
    if (raw.matrix) WVOL_RETURN_IF_ERROR(parse_direction(raw, h.direction));
    // A negative spacing is the same geometry as a positive one along the reversed axis.
    for (int axis = 0; axis < 3; ++axis) {
        if (h.spacing[axis] < 0) {
            h.spacing[axis] = -h.spacing[axis];
            for (int c = 0; c < 3; ++c) h.direction[3 * c + axis] = -h.direction[3 * c + axis];
        }
    }
    return Status::Ok();
}

// HeaderSize and ElementDataFile: where the voxels are.
Status interpret_location(const RawHeader& raw, Header& h) {
    if (raw.header_size) {
        auto v = parse_int<int64_t>(*raw.header_size);
        if (!v || *v < -1) return Status::Corrupt("bad HeaderSize " + quote(*raw.header_size));
        h.header_size = *v;
        if (h.compressed && h.header_size < 0) {
            return unsupported("HeaderSize -1 (data at end of file) cannot be used with CompressedData");
        }
    }
    if (!raw.data_file) return missing("ElementDataFile");
    const std::string& name = *raw.data_file;
    if (name.empty()) return Status::Corrupt("empty ElementDataFile");
    if (lower(name) == "local") return Status::Ok();
    if (name.substr(0, 4) == "LIST") {
        return unsupported("ElementDataFile LIST (one data file per slice) is not supported");
    }
    if (name.find('%') != std::string::npos) {
        return unsupported("ElementDataFile pattern " + quote(name) +
                           " (one data file per slice) is not supported");
    }
    h.data_file = name;
    return Status::Ok();
}

Result<Header> interpret(const RawHeader& raw, const ReadLimits& limits) {
    Header h;
    WVOL_RETURN_IF_ERROR(interpret_format(raw, limits, h));
    WVOL_RETURN_IF_ERROR(interpret_encoding(raw, h));
    WVOL_RETURN_IF_ERROR(interpret_geometry(raw, h));
    WVOL_RETURN_IF_ERROR(interpret_location(raw, h));
    return h;
}

std::string need_message(const std::string& what, uint64_t have, size_t need) {
    return what + " has " + std::to_string(have) + " bytes, DimSize and ElementType need " +
           std::to_string(need);
}

// Inflates `length` bytes at `offset` (zlib or gzip) into exactly `size` bytes of `out`.
Status inflate_data(detail::InputFile& file, uint64_t offset, uint64_t length, uint8_t* out,
                    size_t size, const std::string& what) {
    // One stream, as MetaIO writes it; its header zlib or gzip alike, as MetaIO accepts.
    detail::Inflater::Options options;
    options.members = false;
    options.length = length;
    options.invalid = what + " is not valid zlib data";
    options.codec = "zlib";
    options.cut = what + " ends within its compressed data";
    detail::Inflater zlib(file, offset, std::move(options));
    WVOL_RETURN_IF_ERROR(zlib.start());
    auto got = zlib.read(out, size);
    if (!got.ok()) return got.status();
    const std::string need = "DimSize and ElementType need " + std::to_string(size);
    if (*got < size) {
        return Status(ErrorCode::kTruncated,
                      what + (zlib.ended() ? " decompresses to " : " ends after ") + std::to_string(*got) +
                          (zlib.ended() ? " bytes, " : " decompressed bytes, ") + need);
    }
    auto end = zlib.finish();
    if (!end.ok()) return end.status();
    if (*end == detail::Inflater::End::kMoreData) {
        return Status::Corrupt(what + " decompresses to more than the " + std::to_string(size) +
                               " bytes DimSize and ElementType need");
    }
    if (*end == detail::Inflater::End::kCutShort) {
        return Status(ErrorCode::kTruncated, what + " ends before its zlib trailer");
    }
    return Status::Ok();
}

// The voxels from `start` to the end of the file, inflated when compressed; HeaderSize -1:
// the last bytes of the file.
Status read_stored(detail::InputFile& src, uint64_t start, const Header& h, const std::string& what,
                   Volume& v) {
    const uint64_t file_size = src.size();
    const uint64_t available = file_size - std::min(file_size, start);
    if (h.compressed) {
        uint64_t length = available;
        if (h.compressed_size) {
            if (*h.compressed_size > available) {
                return Status(ErrorCode::kTruncated, what + " has " + std::to_string(available) +
                                                         " bytes, CompressedDataSize is " +
                                                         std::to_string(*h.compressed_size));
            }
            length = *h.compressed_size;
        }
        WVOL_RETURN_IF_ERROR(detail::allocate(v.data, h.bytes));
        return inflate_data(src, start, length, v.data.data(), h.bytes, what);
    }
    auto need = [&](uint64_t have) { return need_message(what, have, h.bytes); };
    if (available < h.bytes) {
        return Status(ErrorCode::kTruncated,
                      need(available) + (h.header_size > 0 ? " (after HeaderSize)" : ""));
    }
    return detail::read_voxels(src, h.header_size < 0 ? file_size - h.bytes : start, h, v, need);
}

// After the ElementDataFile line or in the data file, or from HeaderSize.
Status read_data(detail::VoxelSource& src, const Header& h, Volume& v) {
    if (h.compressed) src.what = "compressed " + src.what;
    uint64_t start = src.start;
    if (h.header_size > 0) {
        // MetaIO counts HeaderSize from the start of the file, the header's own file too.
        if (!h.data_file && uint64_t(h.header_size) < start) {
            return Status::Corrupt("HeaderSize " + std::to_string(h.header_size) +
                                   " points inside the header, which ends at byte " + std::to_string(start));
        }
        start = uint64_t(h.header_size);
    }
    return read_stored(*src.file, start, h, src.what, v);
}

}  // namespace

namespace detail {

Status open_metaimage_stream(const std::string& path, const ReadLimits& limits, VolumeLayout& layout,
                             StreamSource& src) {
    auto h = open_header_stream<Header>(path, limits, "MetaImage", read_header, interpret, src);
    if (!h.ok()) return h.status();
    layout = *h;
    // As read_data and read_stored, checked now but for what only inflating tells.
    std::string& what = src.voxels.what;
    if (h->compressed) what = "compressed " + what;
    uint64_t start = src.voxels.start;
    if (h->header_size > 0) {
        if (!h->data_file && uint64_t(h->header_size) < start)
            return Status::Corrupt("HeaderSize " + std::to_string(h->header_size) +
                                   " points inside the header, which ends at byte " + std::to_string(start));
        start = uint64_t(h->header_size);
    }
    const uint64_t file_size = src.voxels.file->size();
    const uint64_t available = file_size - std::min(file_size, start);
    if (h->compressed) {
        src.compressed = true;
        src.offset = start;
        src.inflate.members = false;
        src.inflate.length = available;
        if (h->compressed_size) {
            if (*h->compressed_size > available)
                return Status(ErrorCode::kTruncated, what + " has " + std::to_string(available) +
                                                         " bytes, CompressedDataSize is " +
                                                         std::to_string(*h->compressed_size));
            src.inflate.length = *h->compressed_size;
        }
        src.inflate.invalid = what + " is not valid zlib data";
        src.inflate.codec = "zlib";
        src.inflate.cut = what + " ends within its compressed data";
        return Status::Ok();
    }
    if (available < h->bytes)
        return Status(ErrorCode::kTruncated,
                      need_message(what, available, h->bytes) + (h->header_size > 0 ? " (after HeaderSize)" : ""));
    src.offset = h->header_size < 0 ? file_size - h->bytes : start;
    return Status::Ok();
}

}  // namespace detail

Result<Volume> read_metaimage(const std::string& path, const ReadLimits& limits) {
    return detail::read_header_and_voxels(path, limits, "MetaImage", read_header, interpret, read_data);
}

namespace detail {
namespace {

constexpr auto number = shortest_number;

// ITK's three letters: for each index axis, the patient side it starts from (LPS world:
// an axis running toward +x starts at the Right). Each axis takes the world axis its
// direction is most aligned with, the strongest pairing first, so the letters always
// name three different world axes.
std::string anatomical_orientation(const double direction[9]) {
    static const char kFrom[3][2] = {{'R', 'L'}, {'A', 'P'}, {'I', 'S'}};
    std::string letters(3, '?');
    bool axis_done[3] = {false, false, false}, world_done[3] = {false, false, false};
    for (int round = 0; round < 3; ++round) {
        int best_axis = -1, best_world = -1;
        double best = -1;
        for (int axis = 0; axis < 3; ++axis)
            for (int world = 0; world < 3; ++world)
                if (!axis_done[axis] && !world_done[world] &&
                    std::fabs(direction[3 * world + axis]) > best) {
                    best = std::fabs(direction[3 * world + axis]);
                    best_axis = axis;
                    best_world = world;
                }
        axis_done[best_axis] = world_done[best_world] = true;
        letters[best_axis] = kFrom[best_world][direction[3 * best_world + best_axis] < 0 ? 1 : 0];
    }
    return letters;
}

std::string metaimage_header(const VolumeView& v, const std::string& data_file) {
    std::string matrix;
    for (int axis = 0; axis < 3; ++axis)
        for (int c = 0; c < 3; ++c) {
            if (!matrix.empty()) matrix += ' ';
            matrix += number(v.direction[3 * c + axis]);
        }
    std::string h = "ObjectType = Image\nNDims = 3\nBinaryData = True\n";
    // Native order, declared: no byte swapping on either side for the common case.
    h += std::string("BinaryDataByteOrderMSB = ") + (kHostBigEndian ? "True" : "False") + "\n";
    h += "CompressedData = False\n";
    h += "TransformMatrix = " + matrix + "\n";
    h += "Offset = " + number(v.origin[0]) + " " + number(v.origin[1]) + " " + number(v.origin[2]) + "\n";
    h += "CenterOfRotation = 0 0 0\n";
    h += "AnatomicalOrientation = " + anatomical_orientation(v.direction) + "\n";
    h += "ElementSpacing = " + number(v.spacing[0]) + " " + number(v.spacing[1]) + " " +
         number(v.spacing[2]) + "\n";
    h += "DimSize = " + std::to_string(v.dims.x) + " " + std::to_string(v.dims.y) + " " +
         std::to_string(v.dims.z) + "\n";
    h += std::string("ElementType = ") + element_type_name(v.type) + "\n";
    h += "ElementDataFile = " + (data_file.empty() ? std::string("LOCAL") : data_file) + "\n";
    return h;
}

}  // namespace

Status write_metaimage(const std::string& path, const VolumeView& volume, const SliceFill& fill,
                       const WriteOptions& options) {
    const bool inline_data = path.size() >= 4 && lower(path.substr(path.size() - 4)) == ".mha";
    if (inline_data) {
        const std::string header = metaimage_header(volume, "");
        AtomicFile file;
        WVOL_RETURN_IF_ERROR(file.open(path, options));
        WVOL_RETURN_IF_ERROR(file.write(header.data(), header.size()));
        WVOL_RETURN_IF_ERROR(write_slices(file, volume, fill, false));
        return file.commit();
    }

    // .mhd: the data go to <stem>.raw beside the header.
    const std::string data_path = path.substr(0, path.size() - 4) + ".raw";
    const size_t slash = data_path.rfind('/');
    const std::string data_name = slash == std::string::npos ? data_path : data_path.substr(slash + 1);
    return write_detached(path, metaimage_header(volume, data_name), data_path, data_name, options,
                          [&](AtomicFile& data) { return write_slices(data, volume, fill, false); });
}

}  // namespace detail
}  // namespace wvol::io
