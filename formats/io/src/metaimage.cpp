// PLACEHOLDER: being written (issue 8).
#include "wvol/volume_io.h"
namespace wvol::io {
Result<Volume> read_metaimage(const std::string&, const ReadLimits&) {
    return Status(ErrorCode::kUnsupported, "metaimage reader not yet written");
}
namespace detail {
Status write_metaimage(const std::string&, const VolumeView&, const WriteOptions&) {
    return Status(ErrorCode::kUnsupported, "metaimage writer not yet written");
}
}  // namespace detail
}  // namespace wvol::io
