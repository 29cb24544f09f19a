// The modelled entropy stage's decoder on its own, where the checksums of a whole file do
// not stand in the way: any bytes as one modelled chunk. Input: a block count (1 + byte % 16),
// then per block its record size and its stored-record size (u16 each, at least 1 and 2),
// then the stream. The decoder must refuse cleanly or rebuild records of exactly those
// sizes; and records it rebuilds that the encoder accepts must code to a stream that
// decodes to them again (encoder and decoder run one model).
#include <numeric>
#include <vector>

#include "fuzz_util.h"
#include "record_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    wvol::fuzz::Input in(data, size);
    const int blocks = 1 + in.take<uint8_t>() % 16;
    std::vector<uint32_t> sizes, stored_sizes;
    for (int b = 0; b < blocks; ++b) {
        sizes.push_back(1 + uint32_t(in.take<uint16_t>()));
        stored_sizes.push_back(2 + uint32_t(in.take<uint16_t>()) % 16384);
    }
    std::vector<uint8_t> raw;
    const wvol::Status s = wvol::detail::model_decode_chunk(in.rest(), in.rest_size(), sizes, stored_sizes, raw);
    if (!s.ok()) {
        WVOL_FUZZ_CHECK(s.code() == wvol::ErrorCode::kCorrupt);
        return 0;
    }
    wvol::fuzz::accepted();
    WVOL_FUZZ_CHECK(raw.size() == std::accumulate(sizes.begin(), sizes.end(), uint64_t(0)));
    std::vector<uint8_t> again, back;
    if (!wvol::detail::model_encode_chunk(raw.data(), sizes, again)) return 0;
    WVOL_FUZZ_CHECK(again.empty() || again.back() != 0);
    WVOL_FUZZ_CHECK(wvol::detail::model_decode_chunk(again.data(), again.size(), sizes, stored_sizes, back).ok());
    WVOL_FUZZ_CHECK(back == raw);
    return 0;
}
