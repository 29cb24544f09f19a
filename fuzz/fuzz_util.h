// Shared pieces of the fuzz targets: reading fields from the input, and a per-process
// scratch file for readers that take a path.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace wvol::fuzz {

// Takes fields off the front of the input; past the end every field reads as 0.
class Input {
public:
    Input(const uint8_t* data, size_t size) : p_(data), end_(data + size) {}
    template <class T>
    T take() {
        T v{};
        const size_t n = std::min<size_t>(sizeof v, size_t(end_ - p_));
        std::memcpy(&v, p_, n);
        p_ += n;
        return v;
    }
    const uint8_t* rest() const { return p_; }
    size_t rest_size() const { return size_t(end_ - p_); }

private:
    const uint8_t* p_;
    const uint8_t* end_;
};

// The input written to a scratch file with `suffix`, reused for every run of this process.
// On tmpfs (/dev/shm) when there is one: on a disk file system the open-truncate-close
// of every run costs more than the reader under test.
inline std::string scratch_file(const uint8_t* data, size_t size, const char* suffix) {
    static const std::string dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    const std::string path = dir + "/wvol-fuzz-" + std::to_string(getpid()) + suffix;
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    return path;
}

// Inputs that got past the target's first check (a file that validates, a volume that
// reads, an encode that succeeds). The replay driver fails when no input of a run did: a
// corpus the target refuses at the door tests nothing but the door.
inline size_t& accepted_inputs() {
    static size_t n = 0;
    return n;
}
inline void accepted() { ++accepted_inputs(); }

// A finding: the target's own invariant broke (libFuzzer saves the input).
#define WVOL_FUZZ_CHECK(cond)                                                                  \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            std::fprintf(stderr, "%s:%d: invariant broken: %s\n", __FILE__, __LINE__, #cond); \
            std::abort();                                                                      \
        }                                                                                      \
    } while (0)

}  // namespace wvol::fuzz
