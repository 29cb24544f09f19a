// The viewer's routes: every request passes the Host and token checks first, then goes to
// one handler by method and path. No route takes a path on disk: volumes are named by
// their index among the files given on the command line.
#include <algorithm>
#include <charconv>
#include <cstring>
#include <thread>

#include "guard.h"
#include "viewer_impl.h"
#include "wvol/render.h"
#include "wvol/slice.h"

namespace wvol::viewer {

using detail::HttpRequest;
using detail::HttpResponse;
using detail::text_response;
using json = nlohmann::json;

namespace {

constexpr size_t kMaxFrameRequestBytes = 64 * 1024;
constexpr size_t kMaxTfFileBytes = 256 * 1024;

HttpResponse json_response(const json& j) {
    HttpResponse r;
    r.content_type = "application/json";
    r.body = j.dump();
    return r;
}

HttpResponse error_response(const Status& s) {
    const int code = s.code() == ErrorCode::kOutOfMemory || s.code() == ErrorCode::kIo ? 500 : 400;
    return text_response(code, s.message());
}

bool parse_index(const std::string& text, uint32_t limit, uint32_t& out) {
    const char* end = text.data() + text.size();
    auto r = std::from_chars(text.data(), end, out);
    return !text.empty() && r.ec == std::errc() && r.ptr == end && out < limit;
}

}  // namespace

HttpResponse Viewer::Impl::handle(const HttpRequest& request) {
    if (!detail::host_allowed(request.header("host"), options.listen, server->port()))
        return text_response(403, "Host not allowed");
    std::map<std::string, std::string> query;
    if (!detail::parse_query(request.query, query)) return text_response(400, "malformed query");
    std::string given = request.header("x-wvol-token");
    if (given.empty() && query.count("t")) given = query["t"];
    if (!detail::tokens_equal(given, token)) return text_response(403, "missing or wrong token");
    // Only our own page may post: a cross-site form carries its Origin (and no token, but
    // refuse it before reading anything).
    const std::string& origin = request.header("origin");
    if (!origin.empty() && origin != "http://" + request.header("host")) return text_response(403, "Origin not allowed");
    return route(request, query);
}

HttpResponse Viewer::Impl::route(const HttpRequest& request, const std::map<std::string, std::string>& query) {
    const std::string& p = request.path;
    if (request.method == "POST") {
        if (p == "/api/frame") return frame(request);
        if (p == "/api/tf") return parse_tf(request);
        return text_response(p.rfind("/api/", 0) == 0 ? 405 : 404, "no such resource");
    }
    if (request.method != "GET") return text_response(405, "method not allowed");
    if (p == "/") {
        HttpResponse r;
        r.content_type = "text/html; charset=utf-8";
        r.body = kPageHtml;
        r.headers.emplace_back("Content-Security-Policy",
                               "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
                               "img-src blob: data:; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; "
                               "form-action 'none'");
        return r;
    }
    if (p == "/api/volumes") return volumes_list();
    if (p == "/api/presets") return presets();
    if (p == "/api/histogram" || p == "/api/slice") {
        uint32_t v = 0;
        const auto it = query.find("v");
        if (it == query.end() || !parse_index(it->second, uint32_t(volumes.size()), v))
            return text_response(400, "v must name a volume: 0.." + std::to_string(volumes.size() - 1));
        return p == "/api/histogram" ? histogram(*volumes[v]) : slice(*volumes[v], query);
    }
    return text_response(404, "no such resource");
}

HttpResponse Viewer::Impl::volumes_list() const {
    json list = json::array();
    for (const auto& v : volumes) list.push_back(v->facts);
    return json_response(list);
}

HttpResponse Viewer::Impl::presets() const {
    json list = json::array();
    for (const auto& name : render::transfer_function_preset_names()) {
        auto tf = render::transfer_function_preset(name);
        if (tf.ok()) list.push_back(detail::tf_to_json(*tf));
    }
    return json_response(list);
}

HttpResponse Viewer::Impl::histogram(OpenVolume& v) {
    std::call_once(v.histogram_once, [&v] {
        auto h = render::histogram(v.volume, 256);
        if (h.ok()) v.histogram_json = json{{"lo", h->lo}, {"hi", h->hi}, {"counts", h->counts}}.dump();
    });
    if (v.histogram_json.empty()) return text_response(500, "no histogram");
    HttpResponse r;
    r.content_type = "application/json";
    r.body = v.histogram_json;
    return r;
}

HttpResponse Viewer::Impl::slice(OpenVolume& v, const std::map<std::string, std::string>& query) {
    static const char* kAxes[] = {"axial", "coronal", "sagittal"};
    const auto a = query.find("axis");
    int axis = -1;
    for (int k = 0; k < 3; ++k)
        if (a != query.end() && a->second == kAxes[k]) axis = k;
    if (axis < 0) return text_response(400, "axis must be axial, coronal or sagittal");
    const auto g = render::slice_geometry(v.volume.info(), render::SliceAxis(axis));
    if (!g.ok()) return error_response(g.status());
    uint32_t index = 0;
    const auto i = query.find("i");
    if (i == query.end() || !parse_index(i->second, g->count, index))
        return text_response(400, "i must be a slice index 0.." + std::to_string(g->count - 1));
    // A slice of a 1024^3 volume decodes 65536 cells: worth the cores (up to 4).
    const int threads = options.threads > 0 ? options.threads
                                            : int(std::clamp(std::thread::hardware_concurrency(), 1u, 4u));
    auto s = render::slice(v.volume, render::SliceAxis(axis), index, threads);
    if (!s.ok()) return error_response(s.status());
    HttpResponse r;
    r.content_type = "application/octet-stream";  // row-major, top row first, native (little) endian
    // An exact slice of an integer volume holds integers: sent in the volume's type it is a
    // half (i16, u16) or a quarter (u8) of the float32 bytes, which a 1024^2 slice feels.
    const VoxelType type = v.volume.info().type;
    const VoxelType sent = g->resampled ? VoxelType::kF32 : type;
    r.body.resize(s->values.size() * voxel_size(sent));
    auto pack = [&](auto zero) {
        using T = decltype(zero);
        for (size_t k = 0; k < s->values.size(); ++k) {
            const T value = static_cast<T>(s->values[k]);
            std::memcpy(r.body.data() + k * sizeof(T), &value, sizeof(T));
        }
    };
    if (sent == VoxelType::kI16) pack(int16_t{});
    else if (sent == VoxelType::kU16) pack(uint16_t{});
    else if (sent == VoxelType::kU8) pack(uint8_t{});
    else std::memcpy(r.body.data(), s->values.data(), r.body.size());
    r.headers.emplace_back("X-Wvol-Type", voxel_type_name(sent));
    r.headers.emplace_back("X-Wvol-Width", std::to_string(s->width));
    r.headers.emplace_back("X-Wvol-Height", std::to_string(s->height));
    r.headers.emplace_back("X-Wvol-Cells", std::to_string(s->cells_decoded));
    return r;
}

HttpResponse Viewer::Impl::frame(const HttpRequest& request) {
    if (request.body.size() > kMaxFrameRequestBytes) return text_response(413, "frame request too large");
    auto spec = detail::parse_frame_request(request.body, options.max_image_side);
    if (!spec.ok()) return error_response(spec.status());
    if (spec->volume >= volumes.size()) return text_response(400, "volume must name a volume");
    auto result = frames->render(*spec);
    if (!result.ok()) return error_response(result.status());
    using Kind = detail::FrameResult::Kind;
    if (result->kind == Kind::kSuperseded) return text_response(409, "superseded by a newer frame");
    if (result->kind == Kind::kBusy) return text_response(503, "too many tabs rendering");
    HttpResponse r;
    r.content_type = result->content_type;
    r.body.assign(result->bytes.begin(), result->bytes.end());
    r.headers.emplace_back("X-Wvol-Stats", result->stats_json);
    return r;
}

HttpResponse Viewer::Impl::parse_tf(const HttpRequest& request) const {
    if (request.body.size() > kMaxTfFileBytes) return text_response(413, "transfer function file too large");
    auto tf = render::parse_transfer_function(request.body);
    if (!tf.ok()) return error_response(tf.status());
    return json_response(detail::tf_to_json(*tf));
}

}  // namespace wvol::viewer
