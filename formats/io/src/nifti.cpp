// PLACEHOLDER: being written (issue 8).
#include "wvol/volume_io.h"
namespace wvol::io {
Result<Volume> read_nifti(const std::string&, const ReadLimits&) {
    return Status(ErrorCode::kUnsupported, "nifti reader not yet written");
}
namespace detail {
Status write_nifti(const std::string&, const VolumeView&, const WriteOptions&) {
    return Status(ErrorCode::kUnsupported, "nifti writer not yet written");
}
}  // namespace detail
}  // namespace wvol::io
