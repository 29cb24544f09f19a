// Arbitrary bytes as a .wvol: validate, open, decode at every level, check the headers.
// The validator and the reader must agree: a file validate() accepts opens and decodes.
#include <vector>

#include "fuzz_util.h"
#include "wvol/wvol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    wvol::OpenOptions o;
    o.threads = 1;
    o.max_voxels = uint64_t(1) << 22;  // a claim of more is refused before allocating
    const bool valid = wvol::validate(data, size, o).ok();
    auto v = wvol::CompressedVolume::from_bytes(data, size, o);
    if (!v.ok()) {
        WVOL_FUZZ_CHECK(!valid);
        return 0;
    }
    if (valid) wvol::fuzz::accepted();
    const wvol::VolumeInfo& info = v->info();
    for (int level = 0; level <= 2; ++level) {
        const wvol::Dims d = v->dims_at_level(level);
        std::vector<uint8_t> out(size_t(d.count()) * wvol::voxel_size(info.type));
        const bool decoded = v->decode(out.data(), out.size(), 1, level).ok();
        if (valid) WVOL_FUZZ_CHECK(decoded);
    }
    const bool headers = v->verify_headers().ok();
    if (valid) WVOL_FUZZ_CHECK(headers);
    return 0;
}
