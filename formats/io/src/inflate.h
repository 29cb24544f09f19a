// Private to formats/io: zlib and gzip decompression of a span of a file, for the readers
// whose voxels may be compressed (NRRD gzip, MetaImage CompressedData, NIfTI .nii.gz).
//
// The readers differ in what they accept around the voxels (concatenated gzip members,
// data past the voxels, a declared compressed size), so this class only inflates and
// tells how the stream ended; each reader words its own errors about short or long data.
#pragma once

#include <zlib.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "endian.h"

namespace wvol::io::detail {

class Inflater {
public:
    struct Options {
        // 15 + 32: zlib or gzip header, told apart by zlib; 15 + 16: gzip only.
        int window_bits = 15 + 32;
        // Concatenated members form one stream of data (gzip files may hold several).
        bool members = true;
        // The compressed bytes from the start offset; none: up to the end of the file.
        std::optional<uint64_t> length;
        // The message for data zlib rejects; zlib's reason is appended in parentheses.
        std::string invalid;
        // "gzip" or "zlib", for the out-of-memory messages.
        const char* codec = "gzip";
        // With a length: the message when the file ends before it (the file shrank).
        std::string cut;
    };

    Inflater(InputFile& file, uint64_t offset, Options options);
    ~Inflater();
    Inflater(const Inflater&) = delete;
    Inflater& operator=(const Inflater&) = delete;

    Status start();

    // Up to n bytes; fewer only where the data end (see ended()).
    Result<size_t> read(void* out, size_t n);
    // Drops up to n bytes; returns how many were dropped, fewer only where the data end.
    Result<uint64_t> skip(uint64_t n);

    // How the data go on after what has been read: the stream reaches its trailer (whose
    // check inflate verifies), more data follow, or the input ends within the stream.
    // zlib may yield more data and fail (a bad trailer check) in one call: with
    // `errors_first` the failure is returned (NIfTI), else the data (NRRD and MetaImage,
    // which look no further once data follow).
    enum class End { kTrailer, kMoreData, kCutShort };
    Result<End> finish(bool errors_first = false);

    // The last member reached its trailer.
    bool ended() const { return member_ended_; }

private:
    Status refill();
    Status inflate_some(uint8_t* out, size_t n, size_t& made);
    Status invalid() const;

    InputFile& file_;
    uint64_t offset_;        // of the next compressed bytes to read
    uint64_t consumed_ = 0;  // compressed bytes read so far
    Options options_;
    z_stream zs_{};
    bool started_ = false, in_eof_ = false, member_ended_ = false, cut_short_ = false;
    std::vector<uint8_t> in_;
};

}  // namespace wvol::io::detail
