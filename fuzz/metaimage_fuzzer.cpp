// PLACEHOLDER (issue 8): being written.
#include "fuzz_util.h"
#include "wvol/volume_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    (void)data; (void)size;
    return 0;
}
