#include "decode_against.h"

#include <new>

#include "common.h"

namespace wvol::cli {

int decode_against(const std::string& tool, const std::string& file, const CompressedVolume& cv,
                   const io::Volume& original, const std::string& original_path, int threads,
                   std::vector<uint8_t>& decoded) {
    const VolumeInfo& info = cv.info();
    if (!(info.dims == original.dims) || info.type != original.type)
        return report_error(tool, file,
                            "holds " + eval::volume_shape(info.dims, info.type) + " but the original " +
                                original_path + " is " + eval::volume_shape(original.dims, original.type));
    try {
        decoded.resize(original.data.size());
    } catch (const std::bad_alloc&) {
        return report_error(tool, file, "cannot allocate memory for the decoded volume");
    }
    if (Status s = cv.decode(decoded.data(), decoded.size(), threads); !s.ok()) return report_error(tool, file, s);
    return kExitOk;
}

}  // namespace wvol::cli
