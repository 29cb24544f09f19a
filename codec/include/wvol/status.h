// wvol: errors as values.
//
// Every fallible call in the codec returns a Status or a Result<T>. The codes are
// stable (their numeric values are part of the API); only the CLI turns them into
// messages and exit codes.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <variant>

namespace wvol {

enum class ErrorCode : int {
    kOk = 0,
    kInvalidArgument = 1,     // a caller's parameter is out of range
    kIo = 2,                  // open/read/write/rename failed (errno in the message)
    kTruncated = 3,           // fewer bytes than a header or table declares
    kBadMagic = 4,            // not a .wvol file
    kUnsupportedVersion = 5,  // a major version this build cannot read
    kCorrupt = 6,             // a field is inconsistent or out of range
    kChecksumMismatch = 7,    // a stored XXH64 does not match the bytes
    kTooLarge = 8,            // dimensions or sizes above the configured limits
    kUnsupported = 9,         // a valid but unsupported feature (type, encoding)
    kNonFinite = 10,          // NaN or Inf where a finite value is required
    kOutOfMemory = 11,        // an allocation failed
    kNoSpace = 12,            // the device is full or a file-size limit was hit
    kCancelled = 13,          // the caller cancelled the call (wvol::render::RenderOptions::cancel)
};

// Short stable name of a code, e.g. "checksum-mismatch".
const char* error_code_name(ErrorCode code);

class [[nodiscard]] Status {
public:
    Status() = default;
    Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
    static Status Ok() { return {}; }
    // kCorrupt: input whose fields are inconsistent or out of range. Every reader (the
    // codec, the volume-file readers, the transfer-function parsers) says it this way.
    static Status Corrupt(std::string message) { return {ErrorCode::kCorrupt, std::move(message)}; }

    bool ok() const { return code_ == ErrorCode::kOk; }
    ErrorCode code() const { return code_; }
    // A human sentence without the file name; callers add context.
    const std::string& message() const { return message_; }

private:
    ErrorCode code_ = ErrorCode::kOk;
    std::string message_;
};

template <class T>
class [[nodiscard]] Result {
public:
    Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
    Result(Status status) : v_(std::move(status)) {}  // NOLINT: must not be ok

    bool ok() const { return std::holds_alternative<T>(v_); }
    Status status() const { return ok() ? Status::Ok() : std::get<Status>(v_); }
    T& value() & { return std::get<T>(v_); }
    const T& value() const& { return std::get<T>(v_); }
    T&& value() && { return std::get<T>(std::move(v_)); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    T& operator*() & { return value(); }

private:
    std::variant<T, Status> v_;
};

#define WVOL_RETURN_IF_ERROR(expr)              \
    do {                                        \
        ::wvol::Status wvol_status_ = (expr);   \
        if (!wvol_status_.ok()) return wvol_status_; \
    } while (0)

}  // namespace wvol
