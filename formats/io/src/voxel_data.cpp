// A text header with its voxels: lines, data location, reading and detached writing
// (voxel_data.h).
#include "voxel_data.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <new>

#include "text.h"

namespace wvol::io::detail {

Status HeaderLines::read(InputFile& file, const char* format) {
    format_ = format;
    try {
        text_.resize(size_t(std::min<uint64_t>(file.size(), kMaxHeaderBytes)));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory,
                      std::string("cannot allocate memory for the ") + format + " header");
    }
    auto got = file.read_at(0, text_.data(), text_.size());
    if (!got.ok()) return got.status();
    text_.resize(*got);
    whole_file_ = text_.size() == file.size();
    return Status::Ok();
}

Status HeaderLines::too_long() const {
    return Status(ErrorCode::kTooLarge, std::string(format_) + " header is longer than " +
                                            std::to_string(kMaxHeaderBytes) + " bytes");
}

Result<std::string_view> HeaderLines::next() {
    ++line_number_;
    const size_t nl = text_.find('\n', pos_);
    const size_t end = nl == std::string::npos ? text_.size() : nl;
    if (end - pos_ > kMaxLineBytes) {
        return Status::Corrupt(std::string(format_) + " header line " + std::to_string(line_number_) +
                               " is longer than " + std::to_string(kMaxLineBytes) + " bytes");
    }
    if (nl == std::string::npos && !whole_file_) return too_long();
    const std::string_view line(text_.data() + pos_, end - pos_);
    last_ = nl == std::string::npos;
    pos_ = last_ ? text_.size() : nl + 1;
    return line;
}

Status parse_sizes(std::string_view value, const SizeWords& words, uint64_t sizes[3]) {
    const auto tokens = split_ws(value);
    if (tokens.size() != 3) {
        return Status::Corrupt(std::string(words.field) + " has " + std::to_string(tokens.size()) +
                               " values, " + words.count + " is 3");
    }
    for (int i = 0; i < 3; ++i) {
        const std::string_view t = tokens[i];
        uint64_t v = 0;
        auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (ec == std::errc::result_out_of_range) {
            return Status(ErrorCode::kTooLarge, std::string(words.item) + " " + std::string(t) + " on axis " +
                                                    std::to_string(i) + " is too large");
        }
        if (ec != std::errc() || p != t.data() + t.size())
            return Status::Corrupt(std::string(words.bad) + " " + quote(t));
        if (v == 0) return Status::Corrupt(std::string(words.item) + " 0 on axis " + std::to_string(i));
        sizes[i] = v;
    }
    return Status::Ok();
}

Status locate_voxels(InputFile& header_file, const std::string& header_path, uint64_t header_end,
                     const std::optional<std::string>& data_file, VoxelSource& out) {
    out.file = &header_file;
    out.start = header_end;
    out.what = "data after the header";
    if (!data_file) return Status::Ok();
    std::string data_path = *data_file;
    const size_t slash = header_path.rfind('/');
    if (data_path.front() != '/' && slash != std::string::npos) {
        data_path = header_path.substr(0, slash + 1) + data_path;
    }
    out.what = "data file " + *data_file;
    WVOL_RETURN_IF_ERROR(out.data_file.open(data_path, out.what));
    if (!out.data_file.regular()) return unsupported(out.what + " is not a regular file");
    out.file = &out.data_file;
    out.start = 0;
    return Status::Ok();
}

Volume empty_volume(const VolumeLayout& layout) {
    Volume v;
    v.type = layout.type;
    v.dims = Dims{uint32_t(layout.sizes[0]), uint32_t(layout.sizes[1]), uint32_t(layout.sizes[2])};
    std::copy(layout.spacing, layout.spacing + 3, v.spacing);
    std::copy(layout.origin, layout.origin + 3, v.origin);
    std::copy(layout.direction, layout.direction + 9, v.direction);
    return v;
}

void to_host_order(Volume& v, const VolumeLayout& layout) {
    if (layout.big_endian != kHostBigEndian) {
        swap_bytes(v.data.data(), layout.bytes / voxel_size(layout.type), voxel_size(layout.type));
    }
}

Status read_voxels(InputFile& file, uint64_t offset, const VolumeLayout& layout, Volume& v,
                   const std::function<std::string(uint64_t)>& need) {
    WVOL_RETURN_IF_ERROR(allocate(v.data, layout.bytes));
    auto got = file.read_at(offset, v.data.data(), layout.bytes);
    if (!got.ok()) return got.status();
    if (*got < layout.bytes) return Status(ErrorCode::kTruncated, need(*got));
    return Status::Ok();
}

Status write_detached(const std::string& path, const std::string& header, const std::string& data_path,
                      const std::string& data_name, const WriteOptions& options,
                      const std::function<Status(AtomicFile&)>& write_data) {
    AtomicFile data, head;
    Status st = data.open(data_path, options);
    if (!st.ok()) return Status(st.code(), "data file " + data_name + ": " + st.message());
    WVOL_RETURN_IF_ERROR(head.open(path, options));
    st = write_data(data);
    if (st.ok()) st = data.commit();
    if (!st.ok()) return Status(st.code(), "data file " + data_name + ": " + st.message());
    st = head.write(header.data(), header.size());
    if (st.ok()) st = head.commit();
    // With overwrite the old pair is already gone; nothing better can be done.
    if (!st.ok() && !options.overwrite) ::unlink(data_path.c_str());
    return st;
}

}  // namespace wvol::io::detail
