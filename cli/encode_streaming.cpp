#include "encode_streaming.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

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

// Another rank's view of rank 0's temporary: its chunks written in place, then fsynced.
class RankSink final : public FileSink {
public:
    ~RankSink() {
        if (fd_ >= 0) ::close(fd_);
    }
    Status open(const std::string& path) {
        fd_ = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
        return fd_ >= 0 ? Status::Ok() : Status(ErrorCode::kIo, std::string("cannot open ") + std::strerror(errno));
    }
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        const auto* p = static_cast<const uint8_t*>(data);
        while (n > 0) {
            const ssize_t w = ::pwrite(fd_, p, n, off_t(offset));
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0) return Status(ErrorCode::kIo, std::string("write failed: ") + std::strerror(errno));
            p += w, offset += uint64_t(w), n -= size_t(w);
        }
        return Status::Ok();
    }
    Status sync() {
        return ::fsync(fd_) == 0 ? Status::Ok() : Status(ErrorCode::kIo, std::string("fsync failed: ") + std::strerror(errno));
    }

private:
    int fd_ = -1;
};

Result<EncodeStats> encode_over_ranks(io::VolumeStream& stream, const std::string& output, bool force,
                                      const EncodeOptions& opt, render::Distributed& dist, const std::string& tool,
                                      const std::string& input) {
    auto fail = [&](const std::string& file, const Status& s) { dist.abort(tool + ": " + file + ": " + s.message()); };
    io::AtomicFile out;
    std::string temp;
    if (dist.rank() == 0) {
        if (Status s = out.open(output, io::WriteOptions{force}); !s.ok()) fail(output, s);
        register_temp_file(out.temp_path());
        temp = out.temp_path();
    }
    temp = dist.broadcast(temp);
    TempFileSink root_sink(out);
    RankSink rank_sink;
    if (dist.rank() != 0)
        if (Status s = rank_sink.open(temp); !s.ok()) fail(output, s);
    FileSink& sink = dist.rank() == 0 ? static_cast<FileSink&>(root_sink) : rank_sink;
    StreamReader reader(stream);
    auto group = dist.encode_group();
    auto stats = encode_streaming(stream.shape().view(), reader, sink, opt, *group);
    if (!stats.ok()) fail(root_sink.failed ? output : input, stats.status());
    if (dist.rank() != 0)
        if (Status s = rank_sink.sync(); !s.ok()) fail(output, s);
    dist.barrier();  // every rank's chunks are in the file
    if (dist.rank() == 0) {
        if (Status s = out.commit(); !s.ok()) fail(output, s);
        register_temp_file("");
    }
    return stats;
}

}  // namespace

Result<EncodeStats> encode_streaming_to(io::VolumeStream& stream, const std::string& output, bool force,
                                        const EncodeOptions& opt, bool& output_failed, render::Distributed& dist,
                                        const std::string& tool, const std::string& input) {
    output_failed = false;
    if (dist.active()) return encode_over_ranks(stream, output, force, opt, dist, tool, input);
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
