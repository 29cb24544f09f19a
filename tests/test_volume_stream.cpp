// formats/io slab by slab: VolumeStream gives read_volume's voxels for raw, NRRD (raw,
// gzip, big-endian, skips) and MetaImage (inline, zlib in a data file), again on a second pass, and fails one line on cut data;
// write_volume_slices writes write_volume's files and leaves nothing when its source
// fails; the phantom's slabs are make_head_phantom's voxels.
#include <doctest/doctest.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "volume_io_util.h"
#include "wvol/eval/phantom.h"
#include "wvol/volume_io.h"

using namespace wvol;
using namespace wvol::io;
using namespace wvol::test::io_util;
using wvol::test::TempDir;

namespace {

// Every voxel through the stream in slabs of `slab` slices, twice (a second pass starts at 0).
std::vector<uint8_t> read_streamed(VolumeStream& s, uint32_t slab) {
    const Volume& v = s.shape();
    const size_t slice = size_t(v.dims.x) * v.dims.y * width(v.type);
    std::vector<uint8_t> out(slice * v.dims.z), again(out.size());
    for (int pass = 0; pass < 2; ++pass)
        for (uint32_t z = 0; z < v.dims.z; z += slab) {
            const uint32_t nz = std::min(slab, v.dims.z - z);
            REQUIRE(s.read(z, nz, (pass ? again : out).data() + z * slice).ok());
        }
    CHECK(out == again);
    return out;
}

}  // namespace

