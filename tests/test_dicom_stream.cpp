// DICOM series slab by slab (VolumeStream): read_dicom_series's type, geometry, voxels and
// warnings, i16 and f32, a depth that is not a multiple of the slab, in order, again and
// out of order; a damaged slice refused at open; and a streaming encode of the series
// gives encode()'s file.
#include <doctest/doctest.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "dicom_util.h"
#include "temp_dir.h"
#include "volume_io_util.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;
using namespace wvol::io;
using namespace wvol::test::dicom;
using wvol::test::TempDir;
using wvol::test::io_util::read_slabs;

namespace {

class StreamReader final : public SlabReader {
public:
    explicit StreamReader(VolumeStream& s) : s_(s) {}
    Status read(uint32_t z0, uint32_t nz, void* out) override { return s_.read(z0, nz, out); }

private:
    VolumeStream& s_;
};

class VectorSink final : public FileSink {
public:
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        if (bytes.size() < offset + n) bytes.resize(offset + n);
        std::memcpy(bytes.data() + offset, data, n);
        return Status::Ok();
    }
    std::vector<uint8_t> bytes;
};

void check_same(const std::string& dir) {
    DicomReport whole_report;
    auto whole = read_dicom_series(dir, {}, {}, &whole_report);
    REQUIRE_MESSAGE(whole.ok(), whole.status().message());
    auto s = VolumeStream::open(dir, std::nullopt);
    REQUIRE_MESSAGE(s.ok(), s.status().message());
    const Volume& shape = (*s)->shape();
    CHECK(shape.type == whole->type);
    CHECK(shape.dims == whole->dims);
    for (int i = 0; i < 3; ++i) CHECK(shape.spacing[i] == whole->spacing[i]);
    for (int i = 0; i < 3; ++i) CHECK(shape.origin[i] == whole->origin[i]);
    for (int i = 0; i < 9; ++i) CHECK(shape.direction[i] == whole->direction[i]);
    REQUIRE((*s)->dicom_report() != nullptr);
    CHECK((*s)->dicom_report()->warnings == whole_report.warnings);
    std::vector<uint32_t> in_order;
    for (uint32_t z = 0; z < shape.dims.z; z += 16) in_order.push_back(z);
    CHECK(read_slabs(**s, in_order, 16) == whole->data);
    CHECK(read_slabs(**s, in_order, 16) == whole->data);
    std::vector<uint32_t> reversed(in_order.rbegin(), in_order.rend());
    CHECK(read_slabs(**s, reversed, 16) == whole->data);
    // The encoder reads the stream as it reads the series in memory.
    for (bool lossless : {false, true}) {
        EncodeOptions o;
        o.lossless = lossless;
        auto e = encode(whole->view(), o);
        REQUIRE(e.ok());
        StreamReader reader(**s);
        VectorSink sink;
        auto st = encode_streaming(shape.view(), reader, sink, o);
        REQUIRE_MESSAGE(st.ok(), st.status().message());
        CHECK(sink.bytes == e->bytes);
    }
}

}  // namespace

TEST_SUITE("dicom") {
    TEST_CASE("VolumeStream reads what read_dicom_series reads, i16 and f32") {
        REQUIRE_DICOM();
        SeriesSpec spec;
        spec.columns = 20, spec.rows = 18;
        TempDir dir;
        std::vector<DicomFile> slices = ct_series(spec, 37);
        write_series(dir, slices);
        check_same(dir.path.string());
        // One slice's slope makes the series f32; a missing slice, a warning.
        slices[20].text(kRescaleSlope, "DS", "0.5");
        std::filesystem::remove(dir.file("IM" + std::to_string(100 - 30)));
        slices.erase(slices.begin() + 30);
        check_same(dir.path.string());
    }

    TEST_CASE("a DICOM stream refuses a damaged slice at open, as the whole read does") {
        REQUIRE_DICOM();
        SeriesSpec spec;
        TempDir dir;
        std::vector<DicomFile> slices = ct_series(spec, 20);
        write_series(dir, slices);
        slices[9].us(kBitsAllocated, 12);
        slices[9].write(dir.file("IM91"));
        auto whole = read_dicom_series(dir.path.string());
        REQUIRE(!whole.ok());
        auto s = VolumeStream::open(dir.path.string(), std::nullopt);
        REQUIRE(!s.ok());
        CHECK(s.status().code() == whole.status().code());
        CHECK(s.status().message() == whole.status().message());
    }
}
