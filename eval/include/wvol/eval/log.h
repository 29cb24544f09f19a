// wvol eval: how the engines speak. Progress lines go to a Log (the tools print them on
// stderr after their name); failures come back as a Status whose message starts with
// the file or setting it is about, so that a tool prints "tool: subject: message".
#pragma once

#include <functional>
#include <string>

#include "wvol/status.h"

namespace wvol::eval {

using Log = std::function<void(const std::string& line)>;

// `status` with "subject: " before its message (as it is when subject is empty).
Status with_subject(const std::string& subject, const Status& status);

}  // namespace wvol::eval
