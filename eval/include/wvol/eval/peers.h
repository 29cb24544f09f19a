// wvol eval: the peer codecs measured beside wvol, behind one small API: zfp in its
// fixed-accuracy mode and zstd on the raw voxel bytes. Used by `wvol report --sweep`
// and the stability suite. Every runner takes u8/i16/u16/f32 volumes and
// returns the decoded volume in the input's own type, so quality.h measures every
// codec the same way.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wvol/status.h"
#include "wvol/types.h"

namespace wvol::eval {

struct PeerResult {
    uint64_t bytes = 0;            // compressed size
    std::vector<uint8_t> decoded;  // same dims and type as the input, native byte order
    double encode_s = 0;           // wall seconds: input in memory -> compressed bytes
    double decode_s = 0;           // wall seconds: compressed bytes -> voxels of the input type
    double tolerance = 0;          // zfp: the effective tolerance, in the input's units
};

// Whether zfp was found at build time (WVOL_HAVE_ZFP), and its version ("" without).
bool zfp_available();
std::string zfp_version();
// Whether zfp accepts OpenMP execution for compression. Its CPU decompressor is serial
// whatever the policy, so zfp_accuracy always decompresses on one thread.
bool zfp_parallel_compression();

// zfp fixed-accuracy compression of the volume multiplied by `scale` (values are
// divided by it again after decoding). zfp rounds the tolerance down to a power of two,
// 2^floor(log2 tolerance), so the effective tolerance in the input's units is
// 2^floor(log2 tolerance) / scale; a scale in [1, 2) reaches any value in between.
// Data pass through float32 (exact for the integer types); decoded integers are rounded
// to nearest and clamped to the type's range. zfp has no defined behaviour for NaN or
// Inf: float input holding them (or overflowing float once scaled) is refused with
// kNonFinite, unless `allow_nonfinite`, which compresses them anyway to show what zfp
// makes of them (on x86, wrong values in their blocks, no crash). Errors: kInvalidArgument
// (tolerance or scale not finite and positive), kUnsupported (zfp not built in, or
// threads != 1 without OpenMP). Threads: 1 = the calling
// thread only, 0 = all cores, N = N threads.
Result<PeerResult> zfp_accuracy(const VolumeView& volume, double tolerance, double scale = 1, int threads = 1,
                                bool allow_nonfinite = false);

// The effective tolerance zfp_accuracy uses for these arguments.
double zfp_effective_tolerance(double tolerance, double scale = 1);

// zstd at `level` on the raw voxel bytes (native order). threads != 1 compresses with
// ZSTD_c_nbWorkers workers (which changes the frame layout, hence the size slightly);
// decompression is single-threaded in zstd. Always lossless.
Result<PeerResult> zstd_raw(const VolumeView& volume, int level, int threads = 1);
std::string zstd_version();

}  // namespace wvol::eval
