// Streaming encode (wvol.h, encode_streaming): the same bytes as the in-memory encoder for
// every voxel type, depths that are not a multiple of 16, chunks spanning layers, lossless,
// lossy at keeps from a few coefficients to all, bounded, with either entropy stage, on
// the adversarial cases and on real CT; what it refuses; a failing reader or sink.
#include <cstring>
#include <string>
#include <vector>

#include "data_files.h"
#include "doctest/doctest.h"
#include "test_util.h"
#include "wvol/eval/stability.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;

namespace {

using wvol::test::must_encode;

// Slabs copied out of a volume in memory; counts the passes (reads starting at z = 0), and
// fails the read of slice `fail_at` when set.
class MemoryReader final : public SlabReader {
public:
    explicit MemoryReader(const VolumeView& v) : v_(v) {}
    Status read(uint32_t z0, uint32_t nz, void* out) override {
        REQUIRE(z0 + nz <= v_.dims.z);
        if (z0 == 0) ++passes;
        CHECK(z0 == next_z_ % v_.dims.z);  // in order, from 0, every pass
        next_z_ = z0 + nz;
        if (fail_at >= z0 && fail_at < z0 + nz) return Status(ErrorCode::kTruncated, "slab unreadable");
        const size_t slice = size_t(v_.dims.x) * v_.dims.y * voxel_size(v_.type);
        std::memcpy(out, static_cast<const uint8_t*>(v_.data) + z0 * slice, nz * slice);
        return Status::Ok();
    }
    int passes = 0;
    uint32_t fail_at = UINT32_MAX;

private:
    const VolumeView& v_;
    uint64_t next_z_ = 0;
};

class VectorSink final : public FileSink {
public:
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        if (full_after && offset + n > full_after) return Status(ErrorCode::kNoSpace, "no space left");
        if (bytes.size() < offset + n) bytes.resize(offset + n);
        std::memcpy(bytes.data() + offset, data, n);
        return Status::Ok();
    }
    std::vector<uint8_t> bytes;
    uint64_t full_after = 0;
};

// Streams v with o and checks the file against encode()'s, byte for byte.
void check_same(const VolumeView& v, const EncodeOptions& o, int want_passes) {
    const Encoded e = must_encode(v, o);
    MemoryReader reader(v);
    VectorSink sink;
    auto s = encode_streaming(v, reader, sink, o);
    REQUIRE_MESSAGE(s.ok(), s.status().message());
    CHECK(reader.passes <= want_passes);
    REQUIRE(sink.bytes.size() == e.bytes.size());
    CHECK(sink.bytes == e.bytes);
    CHECK(s->file_bytes == e.bytes.size());
    CHECK(s->kept_details == e.stats.kept_details);
    CHECK(s->exact_blocks == e.stats.exact_blocks);
    CHECK(s->limited_cells == e.stats.limited_cells);
    CHECK(s->threshold == e.stats.threshold);
    CHECK(s->error.max_abs_error == e.stats.error.max_abs_error);
    CHECK(s->error.original_min == e.stats.error.original_min);
    CHECK(s->error.original_max == e.stats.error.original_max);
    CHECK(s->error.rmse == doctest::Approx(e.stats.error.rmse).epsilon(1e-9));
}

void check_modes(const VolumeView& v) {
    check_same(v, test::lossless(), 1);
    for (double keep : {0.05, 3.0, 7.0, 100.0}) {
        CAPTURE(keep);
        check_same(v, test::lossy(keep), 3);
    }
}

}  // namespace

TEST_SUITE("stream") {
    TEST_CASE("streaming gives encode()'s bytes for every type, mode and depth") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            for (Dims d : {Dims{40, 24, 37}, Dims{17, 33, 16}, Dims{8, 8, 3}}) {
                CAPTURE(int(type));
                CAPTURE(d.z);
                const test::TestVolume t = test::make_volume(type, d, 11, true);
                check_modes(t.view());
            }
        }
    }

    TEST_CASE("streaming: chunks across layers, the zstd stage, a bound, a step ratio") {
        const test::TestVolume t = test::make_volume(VoxelType::kI16, {50, 40, 45}, 3);
        EncodeOptions o = test::lossy(7);
        o.blocks_per_chunk = 5;  // 12 blocks a layer: chunks straddle layers
        check_same(t.view(), o, 3);
        o.entropy = EntropyStage::kZstd;
        check_same(t.view(), o, 3);
        o = test::lossy(5);
        o.max_error = 20;
        o.blocks_per_chunk = 7;
        check_same(t.view(), o, 3);
        o = test::lossy(10);
        o.step_ratio = 1.5;
        check_same(t.view(), o, 3);
        EncodeOptions l = test::lossless();
        l.blocks_per_chunk = 3;
        check_same(t.view(), l, 1);
    }

    TEST_CASE("streaming gives encode()'s bytes on every adversarial case") {
        for (const std::string& name : eval::stability_case_names()) {
            CAPTURE(name);
            const eval::StabilityCase c = eval::make_stability_case(name);
            check_same(c.volume.view(), test::lossy(5), 3);
            check_same(c.volume.view(), test::lossless(), 1);
        }
    }

    TEST_CASE("streaming refuses what needs the whole volume, and passes on read and write errors") {
        const test::TestVolume t = test::make_volume(VoxelType::kU16, {32, 32, 40}, 5);
        const VolumeView v = t.view();
        auto code = [&](const EncodeOptions& o) {
            MemoryReader reader(v);
            VectorSink sink;
            auto s = encode_streaming(v, reader, sink, o);
            return s.ok() ? ErrorCode::kOk : s.status().code();
        };
        EncodeOptions o;
        o.target_rmse = 3;
        CHECK(code(o) == ErrorCode::kUnsupported);
        o = {};
        o.keep_percent = 0;  // the bound alone: its keep searched
        o.max_error = 3;
        CHECK(code(o) == ErrorCode::kUnsupported);
        o = test::lossy(7);
        o.scene.visible = {{100, 200}};
        CHECK(code(o) == ErrorCode::kUnsupported);
        CHECK(code(test::lossy(0)) == ErrorCode::kInvalidArgument);

        for (bool lossless : {false, true}) {
            MemoryReader reader(v);
            reader.fail_at = 20;
            VectorSink sink;
            auto s = encode_streaming(v, reader, sink, lossless ? test::lossless() : test::lossy(7));
            REQUIRE(!s.ok());
            CHECK(s.status().code() == ErrorCode::kTruncated);
        }
        MemoryReader reader(v);
        VectorSink sink;
        sink.full_after = 600;  // past the tables, within the chunks
        auto s = encode_streaming(v, reader, sink, test::lossy(7));
        REQUIRE(!s.ok());
        CHECK(s.status().code() == ErrorCode::kNoSpace);
    }
}

TEST_SUITE("data") {
    TEST_CASE("streaming gives encode()'s bytes on cthead") {
        auto path = test::data_file("cthead.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        check_same(v->view(), test::lossy(7), 3);
        check_same(v->view(), test::lossless(), 1);
    }
}