TEST_SUITE("stream") {
    TEST_CASE("VolumeStream reads what read_volume reads") {
        TempDir dir;
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const Volume v = make_volume(type, {7, 5, 19});
            const char* tname = type == VoxelType::kU8    ? "uchar"
                                : type == VoxelType::kI16 ? "short"
                                : type == VoxelType::kU16 ? "ushort"
                                                          : "float";
            const std::string data = as_string(v.data);
            put(dir.file("r.nrrd"), header(tname, "7 5 19", "raw", "little") + "\n" + data);
            put(dir.file("g.nhdr"), header(tname, "7 5 19", "gzip", "big", "data file: g.raw.gz\nbyte skip: 3\n"));
            put(dir.file("g.raw.gz"), compress("abc" + reversed_elements(v.data, width(type))));
            put(dir.file("s.nrrd"), header(tname, "7 5 19", "raw", "little", "byte skip: -1\n") + "\njunk" + data);
            put(dir.file("v.raw"), data);
            const char* mtype = type == VoxelType::kU8    ? "MET_UCHAR"
                                : type == VoxelType::kI16 ? "MET_SHORT"
                                : type == VoxelType::kU16 ? "MET_USHORT"
                                                          : "MET_FLOAT";
            const std::string mh = std::string("ObjectType = Image\nNDims = 3\nDimSize = 7 5 19\nElementType = ") +
                                   mtype + "\nBinaryDataByteOrderMSB = False\n";
            put(dir.file("m.mha"), mh + "ElementDataFile = LOCAL\n" + data);
            put(dir.file("z.mhd"), mh + "CompressedData = True\nElementDataFile = z.zraw\n");
            put(dir.file("z.zraw"), compress(data, 15));
            for (const std::string name : {"r.nrrd", "g.nhdr", "s.nrrd", "v.raw", "m.mha", "z.mhd"}) {
                CAPTURE(name);
                std::optional<RawLayout> raw;
                if (name == "v.raw") raw = RawLayout{{7, 5, 19}, type, false};
                auto s = VolumeStream::open(dir.file(name), raw);
                REQUIRE_MESSAGE(s.ok(), s.status().message());
                CHECK((*s)->shape().dims == v.dims);
                CHECK((*s)->shape().type == type);
                CHECK(read_streamed(**s, 4) == v.data);
                CHECK(read_streamed(**s, 16) == v.data);
            }
        }
    }

    TEST_CASE("VolumeStream refuses cut data, reads out of order and other formats") {
        TempDir dir;
        const Volume v = make_volume(VoxelType::kI16, {8, 8, 40});
        const std::string data = as_string(v.data);
        put(dir.file("cut.nrrd"), header("short", "8 8 40", "raw", "little") + "\n" + data.substr(0, 3000));
        auto cut = VolumeStream::open(dir.file("cut.nrrd"), std::nullopt);
        REQUIRE(!cut.ok());
        CHECK(cut.status().code() == ErrorCode::kTruncated);
        put(dir.file("cutgz.nrrd"), header("short", "8 8 40", "gzip", "little") + "\n" + compress(data).substr(0, 900));
        auto gz = VolumeStream::open(dir.file("cutgz.nrrd"), std::nullopt);
        REQUIRE(gz.ok());  // known only once inflated
        std::vector<uint8_t> buf(data.size());
        Status st;
        for (uint32_t z = 0; z < 40 && st.ok(); z += 16) st = (*gz)->read(z, std::min(16u, 40 - z), buf.data());
        CHECK(st.code() != ErrorCode::kOk);
        CHECK(st.message().find("gzip") != std::string::npos);
        put(dir.file("ok.nrrd"), header("short", "8 8 40", "raw", "little") + "\n" + data);
        auto ok = VolumeStream::open(dir.file("ok.nrrd"), std::nullopt);
        REQUIRE(ok.ok());
        CHECK((*ok)->read(0, 41, buf.data()).code() == ErrorCode::kInvalidArgument);
        // Out of order: any slab, raw or inflated again (or on) to it.
        put(dir.file("gz.nrrd"), header("short", "8 8 40", "gzip", "little") + "\n" + compress(data));
        auto gzok = VolumeStream::open(dir.file("gz.nrrd"), std::nullopt);
        REQUIRE(gzok.ok());
        for (VolumeStream* vs : {ok->get(), gzok->get()})
            for (uint32_t z : {20u, 5u, 30u, 31u, 0u}) {
                CAPTURE(z);
                REQUIRE(vs->read(z, 3, buf.data()).ok());
                CHECK(std::memcmp(buf.data(), data.data() + z * 128, 3 * 128) == 0);
            }
        put(dir.file("x.nii"), std::string(400, '\0'));
        auto nii = VolumeStream::open(dir.file("x.nii"), std::nullopt);
        CHECK(nii.status().code() == ErrorCode::kBadMagic);
        std::filesystem::create_directory(dir.file("series"));
        auto series = VolumeStream::open(dir.file("series"), std::nullopt);  // a DICOM series, empty
        CHECK(!series.ok());
        put(dir.file("short.raw"), data.substr(0, 100));
        auto raw = VolumeStream::open(dir.file("short.raw"), RawLayout{{8, 8, 40}, VoxelType::kI16, false});
        CHECK(raw.status().code() == ErrorCode::kInvalidArgument);
    }

    TEST_CASE("write_volume_slices writes write_volume's files, or nothing") {
        TempDir dir;
        Volume v = make_volume(VoxelType::kU16, {9, 6, 35});
        v.spacing[2] = 2.5;
        const size_t slice = 9 * 6 * 2;
        auto fill = [&](uint32_t z0, uint32_t nz, void* out) {
            CHECK(nz <= 16);
            std::memcpy(out, v.data.data() + z0 * slice, nz * slice);
            return Status::Ok();
        };
        for (const std::string ext : {".raw", ".nrrd", ".nhdr", ".mha", ".mhd"}) {
            CAPTURE(ext);
            const std::string w = "whole_" + ext.substr(1), sl = "slabs_" + ext.substr(1);
            REQUIRE(write_volume(dir.file(w + ext), v.view()).ok());
            Volume shape = v;
            shape.data.clear();
            REQUIRE(write_volume_slices(dir.file(sl + ext), shape.view(), fill).ok());
            if (ext == ".nhdr" || ext == ".mhd") {  // detached: the data files, and the headers but for the name
                CHECK(get(dir.file(w + ".raw")) == get(dir.file(sl + ".raw")));
                std::string h = get(dir.file(sl + ext));
                h.replace(h.find(sl + ".raw"), sl.size(), w);
                CHECK(h == get(dir.file(w + ext)));
            } else {
                CHECK(get(dir.file(w + ext)) == get(dir.file(sl + ext)));
            }
        }
        auto failing = [&](uint32_t z0, uint32_t, void*) {
            return z0 >= 16 ? Status(ErrorCode::kCorrupt, "a bad chunk") : Status::Ok();
        };
        for (const std::string ext : {".raw", ".nrrd", ".nhdr"}) {
            const Status s = write_volume_slices(dir.file("fail" + ext), v.view(), failing);
            CHECK(s.code() == ErrorCode::kCorrupt);
            CHECK(!std::filesystem::exists(dir.file("fail" + ext)));
        }
        CHECK(!std::filesystem::exists(dir.file("fail.raw")));
        for (const std::string& n : dir.names()) CHECK(n.find(".tmp.") == std::string::npos);
        CHECK(write_volume_slices(dir.file("x.nii"), v.view(), fill).code() == ErrorCode::kUnsupported);
    }

    TEST_CASE("the phantom's slabs are make_head_phantom's voxels, cube or not") {
        for (Dims d : {Dims{48, 48, 48}, Dims{40, 56, 23}}) {
            eval::PhantomOptions po;
            po.dims = d;
            const Volume whole = eval::make_head_phantom(po);
            REQUIRE(whole.dims == d);
            std::vector<int16_t> slabs(d.count());
            for (uint32_t z = 0; z < d.z; z += 7)
                eval::head_phantom_slices(po, z, std::min(d.z, z + 7), slabs.data() + uint64_t(z) * d.x * d.y);
            CHECK(std::memcmp(slabs.data(), whole.data.data(), whole.data.size()) == 0);
            int16_t lo = 32767, hi = -32768;
            for (int16_t x : slabs) lo = std::min(lo, x), hi = std::max(hi, x);
            CHECK(lo < -900);  // air
            CHECK(hi > 500);   // bone
        }
        eval::PhantomOptions cube;
        cube.size = 48;
        eval::PhantomOptions same;
        same.dims = {48, 48, 48};
        CHECK(eval::make_head_phantom(cube).data == eval::make_head_phantom(same).data);
    }
}
