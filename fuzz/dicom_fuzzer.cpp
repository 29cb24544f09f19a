// The DICOM series reader on arbitrary bytes: the input is the one file of a series
// directory. A clean error or a volume whose size matches its header, under a voxel
// limit; nothing GDCM throws may escape.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "volume_checks.h"

namespace {

// A per-process directory on tmpfs when there is one (see scratch_file), removed at exit.
// Never freed: the exit handler that removes the directory runs after static destructors.
const std::string& scratch_dir() {
    static const std::string* dir = [] {
        const std::string base = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
        auto* d = new std::string(base + "/wvol-fuzz-dcm-" + std::to_string(getpid()));
        if (mkdir(d->c_str(), 0700) != 0 && access(d->c_str(), W_OK) != 0) std::abort();
        std::atexit([] {
            std::remove((scratch_dir() + "/slice").c_str());
            rmdir(scratch_dir().c_str());
        });
        return d;
    }();
    return *dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = scratch_dir() + "/slice";
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);

    wvol::io::ReadLimits lim;
    lim.max_voxels = uint64_t(1) << 22;
    wvol::io::DicomReport report;
    auto v = wvol::io::read_dicom_series(scratch_dir(), {}, lim, &report);
    if (v.ok()) {
        wvol::fuzz::check_volume(*v, lim);
        WVOL_FUZZ_CHECK(v->dims.z == 1 && report.slices == 1);
        WVOL_FUZZ_CHECK(v->type == wvol::VoxelType::kI16 || v->type == wvol::VoxelType::kF32);
    }
    return 0;
}
