// The MetaImage reader on arbitrary bytes (a .mha: header and inline payload, raw or
// zlib): a clean error or a volume whose size matches its header, under a voxel limit.
#include "volume_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = wvol::fuzz::scratch_file(data, size, ".mha");
    wvol::io::ReadLimits lim;
    lim.max_voxels = uint64_t(1) << 22;
    auto v = wvol::io::read_metaimage(path, lim);
    if (v.ok()) {
        wvol::fuzz::check_volume(*v, lim);
        wvol::fuzz::check_geometry(*v);
    }
    return 0;
}
