// The modelled entropy stage's arithmetic coder (formats/wvol.md, "Modelled chunks"): a
// binary range coder in the style of LZMA's, with adaptive probabilities.
//
// Every symbol is a sequence of binary decisions, each coded under a BitModel that the
// caller picks from what both sides have already seen (the context). Encoder and decoder
// run the same model code through the `Io` interface of record_model.cpp, so they cannot
// drift apart.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wvol::detail {

// P(bit = 0) in 16 bits, always in [1, 65535], and how many times it was updated. The
// adaptation rate starts fast (1/2) and settles at 1/32: a model restarted for every chunk
// must learn within a few hundred decisions, then track slow drift.
struct BitModel {
    uint16_t p0 = 32768;
    uint8_t seen = 0;

    void update(int bit) {
        static constexpr uint8_t kShift[16] = {1, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5};
        const int s = kShift[seen];
        if (seen < 15) ++seen;
        if (bit)
            p0 = uint16_t(p0 - (p0 >> s));
        else
            p0 = uint16_t(p0 + ((65536u - p0) >> s));
    }
};

class RangeEncoder {
public:
    void encode(BitModel& m, int bit) {
        const uint32_t bound = (range_ >> 16) * m.p0;
        if (bit) {
            low_ += bound;
            range_ -= bound;
        } else {
            range_ = bound;
        }
        m.update(bit);
        normalize();
    }
    // A bit with probability 1/2 and no model (the low bits of large magnitudes).
    void encode_direct(int bit) {
        range_ >>= 1;
        if (bit) low_ += range_;
        normalize();
    }
    // Flushes the coder and gives its stream in canonical form: without the first byte,
    // which is always 0 (low + range never carries into it), and without trailing zero
    // bytes, which the decoder reads past the end anyway.
    std::vector<uint8_t>& finish() {
        for (int i = 0; i < 5; ++i) shift_low();
        out_.erase(out_.begin());
        while (!out_.empty() && out_.back() == 0) out_.pop_back();
        return out_;
    }

private:
    void normalize() {
        while (range_ < (1u << 24)) {
            range_ <<= 8;
            shift_low();
        }
    }
    // Emits the byte above the 24 bits still open, holding back runs of 0xFF until a carry
    // out of `low_` is ruled out or has happened.
    void shift_low() {
        if (uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
            const uint8_t carry = uint8_t(low_ >> 32);
            uint8_t b = cache_;
            do {
                out_.push_back(uint8_t(b + carry));
                b = 0xFF;
            } while (--pending_ != 0);
            cache_ = uint8_t(low_ >> 24);
        }
        ++pending_;
        low_ = (low_ & 0x00FFFFFFu) << 8;
    }

    uint64_t low_ = 0;
    uint32_t range_ = 0xFFFFFFFFu;
    uint8_t cache_ = 0;
    uint64_t pending_ = 1;
    std::vector<uint8_t> out_;
};

// Reads past the end of its input as zero bytes (the encoder trims them): a corrupt stream
// then decodes to some bounded garbage, which the caller's checks refuse, never to a read
// out of bounds.
class RangeDecoder {
public:
    RangeDecoder(const uint8_t* p, size_t n) : p_(p), end_(p + n) {
        for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | next();
    }
    int decode(BitModel& m) {
        const uint32_t bound = (range_ >> 16) * m.p0;
        int bit;
        if (code_ < bound) {
            range_ = bound;
            bit = 0;
        } else {
            code_ -= bound;
            range_ -= bound;
            bit = 1;
        }
        m.update(bit);
        normalize();
        return bit;
    }
    int decode_direct() {
        range_ >>= 1;
        int bit = 0;
        if (code_ >= range_) {
            code_ -= range_;
            bit = 1;
        }
        normalize();
        return bit;
    }
    // Whether every input byte was read: a decoder reads at least as many bytes as the
    // encoder wrote, so bytes left over were not written by an encoder.
    bool at_end() const { return p_ == end_; }

private:
    uint8_t next() {
        return p_ < end_ ? *p_++ : 0;
    }
    void normalize() {
        while (range_ < (1u << 24)) {
            range_ <<= 8;
            code_ = (code_ << 8) | next();
        }
    }

    const uint8_t* p_;
    const uint8_t* end_;
    uint32_t code_ = 0;
    uint32_t range_ = 0xFFFFFFFFu;
};

}  // namespace wvol::detail
