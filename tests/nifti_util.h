// NIfTI files built field by field for the readers' tests (test_nifti.cpp,
// test_nifti_stream.cpp).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace wvol::test::nifti {

// The header fields a test sets; the rest of the header stays zero.
struct Fields {
    int version = 1;
    bool big_endian = false;
    int16_t datatype = 4;  // int16
    int64_t dim[8] = {3, 2, 3, 4, 1, 1, 1, 1};
    double pixdim[8] = {1, 1, 1, 1, 0, 0, 0, 0};
    double vox_offset = -1;  // -1: right after the header and extender
    double scl_slope = 0, scl_inter = 0;
    int qform_code = 0, sform_code = 0;
    double quatern[3] = {0, 0, 0}, qoffset[3] = {0, 0, 0};
    double srow[3][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
    int xyzt_units = 2;  // mm
    std::string magic;   // "" for the version's own
};

class Writer {
public:
    Writer(size_t size, bool swap) : bytes(size, '\0'), swap_(swap) {}
    template <class T>
    void set(size_t offset, T v) {
        char b[sizeof(T)];
        std::memcpy(b, &v, sizeof v);
        if (swap_) std::reverse(b, b + sizeof b);
        std::memcpy(&bytes[offset], b, sizeof b);
    }
    std::string bytes;

private:
    bool swap_;
};

// Header, 4-byte extender, then `data` at vox_offset (data in the header's byte order).
inline std::string nifti_file(const Fields& f, const std::string& data) {
    const bool n1 = f.version == 1;
    const size_t header = n1 ? 348 : 540;
    Writer w(header + 4, f.big_endian);
    w.set<int32_t>(0, int32_t(header));
    if (n1) {
        for (int i = 0; i < 8; ++i) w.set<int16_t>(40 + 2 * i, int16_t(f.dim[i]));
        w.set<int16_t>(70, f.datatype);
        for (int i = 0; i < 8; ++i) w.set<float>(76 + 4 * i, float(f.pixdim[i]));
        w.set<float>(108, float(f.vox_offset < 0 ? 352 : f.vox_offset));
        w.set<float>(112, float(f.scl_slope));
        w.set<float>(116, float(f.scl_inter));
        w.set<uint8_t>(123, uint8_t(f.xyzt_units));
        w.set<int16_t>(252, int16_t(f.qform_code));
        w.set<int16_t>(254, int16_t(f.sform_code));
        for (int i = 0; i < 3; ++i) w.set<float>(256 + 4 * i, float(f.quatern[i]));
        for (int i = 0; i < 3; ++i) w.set<float>(268 + 4 * i, float(f.qoffset[i]));
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) w.set<float>(280 + 16 * r + 4 * c, float(f.srow[r][c]));
        const std::string magic = f.magic.empty() ? std::string("n+1\0", 4) : f.magic;
        std::memcpy(&w.bytes[344], magic.data(), std::min<size_t>(4, magic.size()));
    } else {
        const std::string magic = f.magic.empty() ? std::string("n+2\0\r\n\032\n", 8) : f.magic;
        std::memcpy(&w.bytes[4], magic.data(), std::min<size_t>(8, magic.size()));
        w.set<int16_t>(12, f.datatype);
        for (int i = 0; i < 8; ++i) w.set<int64_t>(16 + 8 * i, f.dim[i]);
        for (int i = 0; i < 8; ++i) w.set<double>(104 + 8 * i, f.pixdim[i]);
        w.set<int64_t>(168, int64_t(f.vox_offset < 0 ? 544 : f.vox_offset));
        w.set<double>(176, f.scl_slope);
        w.set<double>(184, f.scl_inter);
        w.set<int32_t>(344, f.qform_code);
        w.set<int32_t>(348, f.sform_code);
        for (int i = 0; i < 3; ++i) w.set<double>(352 + 8 * i, f.quatern[i]);
        for (int i = 0; i < 3; ++i) w.set<double>(376 + 8 * i, f.qoffset[i]);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) w.set<double>(400 + 32 * r + 8 * c, f.srow[r][c]);
        w.set<int32_t>(500, f.xyzt_units);
    }
    std::string out = w.bytes;
    if (f.vox_offset > double(out.size())) out.resize(size_t(f.vox_offset), '\0');
    return out + data;
}

template <class T>
std::string bytes_of(const std::vector<T>& values, bool big_endian = false) {
    std::string out;
    for (T v : values) {
        char b[sizeof(T)];
        std::memcpy(b, &v, sizeof v);
        if (big_endian) std::reverse(b, b + sizeof b);
        out.append(b, sizeof b);
    }
    return out;
}

}  // namespace wvol::test::nifti
