#include "wvol/status.h"

namespace wvol {

const char* error_code_name(ErrorCode code) {
    switch (code) {
        case ErrorCode::kOk: return "ok";
        case ErrorCode::kInvalidArgument: return "invalid-argument";
        case ErrorCode::kIo: return "io";
        case ErrorCode::kTruncated: return "truncated";
        case ErrorCode::kBadMagic: return "bad-magic";
        case ErrorCode::kUnsupportedVersion: return "unsupported-version";
        case ErrorCode::kCorrupt: return "corrupt";
        case ErrorCode::kChecksumMismatch: return "checksum-mismatch";
        case ErrorCode::kTooLarge: return "too-large";
        case ErrorCode::kUnsupported: return "unsupported";
        case ErrorCode::kNonFinite: return "non-finite";
        case ErrorCode::kOutOfMemory: return "out-of-memory";
        case ErrorCode::kNoSpace: return "no-space";
        case ErrorCode::kCancelled: return "cancelled";
    }
    return "unknown";
}

}  // namespace wvol
