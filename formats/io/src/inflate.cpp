// zlib and gzip decompression of a span of a file (inflate.h).
#include "inflate.h"

#include <algorithm>
#include <new>

namespace wvol::io::detail {

Inflater::Inflater(InputFile& file, uint64_t offset, Options options)
    : file_(file), offset_(offset), options_(std::move(options)) {}

Inflater::~Inflater() {
    if (started_) inflateEnd(&zs_);
}

Status Inflater::start() {
    const uint64_t buffer = std::min<uint64_t>(options_.length.value_or(UINT64_MAX), uint64_t(1) << 20);
    try {
        in_.resize(size_t(buffer));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory,
                      std::string("cannot allocate a ") + options_.codec + " buffer");
    }
    if (inflateInit2(&zs_, options_.window_bits) != Z_OK) {
        return Status(ErrorCode::kOutOfMemory,
                      std::string("cannot start ") + options_.codec + " decompression");
    }
    started_ = true;
    in_eof_ = options_.length == uint64_t(0);
    return Status::Ok();
}

Status Inflater::invalid() const {
    return Status::Corrupt(options_.invalid + (zs_.msg ? std::string(" (") + zs_.msg + ")" : std::string()));
}

// Loads the next compressed bytes once zlib has taken all it had.
Status Inflater::refill() {
    if (zs_.avail_in > 0 || in_eof_) return Status::Ok();
    size_t n = in_.size();
    if (options_.length) n = size_t(std::min<uint64_t>(n, *options_.length - consumed_));
    auto got = file_.read_at(offset_, in_.data(), n);
    if (!got.ok()) return got.status();
    if (options_.length && *got < n) return Status(ErrorCode::kTruncated, options_.cut);
    offset_ += *got;
    consumed_ += *got;
    // Without a length the end shows as a read of nothing; with one, once it is all read.
    in_eof_ = options_.length ? consumed_ == *options_.length : *got == 0;
    zs_.next_in = in_.data();
    zs_.avail_in = uInt(*got);
    return Status::Ok();
}

// One inflate call into out[0, n); notes the end of a member or of the input. `made`
// is set on failure too.
Status Inflater::inflate_some(uint8_t* out, size_t n, size_t& made) {
    made = 0;
    WVOL_RETURN_IF_ERROR(refill());
    const uInt avail = uInt(std::min<size_t>(n, size_t(1) << 30));
    zs_.next_out = out;
    zs_.avail_out = avail;
    const int rc = inflate(&zs_, Z_NO_FLUSH);
    made = avail - zs_.avail_out;
    if (rc == Z_STREAM_END) {
        member_ended_ = true;
    } else if (rc == Z_BUF_ERROR || (rc == Z_OK && made == 0 && zs_.avail_in == 0)) {
        if (in_eof_) cut_short_ = true;
    } else if (rc == Z_MEM_ERROR) {
        return Status(ErrorCode::kOutOfMemory,
                      std::string("out of memory in ") + options_.codec + " decompression");
    } else if (rc != Z_OK) {
        return invalid();
    }
    return Status::Ok();
}

Result<size_t> Inflater::read(void* out, size_t n) {
    auto* p = static_cast<uint8_t*>(out);
    size_t done = 0;
    while (done < n && !cut_short_) {
        if (member_ended_) {
            if (!options_.members) break;
            WVOL_RETURN_IF_ERROR(refill());
            if (zs_.avail_in == 0) break;
            if (inflateReset(&zs_) != Z_OK) return Status::Corrupt(options_.invalid);
            member_ended_ = false;
        }
        size_t made = 0;
        WVOL_RETURN_IF_ERROR(inflate_some(p + done, n - done, made));
        done += made;
    }
    return done;
}

Result<uint64_t> Inflater::skip(uint64_t n) {
    uint8_t scratch[1 << 14];
    uint64_t done = 0;
    while (done < n) {
        auto got = read(scratch, size_t(std::min<uint64_t>(sizeof scratch, n - done)));
        if (!got.ok()) return got.status();
        if (*got == 0) break;
        done += *got;
    }
    return done;
}

Result<Inflater::End> Inflater::finish(bool errors_first) {
    while (!member_ended_ && !cut_short_) {
        uint8_t extra;
        size_t made = 0;
        const Status st = inflate_some(&extra, 1, made);
        if (!st.ok() && (errors_first || made == 0)) return st;
        if (made > 0) return End::kMoreData;
    }
    return member_ended_ ? End::kTrailer : End::kCutShort;
}

}  // namespace wvol::io::detail
