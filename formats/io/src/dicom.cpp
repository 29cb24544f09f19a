// PLACEHOLDER: being written (issue 8).
#include "wvol/volume_io.h"
namespace wvol::io {
bool dicom_supported() { return false; }
Result<Volume> read_dicom_series(const std::string&, const DicomOptions&, const ReadLimits&, DicomReport*) {
    return Status(ErrorCode::kUnsupported, "DICOM reader not yet written");
}
}  // namespace wvol::io
