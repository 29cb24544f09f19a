#include "wvol/eval/log.h"

namespace wvol::eval {

Status with_subject(const std::string& subject, const Status& status) {
    if (subject.empty() || status.ok()) return status;
    return Status(status.code(), subject + ": " + status.message());
}

}  // namespace wvol::eval
