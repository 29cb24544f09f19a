// The NIfTI reader on arbitrary bytes (NIfTI-1 or NIfTI-2, plain or gzip): a clean error
// or a volume whose size matches its header, under a voxel limit, with usable geometry.
#include "volume_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    // The reader goes by content; the name only mirrors what a user would have.
    const bool gzip = size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
    const std::string path = wvol::fuzz::scratch_file(data, size, gzip ? ".nii.gz" : ".nii");
    wvol::io::ReadLimits lim;
    lim.max_voxels = uint64_t(1) << 22;
    auto v = wvol::io::read_nifti(path, lim);
    if (v.ok()) {
        wvol::fuzz::check_volume(*v, lim);
        wvol::fuzz::check_geometry(*v);
    }
    return 0;
}
