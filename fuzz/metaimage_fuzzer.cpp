// The MetaImage reader on arbitrary bytes (a .mha: header and inline payload, raw or
// zlib): a clean error or a volume whose size matches its header, under a voxel limit.
#include <cmath>

#include "fuzz_util.h"
#include "wvol/volume_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = wvol::fuzz::scratch_file(data, size, ".mha");
    wvol::io::ReadLimits lim;
    lim.max_voxels = uint64_t(1) << 22;
    auto v = wvol::io::read_metaimage(path, lim);
    if (v.ok()) {
        wvol::fuzz::accepted();
        WVOL_FUZZ_CHECK(v->dims.count() <= lim.max_voxels);
        WVOL_FUZZ_CHECK(v->data.size() == size_t(v->dims.count()) * wvol::voxel_size(v->type));
        // What the writers and the codec require of geometry.
        for (double s : v->spacing) WVOL_FUZZ_CHECK(std::isfinite(s) && s > 0);
        for (double o : v->origin) WVOL_FUZZ_CHECK(std::isfinite(o));
        for (double d : v->direction) WVOL_FUZZ_CHECK(std::isfinite(d));
    }
    return 0;
}
