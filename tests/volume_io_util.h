// Helpers of the formats/io tests (test_volume_io.cpp, test_volume_stream.cpp and the
// format streams' tests): files written and read whole, deterministic volumes of every type,
// gzip and NRRD headers, a stream's slabs read in a given order.
#pragma once

#include <doctest/doctest.h>
#include <zlib.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "wvol/volume_io.h"

namespace wvol::test::io_util {

using wvol::Dims;
using wvol::VoxelType;
using wvol::io::Volume;

// The stream's voxels, the slabs of `slab` slices starting at each z of `order` read in
// that order (they must cover the volume).
inline std::vector<uint8_t> read_slabs(wvol::io::VolumeStream& s, const std::vector<uint32_t>& order,
                                       uint32_t slab) {
    const Volume& v = s.shape();
    const size_t slice = size_t(v.dims.x) * v.dims.y * voxel_size(v.type);
    std::vector<uint8_t> out(slice * v.dims.z);
    for (uint32_t z : order) {
        const Status st = s.read(z, std::min(slab, v.dims.z - z), out.data() + z * slice);
        REQUIRE_MESSAGE(st.ok(), st.message());
    }
    return out;
}

inline void put(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    REQUIRE(f.good());
}

inline std::string get(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

inline std::string as_string(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }

inline size_t width(VoxelType t) {
    switch (t) {
        case VoxelType::kU8: return 1;
        case VoxelType::kI16:
        case VoxelType::kU16: return 2;
        case VoxelType::kF32: return 4;
    }
    return 0;
}

// Deterministic noise; the bytes are compared, never interpreted.
inline Volume make_volume(VoxelType type, Dims dims, uint32_t seed = 1) {
    Volume v;
    v.type = type;
    v.dims = dims;
    v.data.resize(size_t(dims.count()) * width(type));
    uint32_t s = seed * 2654435761u + 12345u;
    for (auto& b : v.data) {
        s = s * 1103515245u + 12345u;
        b = uint8_t(s >> 24);
    }
    return v;
}

// Each element's bytes reversed: the big-endian file form of a little-endian buffer.
inline std::string reversed_elements(const std::vector<uint8_t>& data, size_t w) {
    std::string out(data.begin(), data.end());
    for (size_t i = 0; i + w <= out.size(); i += w) std::reverse(out.begin() + long(i), out.begin() + long(i + w));
    return out;
}

inline std::string compress(const std::string& data, int window_bits = 31) {
    z_stream zs{};
    REQUIRE(deflateInit2(&zs, 6, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY) == Z_OK);
    std::string out(deflateBound(&zs, uLong(data.size())) + 64, '\0');
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    zs.avail_in = uInt(data.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = uInt(out.size());
    REQUIRE(deflate(&zs, Z_FINISH) == Z_STREAM_END);
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

inline std::string header(const std::string& type, const std::string& sizes, const std::string& encoding,
                   const std::string& endian, const std::string& extra = "") {
    std::string h = "NRRD0004\ntype: " + type + "\ndimension: 3\nsizes: " + sizes +
                    "\nencoding: " + encoding + "\n";
    if (!endian.empty()) h += "endian: " + endian + "\n";
    return h + extra;
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace wvol::test::io_util
