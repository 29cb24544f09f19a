#include "wvol/eval/peers.h"

#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <type_traits>

#include "wvol/eval/timing.h"

#ifdef WVOL_HAVE_ZFP
#include <zfp.h>
#endif

namespace wvol::eval {
namespace {

Status out_of_memory(const char* what) {
    return Status(ErrorCode::kOutOfMemory, std::string("cannot allocate memory for ") + what);
}

#ifdef WVOL_HAVE_ZFP

// Input voxels times `scale`, as the float32 array zfp compresses.
template <class T>
void to_float(const T* in, size_t n, float scale, float* out) {
    for (size_t i = 0; i < n; ++i) out[i] = float(in[i]) * scale;
}

template <class T>
void from_float(const float* in, size_t n, double scale, T* out) {
    if constexpr (std::is_same_v<T, float>) {
        for (size_t i = 0; i < n; ++i) out[i] = float(double(in[i]) / scale);
    } else {
        const float inv = float(1.0 / scale);
        constexpr float lo = float(std::numeric_limits<T>::min()), hi = float(std::numeric_limits<T>::max());
        for (size_t i = 0; i < n; ++i) {
            float v = in[i] * inv;
            if (!(v == v)) v = 0;  // NaN (from non-finite input only) would make the cast undefined
            v = std::clamp(v, lo, hi);
            out[i] = T(int32_t(v + (v >= 0 ? 0.5f : -0.5f)));
        }
    }
}

void convert_in(const VolumeView& v, double scale, float* out) {
    const size_t n = size_t(v.dims.count());
    switch (v.type) {
        case VoxelType::kU8:
            return to_float(static_cast<const uint8_t*>(v.data), n, float(scale), out);
        case VoxelType::kI16:
            return to_float(static_cast<const int16_t*>(v.data), n, float(scale), out);
        case VoxelType::kU16:
            return to_float(static_cast<const uint16_t*>(v.data), n, float(scale), out);
        case VoxelType::kF32: {
            // In double, so that a product beyond float's range shows as Inf (checked before).
            const float* in = static_cast<const float*>(v.data);
            for (size_t i = 0; i < n; ++i) out[i] = float(double(in[i]) * scale);
            return;
        }
    }
}

void convert_out(const float* in, const VolumeView& v, double scale, void* out) {
    const size_t n = size_t(v.dims.count());
    switch (v.type) {
        case VoxelType::kU8:
            return from_float(in, n, scale, static_cast<uint8_t*>(out));
        case VoxelType::kI16:
            return from_float(in, n, scale, static_cast<int16_t*>(out));
        case VoxelType::kU16:
            return from_float(in, n, scale, static_cast<uint16_t*>(out));
        case VoxelType::kF32:
            return from_float(in, n, scale, static_cast<float*>(out));
    }
}

// Counts float voxels that are not finite once multiplied by `scale`.
uint64_t count_nonfinite(const VolumeView& v, double scale) {
    if (v.type != VoxelType::kF32) return 0;
    const float* in = static_cast<const float*>(v.data);
    const double limit = double(std::numeric_limits<float>::max());
    uint64_t bad = 0;
    for (uint64_t i = 0; i < v.dims.count(); ++i) {
        const double s = double(in[i]) * scale;
        bad += !(std::fabs(s) <= limit);  // NaN compares false
    }
    return bad;
}

struct ZfpStream {
    zfp_stream* zfp = zfp_stream_open(nullptr);
    bitstream* bits = nullptr;
    zfp_field* field = nullptr;
    ~ZfpStream() {
        if (field) zfp_field_free(field);
        if (bits) stream_close(bits);
        if (zfp) zfp_stream_close(zfp);
    }
};

#endif  // WVOL_HAVE_ZFP

}  // namespace

bool zfp_available() {
#ifdef WVOL_HAVE_ZFP
    return true;
#else
    return false;
#endif
}

std::string zfp_version() {
#ifdef WVOL_HAVE_ZFP
    return ZFP_VERSION_STRING;
#else
    return "";
#endif
}

bool zfp_parallel_compression() {
#ifdef WVOL_HAVE_ZFP
    zfp_stream* z = zfp_stream_open(nullptr);
    const bool ok = zfp_stream_set_execution(z, zfp_exec_omp);
    zfp_stream_close(z);
    return ok;
#else
    return false;
#endif
}

double zfp_effective_tolerance(double tolerance, double scale) {
    if (!(tolerance > 0) || !std::isfinite(tolerance)) return 0;
    // zfp_stream_set_accuracy: frexp, then minexp = exponent - 1.
    int e = 0;
    std::frexp(tolerance, &e);
    return std::ldexp(1.0, e - 1) / scale;
}

Result<PeerResult> zfp_accuracy(const VolumeView& volume, double tolerance, double scale, int threads,
                                bool allow_nonfinite) {
#ifndef WVOL_HAVE_ZFP
    (void)volume;
    (void)tolerance;
    (void)scale;
    (void)threads;
    (void)allow_nonfinite;
    return Status(ErrorCode::kUnsupported, "zfp is not built in (install libzfp-dev and reconfigure)");
#else
    if (!(tolerance > 0) || !std::isfinite(tolerance))
        return Status(ErrorCode::kInvalidArgument, "zfp tolerance must be finite and above 0");
    if (!(scale > 0) || !std::isfinite(scale))
        return Status(ErrorCode::kInvalidArgument, "zfp scale must be finite and above 0");
    if (uint64_t bad = allow_nonfinite ? 0 : count_nonfinite(volume, scale))
        return Status(ErrorCode::kNonFinite,
                      std::to_string(bad) +
                          " non-finite voxel value(s) (NaN, Inf, or beyond float once scaled); "
                          "zfp's lossy modes do not support them");
    const size_t n = size_t(volume.dims.count());
    std::vector<float> in, back;
    std::vector<uint8_t> buffer;
    PeerResult r;
    ZfpStream enc, dec;
    try {
        in.resize(n);
        back.resize(n);
        r.decoded.resize(volume.bytes());
    } catch (const std::bad_alloc&) {
        return out_of_memory("zfp's float copy of the volume");
    }
    if (!enc.zfp || !dec.zfp) return out_of_memory("a zfp stream");
    enc.field = zfp_field_3d(in.data(), zfp_type_float, volume.dims.x, volume.dims.y, volume.dims.z);
    dec.field = zfp_field_3d(back.data(), zfp_type_float, volume.dims.x, volume.dims.y, volume.dims.z);
    if (!enc.field || !dec.field) return out_of_memory("a zfp field");
    r.tolerance = zfp_stream_set_accuracy(enc.zfp, tolerance) / scale;
    zfp_stream_set_accuracy(dec.zfp, tolerance);
    if (threads != 1) {
        if (!zfp_stream_set_execution(enc.zfp, zfp_exec_omp))
            return Status(ErrorCode::kUnsupported, "this zfp has no OpenMP execution");
        zfp_stream_set_omp_threads(enc.zfp, unsigned(resolve_threads(threads)));
    }
    try {
        buffer.resize(zfp_stream_maximum_size(enc.zfp, enc.field));
    } catch (const std::bad_alloc&) {
        return out_of_memory("zfp's output");
    }
    enc.bits = stream_open(buffer.data(), buffer.size());
    if (!enc.bits) return out_of_memory("a zfp bit stream");
    zfp_stream_set_bit_stream(enc.zfp, enc.bits);
    zfp_stream_rewind(enc.zfp);

    auto t0 = now();
    convert_in(volume, scale, in.data());
    const size_t bytes = zfp_compress(enc.zfp, enc.field);
    auto t1 = now();
    if (bytes == 0) return Status(ErrorCode::kInvalidArgument, "zfp_compress failed");
    r.bytes = bytes;
    r.encode_s = seconds_between(t0, t1);

    dec.bits = stream_open(buffer.data(), bytes);
    if (!dec.bits) return out_of_memory("a zfp bit stream");
    zfp_stream_set_bit_stream(dec.zfp, dec.bits);
    zfp_stream_rewind(dec.zfp);
    t0 = now();
    const size_t used = zfp_decompress(dec.zfp, dec.field);
    convert_out(back.data(), volume, scale, r.decoded.data());
    t1 = now();
    if (used == 0) return Status(ErrorCode::kCorrupt, "zfp_decompress failed");
    r.decode_s = seconds_between(t0, t1);
    return r;
#endif
}

Result<PeerResult> zstd_raw(const VolumeView& volume, int level, int threads) {
    const size_t n = volume.bytes();
    PeerResult r;
    std::vector<uint8_t> buffer;
    try {
        buffer.resize(ZSTD_compressBound(n));
        r.decoded.resize(n);
    } catch (const std::bad_alloc&) {
        return out_of_memory("zstd's output");
    }
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    if (!cctx) return out_of_memory("a zstd context");
    size_t rc = ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, level);
    if (ZSTD_isError(rc)) {
        ZSTD_freeCCtx(cctx);
        return Status(ErrorCode::kInvalidArgument,
                      "zstd level " + std::to_string(level) + ": " + ZSTD_getErrorName(rc));
    }
    // nbWorkers 0 is zstd's single-threaded mode; 1 already hands the work to a thread.
    rc = ZSTD_CCtx_setParameter(cctx, ZSTD_c_nbWorkers, threads == 1 ? 0 : resolve_threads(threads));
    if (ZSTD_isError(rc)) {
        ZSTD_freeCCtx(cctx);
        return Status(ErrorCode::kUnsupported,
                      std::string("zstd without multi-threading: ") + ZSTD_getErrorName(rc));
    }
    auto t0 = now();
    const size_t bytes = ZSTD_compress2(cctx, buffer.data(), buffer.size(), volume.data, n);
    auto t1 = now();
    ZSTD_freeCCtx(cctx);
    if (ZSTD_isError(bytes)) return Status(ErrorCode::kIo, std::string("zstd: ") + ZSTD_getErrorName(bytes));
    r.bytes = bytes;
    r.encode_s = seconds_between(t0, t1);

    t0 = now();
    const size_t got = ZSTD_decompress(r.decoded.data(), n, buffer.data(), bytes);
    t1 = now();
    if (ZSTD_isError(got) || got != n) return Status(ErrorCode::kCorrupt, "zstd round trip failed");
    r.decode_s = seconds_between(t0, t1);
    return r;
}

std::string zstd_version() {
    return ZSTD_versionString();
}

}  // namespace wvol::eval
