// Streaming encode (wvol.h, encode_streaming): the same bytes as the in-memory encoder for
// every voxel type, depths that are not a multiple of 16, chunks spanning layers, lossless,
// lossy at keeps from a few coefficients to all, bounded, with either entropy stage, on
// the adversarial cases and on real CT; what it refuses; a failing reader or sink.
#include <barrier>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "data_files.h"
#include "doctest/doctest.h"
#include "test_util.h"
#include "wvol/eval/stability.h"
#include "wvol/block_grid.h"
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
        CHECK((z0 == 0 || z0 == next_z_));  // in order, from 0, every pass (pass 2 may stop early)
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
    CHECK(s->hidden_blocks == e.stats.hidden_blocks);
    CHECK(s->dropped_details == e.stats.dropped_details);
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

// Members of a group encode as threads of one process, meeting at a barrier for each
// collective: the MPI group's logic without MPI.
struct Bus {
    explicit Bus(int n) : size(n), meet(n), u(n), f(n), m(n), d(n), b(n) {}
    int size;
    std::barrier<> meet;
    std::vector<std::vector<uint64_t>> u;
    std::vector<std::vector<float>> f;
    std::vector<std::vector<uint32_t>> m;
    std::vector<std::vector<double>> d;
    std::vector<std::vector<uint8_t>> b;
    std::mutex sink_mu;
    std::vector<uint8_t> file;
};

class ThreadMember final : public EncodeGroup {
public:
    ThreadMember(Bus& bus, int rank) : bus_(bus), rank_(rank) {}
    int rank() const override { return rank_; }
    int size() const override { return bus_.size; }
    Status sum(uint64_t* v, size_t n) override {
        return reduce(bus_.u, v, n, [](uint64_t a, uint64_t b) { return a + b; });
    }
    Status max(float* v, size_t n) override {
        return reduce(bus_.f, v, n, [](float a, float b) { return std::max(a, b); });
    }
    Status min(uint32_t* v, size_t n) override {
        return reduce(bus_.m, v, n, [](uint32_t a, uint32_t b) { return std::min(a, b); });
    }
    Status all_gather(const double* v, size_t n, double* all) override {
        bus_.d[rank_].assign(v, v + n);
        bus_.meet.arrive_and_wait();
        for (int r = 0; r < bus_.size; ++r) std::copy(bus_.d[r].begin(), bus_.d[r].end(), all + r * n);
        bus_.meet.arrive_and_wait();
        return Status::Ok();
    }
    Status exclusive_sum(uint64_t v, uint64_t& below) override {
        bus_.u[rank_].assign(1, v);
        bus_.meet.arrive_and_wait();
        below = 0;
        for (int r = 0; r < rank_; ++r) below += bus_.u[r][0];
        bus_.meet.arrive_and_wait();
        return Status::Ok();
    }
    Status gather_bytes(const std::vector<uint8_t>& mine, std::vector<uint8_t>& all) override {
        bus_.b[rank_] = mine;
        bus_.meet.arrive_and_wait();
        all.clear();
        if (rank_ == 0)
            for (const auto& part : bus_.b) all.insert(all.end(), part.begin(), part.end());
        bus_.meet.arrive_and_wait();
        return Status::Ok();
    }

private:
    template <class V, class Op>
    Status reduce(std::vector<std::vector<V>>& slots, V* v, size_t n, Op op) {
        slots[rank_].assign(v, v + n);
        bus_.meet.arrive_and_wait();
        for (size_t i = 0; i < n; ++i)
            for (int r = 0; r < bus_.size; ++r) v[i] = r == 0 ? slots[0][i] : op(v[i], slots[r][i]);
        bus_.meet.arrive_and_wait();
        return Status::Ok();
    }
    Bus& bus_;
    int rank_;
};

class SharedSink final : public FileSink {
public:
    explicit SharedSink(Bus& bus) : bus_(bus) {}
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        std::lock_guard<std::mutex> lock(bus_.sink_mu);
        if (bus_.file.size() < offset + n) bus_.file.resize(offset + n);
        std::memcpy(bus_.file.data() + offset, data, n);
        return Status::Ok();
    }

private:
    Bus& bus_;
};

// Any slab of a volume in memory, in whatever order a member asks.
class SliceReader final : public SlabReader {
public:
    explicit SliceReader(const VolumeView& v) : v_(v) {}
    Status read(uint32_t z0, uint32_t nz, void* out) override {
        const size_t slice = size_t(v_.dims.x) * v_.dims.y * voxel_size(v_.type);
        std::memcpy(out, static_cast<const uint8_t*>(v_.data) + z0 * slice, nz * slice);
        return Status::Ok();
    }

private:
    const VolumeView& v_;
};

// The file of a group of n members, and every member's stats.
std::vector<uint8_t> group_encode(const VolumeView& v, const EncodeOptions& o, int n,
                                  std::vector<EncodeStats>& stats) {
    Bus bus(n);
    stats.assign(size_t(n), {});
    std::vector<Status> status(static_cast<size_t>(n));
    std::vector<std::thread> members;
    for (int r = 0; r < n; ++r)
        members.emplace_back([&, r] {
            ThreadMember group(bus, r);
            SliceReader reader(v);
            SharedSink sink(bus);
            EncodeOptions mo = o;
            mo.threads = 1;
            auto s = encode_streaming(v, reader, sink, mo, group);
            status[size_t(r)] = s.ok() ? Status::Ok() : s.status();
            if (s.ok()) stats[size_t(r)] = *s;
        });
    for (auto& t : members) t.join();
    for (const Status& s : status) REQUIRE_MESSAGE(s.ok(), s.message());
    return bus.file;
}

