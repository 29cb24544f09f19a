#include "common.h"

#include <sys/resource.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <unistd.h>

#include <cstdio>

namespace wvol::cli {

int report_error(const std::string& tool, const std::string& file, const std::string& message) {
    std::string line = tool + ": ";
    if (!file.empty()) line += file + ": ";
    line += message;
    // Keep it to one line whatever the message holds.
    for (char& c : line)
        if (c == '\n' || c == '\r') c = ' ';
    std::fprintf(stderr, "%s\n", line.c_str());
    return kExitData;
}

int report_error(const std::string& tool, const std::string& file, const Status& status) {
    return report_error(tool, file, status.message());
}

bool stderr_is_tty() {
    return isatty(STDERR_FILENO) == 1;
}

uint64_t peak_rss_bytes() {
    struct rusage ru {};
    return getrusage(RUSAGE_SELF, &ru) == 0 ? uint64_t(ru.ru_maxrss) * 1024 : 0;
}

void reuse_freed_frames() {
#if defined(__GLIBC__)
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest: HEAP_MAX_SIZE / 2 on 64-bit
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
#endif
}

}  // namespace wvol::cli
