#include "encode_streaming.h"

#include "common.h"

namespace wvol::cli {
namespace {

class StreamReader final : public SlabReader {
public:
    explicit StreamReader(io::VolumeStream& s) : s_(s) {}
    Status read(uint32_t z0, uint32_t nz, void* out) override { return s_.read(z0, nz, out); }

private:
    io::VolumeStream& s_;
};

// Records whether a failure was the output's, so the message can name the right file.
class TempFileSink final : public FileSink {
public:
    explicit TempFileSink(io::AtomicFile& f) : f_(f) {}
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        Status s = f_.write_at(offset, data, n);
        failed |= !s.ok();
        return s;
    }
    bool failed = false;

private:
    io::AtomicFile& f_;
};

}  // namespace

Result<EncodeStats> encode_streaming_to(io::VolumeStream& stream, const std::string& output, bool force,
                                        const EncodeOptions& opt, bool& output_failed) {
    output_failed = false;
    io::AtomicFile out;
    if (Status s = out.open(output, io::WriteOptions{force}); !s.ok()) {
        output_failed = true;
        return s;
    }
    register_temp_file(out.temp_path());
    StreamReader reader(stream);
    TempFileSink sink(out);
    auto stats = encode_streaming(stream.shape().view(), reader, sink, opt);
    Status s = stats.ok() ? out.commit() : stats.status();
    output_failed = sink.failed || (stats.ok() && !s.ok());
    register_temp_file("");  // (the temporary is gone: committed, or abandoned by ~AtomicFile)
    if (!s.ok()) return s;
    return stats;
}

}  // namespace wvol::cli