void check_group(const VolumeView& v, const EncodeOptions& o) {
    const Encoded e = must_encode(v, o);
    for (int n : {1, 2, 3, 4}) {
        CAPTURE(n);
        std::vector<EncodeStats> stats;
        const std::vector<uint8_t> file = group_encode(v, o, n, stats);
        REQUIRE(file.size() == e.bytes.size());
        CHECK(file == e.bytes);
        for (const EncodeStats& s : stats) {
            CHECK(s.file_bytes == e.bytes.size());
            CHECK(s.kept_details == e.stats.kept_details);
            CHECK(s.exact_blocks == e.stats.exact_blocks);
            CHECK(s.hidden_blocks == e.stats.hidden_blocks);
            CHECK(s.dropped_details == e.stats.dropped_details);
            CHECK(s.error.max_abs_error == e.stats.error.max_abs_error);
            CHECK(s.error.rmse == doctest::Approx(e.stats.error.rmse).epsilon(1e-9));
        }
    }
}

// A ramp along z with texture: a scene of [lo, hi] hides the blocks whose neighbourhood
// lies outside it, and leaves the ones near it.
test::TestVolume ramp(VoxelType type, Dims d, double per_slice) {
    test::TestVolume t{type, d, std::vector<uint8_t>(d.count() * voxel_size(type))};
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double v = per_slice * z + double((x * 7 + y * 3 + z) % 11);
                switch (type) {
                    case VoxelType::kU8: t.set<uint8_t>(i, uint8_t(std::min(v, 255.0))); break;
                    case VoxelType::kI16: t.set<int16_t>(i, int16_t(v - 1000)); break;
                    case VoxelType::kU16: t.set<uint16_t>(i, uint16_t(v)); break;
                    case VoxelType::kF32: t.set<float>(i, float(v) * 0.5f); break;
                }
            }
    return t;
}

}  // namespace

TEST_SUITE("stream") {
    TEST_CASE("streaming with a scene gives encode()'s bytes, spending on the visible or not") {
        const Dims d{72, 56, 75};  // 5 layers, the last of 11 slices
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const double per = type == VoxelType::kU8 ? 3 : 40;
            const test::TestVolume t = ramp(type, d, per);
            const double scale = type == VoxelType::kF32 ? 0.5 : 1, shift = type == VoxelType::kI16 ? -1000 : 0;
            EncodeOptions o = test::lossy(5);
            o.blocks_per_chunk = 4;
            // Slices 30..40 visible: layers 1..2 and their neighbours shown, 4 hidden.
            o.scene.visible = {{(per * 30 + shift) * scale, (per * 40 + shift) * scale}};
            o.scene.description = "test";
            for (bool spend : {false, true}) {
                CAPTURE(spend);
                o.spend_on_visible = spend;
                const Encoded e = must_encode(t.view(), o);
                CHECK(e.stats.hidden_blocks > 0);
                CHECK(e.stats.hidden_blocks < BlockGrid(d).count());
                CHECK(e.stats.dropped_details > 0);
                check_same(t.view(), o, spend ? 4 : 3);
                // Members joining their ranges: one type is enough (the logic is type-free).
                if (type == VoxelType::kI16) check_group(t.view(), o);
            }
            o.max_error = 4 * scale;
            check_same(t.view(), o, 4);
            o.spend_on_visible = false;
            check_same(t.view(), o, 3);
        }
    }

    TEST_CASE("a group encode gives encode()'s bytes for 1 to 4 members") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const test::TestVolume t = test::make_volume(type, {40, 24, 100}, 17, true);
            check_group(t.view(), test::lossy(7));
            check_group(t.view(), test::lossless());
        }
        const test::TestVolume t = test::make_volume(VoxelType::kI16, {50, 40, 45}, 3);
        EncodeOptions o = test::lossy(5);
        o.blocks_per_chunk = 5;  // 12 blocks a layer: members take units of 5 layers
        check_group(t.view(), o);
        o.max_error = 20;
        check_group(t.view(), o);
        check_group(t.view(), test::lossy(100));
        check_group(t.view(), test::lossy(0.01));
    }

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

    TEST_CASE("streaming reads the input twice where the threshold's digit shows in the first layers") {
        // Noise, alike in every layer: pass 1 tracks the threshold's first digit from the
        // first layer on, so pass 2 has nothing to read. The bytes are encode()'s all the same.
        test::TestVolume t = test::blank(VoxelType::kI16, {48, 40, 70});
        std::mt19937 rng(5);
        for (uint64_t i = 0; i < t.dims.count(); ++i) t.set<int16_t>(i, int16_t(int(rng() % 2001) - 1000));
        check_same(t.view(), test::lossy(7), 2);
        check_same(t.view(), test::lossy(3), 2);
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
