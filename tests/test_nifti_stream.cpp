// NIfTI slab by slab (VolumeStream): read_nifti's type, geometry and voxels for every
// stored type, scaled or not, NIfTI-1 and -2, either byte order, .nii and .nii.gz, depths
// that are not a multiple of the slab, in order, again, and out of order; cut data fail.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "nifti_util.h"
#include "temp_dir.h"
#include "volume_io_util.h"
#include "wvol/volume_io.h"

using namespace wvol;
using namespace wvol::io;
using namespace wvol::test::nifti;
using wvol::test::TempDir;
using wvol::test::io_util::read_slabs;

namespace {

// count values of stored type T, from a ramp with a wiggle (i: the voxel).
template <class T>
std::vector<T> values(size_t count, double lo, double step) {
    std::vector<T> out(count);
    for (size_t i = 0; i < count; ++i) out[i] = T(lo + step * double(i % 97) + double((i * 7) % 5));
    return out;
}

struct Case {
    const char* name;
    Fields fields;
    std::string data;  // in the header's byte order
};

std::vector<Case> cases(const Dims& d) {
    const size_t n = d.count();
    Fields f;
    f.dim[1] = d.x, f.dim[2] = d.y, f.dim[3] = d.z;
    f.pixdim[3] = 2.5;
    std::vector<Case> out;
    auto add = [&](const char* name, int16_t datatype, std::string data, double slope = 0, double inter = 0,
                   int version = 1, bool big = false) {
        Fields g = f;
        g.datatype = datatype, g.scl_slope = slope, g.scl_inter = inter, g.version = version, g.big_endian = big;
        out.push_back({name, g, std::move(data)});
    };
    add("i16", 4, bytes_of(values<int16_t>(n, -1000, 30)));
    add("u8", 2, bytes_of(values<uint8_t>(n, 0, 2)));
    add("u16 big-endian NIfTI-2", 512, bytes_of(values<uint16_t>(n, 0, 600), true), 0, 0, 2, true);
    add("f32", 16, bytes_of(values<float>(n, -3.5, 0.25)));
    add("i32 to i16", 8, bytes_of(values<int32_t>(n, -1024, 30)));
    add("i32 to u16", 8, bytes_of(values<int32_t>(n, 0, 600)));
    add("i32 to f32", 8, bytes_of(values<int32_t>(n, -70000, 1000)));
    add("i8 scaled to i16", 256, bytes_of(values<int8_t>(n, -100, 2)), 2, -3);
    add("i16 scaled to f32", 4, bytes_of(values<int16_t>(n, 0, 3)), 0.25, 0);
    add("f64", 64, bytes_of(values<double>(n, 0.1, 1.5)));
    return out;
}

}  // namespace

TEST_SUITE("stream") {
    TEST_CASE("VolumeStream reads what read_nifti reads, for every stored type") {
        TempDir dir;
        const Dims d{6, 5, 37};
        for (const Case& c : cases(d))
            for (bool gz : {false, true}) {
                CAPTURE(c.name);
                CAPTURE(gz);
                const std::string path = dir.file(gz ? "in.nii.gz" : "in.nii");
                const std::string bytes = nifti_file(c.fields, c.data);
                wvol::test::io_util::put(path, gz ? wvol::test::io_util::compress(bytes, 31) : bytes);
                auto whole = read_nifti(path);
                REQUIRE_MESSAGE(whole.ok(), whole.status().message());
                auto s = VolumeStream::open(path, std::nullopt);
                REQUIRE_MESSAGE(s.ok(), s.status().message());
                const Volume& shape = (*s)->shape();
                CHECK(shape.type == whole->type);
                CHECK(shape.dims == whole->dims);
                for (int i = 0; i < 3; ++i) CHECK(shape.spacing[i] == whole->spacing[i]);
                for (int i = 0; i < 9; ++i) CHECK(shape.direction[i] == whole->direction[i]);
                std::vector<uint32_t> in_order;
                for (uint32_t z = 0; z < d.z; z += 16) in_order.push_back(z);
                CHECK(read_slabs(**s, in_order, 16) == whole->data);
                CHECK(read_slabs(**s, in_order, 16) == whole->data);  // a second pass
                CHECK(read_slabs(**s, {32, 16, 0}, 16) == whole->data);
            }
    }

    TEST_CASE("a NIfTI stream cut short fails the read that meets the cut") {
        TempDir dir;
        const Dims d{6, 5, 37};
        const Case c = cases(d)[4];  // i32, converted: the type look reads every value at open
        const std::string bytes = nifti_file(c.fields, c.data);
        wvol::test::io_util::put(dir.file("cut.nii"), bytes.substr(0, bytes.size() - 100));
        auto cut = VolumeStream::open(dir.file("cut.nii"), std::nullopt);
        REQUIRE(!cut.ok());
        CHECK(cut.status().code() == ErrorCode::kTruncated);
        const Case direct = cases(d)[0];  // i16, read as stored: the cut shows at the read
        const std::string gz = wvol::test::io_util::compress(nifti_file(direct.fields, direct.data), 31);
        wvol::test::io_util::put(dir.file("cut.nii.gz"), gz.substr(0, gz.size() / 2));
        auto s = VolumeStream::open(dir.file("cut.nii.gz"), std::nullopt);
        REQUIRE_MESSAGE(s.ok(), s.status().message());
        std::vector<uint8_t> buf(size_t(d.x) * d.y * 16 * 2);
        Status st;
        for (uint32_t z = 0; z < d.z && st.ok(); z += 16) st = (*s)->read(z, std::min(16u, d.z - z), buf.data());
        CHECK(!st.ok());
    }
}
