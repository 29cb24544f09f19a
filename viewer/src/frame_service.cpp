#include "frame_service.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <exception>

#include "wvol/image_io.h"

namespace wvol::viewer::detail {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Moving frames are shown on black: JPEG has no alpha, so composite here in 8-bit sRGB,
// as the browser composites the still PNG over the page's black.
std::vector<uint8_t> over_black(const std::vector<uint8_t>& rgba) {
    std::vector<uint8_t> rgb(rgba.size() / 4 * 3);
    for (size_t i = 0, o = 0; i < rgba.size(); i += 4, o += 3)
        for (int c = 0; c < 3; ++c) rgb[o + c] = uint8_t((rgba[i + c] * rgba[i + 3] + 127) / 255);
    return rgb;
}

std::string stats_json(const FrameSpec& spec, const render::RenderStats& s, double render_ms, double encode_ms,
                       size_t bytes) {
    char line[640];
    std::snprintf(line, sizeof line,
                  "{\"seq\":%llu,\"quality\":\"%s\",\"width\":%u,\"height\":%u,\"render_ms\":%.2f,"
                  "\"encode_ms\":%.2f,\"bytes\":%zu,\"samples\":%llu,\"cells\":%llu,\"coefficients\":%llu,"
                  "\"samples_at_level\":[%llu,%llu,%llu],\"blocks_at_level\":[%llu,%llu,%llu],\"lod_px\":%.3g}",
                  (unsigned long long)spec.seq, spec.quality == Quality::kStill ? "still" : "moving", spec.width,
                  spec.height, render_ms, encode_ms, bytes, (unsigned long long)s.samples,
                  (unsigned long long)s.cells_decoded, (unsigned long long)s.coefficients_decoded,
                  (unsigned long long)s.samples_at_level[0], (unsigned long long)s.samples_at_level[1],
                  (unsigned long long)s.samples_at_level[2], (unsigned long long)s.blocks_at_level[0],
                  (unsigned long long)s.blocks_at_level[1], (unsigned long long)s.blocks_at_level[2],
                  s.lod_error_px);
    return line;
}

}  // namespace

struct FrameService::Tab {
    std::string id;
    std::mutex render_mutex;  // one frame at a time per tab
    std::atomic<uint64_t> newest{0};
    std::atomic<bool> cancel{false};
    Clock::time_point used;
};

FrameService::FrameService(const std::vector<const CompressedVolume*>& volumes, int threads, uint32_t max_tabs,
                           uint32_t max_in_flight)
    : volumes_(volumes),
      threads_(threads),
      max_tabs_(max_tabs),
      max_in_flight_(std::max(1u, max_in_flight)),
      idle_renderers_(volumes.size()),
      warming_(volumes.size(), 0) {}

FrameService::~FrameService() = default;

std::shared_ptr<FrameService::Tab> FrameService::tab(const std::string& id) {
    std::lock_guard lock(mutex_);
    for (auto& t : tabs_) {
        if (t->id == id) {
            t->used = Clock::now();
            return t;
        }
    }
    if (tabs_.size() >= max_tabs_) {
        // The least recently used tab that no request holds is forgotten.
        auto victim = tabs_.end();
        for (auto it = tabs_.begin(); it != tabs_.end(); ++it)
            if (it->use_count() == 1 && (victim == tabs_.end() || (*it)->used < (*victim)->used)) victim = it;
        if (victim == tabs_.end()) return nullptr;
        tabs_.erase(victim);
    }
    auto t = std::make_shared<Tab>();
    t->id = id;
    t->used = Clock::now();
    tabs_.push_back(t);
    return t;
}

bool FrameService::acquire_slot(const Tab& t, uint64_t seq) {
    std::unique_lock lock(mutex_);
    // Polls for staleness too: a newer request of the tab wakes no one.
    while (in_flight_ >= max_in_flight_) {
        if (t.newest.load() > seq) return false;
        slot_freed_.wait_for(lock, std::chrono::milliseconds(5));
    }
    if (t.newest.load() > seq) return false;
    ++in_flight_;
    return true;
}

void FrameService::release_slot() {
    std::lock_guard lock(mutex_);
    --in_flight_;
    slot_freed_.notify_all();
}

std::unique_ptr<render::VolumeRenderer> FrameService::take_renderer(uint32_t volume) {
    {
        std::unique_lock lock(mutex_);
        // The first request waits for the warm-up's renderer rather than setting up a
        // second one beside it on the same cores.
        renderer_back_.wait(lock, [&] { return !warming_[volume] || !idle_renderers_[volume].empty(); });
        auto& idle = idle_renderers_[volume];
        if (!idle.empty()) {
            auto r = std::move(idle.back());
            idle.pop_back();
            return r;
        }
    }
    return std::make_unique<render::VolumeRenderer>(*volumes_[volume]);
}

void FrameService::give_back(uint32_t volume, std::unique_ptr<render::VolumeRenderer> r) {
    std::lock_guard lock(mutex_);
    idle_renderers_[volume].push_back(std::move(r));
    renderer_back_.notify_all();
}

void FrameService::begin_warm_up() {
    std::lock_guard lock(mutex_);
    std::fill(warming_.begin(), warming_.end(), uint8_t(1));
}

void FrameService::warm_up(const render::TransferFunction& tf) {
    for (uint32_t v = 0; v < volumes_.size(); ++v) {
        auto camera = render::camera_view(volumes_[v]->info(), "front");
        if (!camera.ok()) {
            std::lock_guard lock(mutex_);
            warming_[v] = 0;
            renderer_back_.notify_all();
            continue;
        }
        std::unique_ptr<render::VolumeRenderer> r;
        try {  // a warm-up that fails (memory) only leaves the first frame cold
            r = std::make_unique<render::VolumeRenderer>(*volumes_[v]);
            render::RenderOptions ro;
            ro.width = ro.height = 512;
            ro.threads = threads_;
            (void)r->render(*camera, tf, ro);
        } catch (const std::exception&) {
            r.reset();
        }
        std::lock_guard lock(mutex_);
        warming_[v] = 0;
        if (r) idle_renderers_[v].push_back(std::move(r));
        renderer_back_.notify_all();
    }
}

void FrameService::cancel_all() {
    std::lock_guard lock(mutex_);
    for (auto& t : tabs_) {
        t->newest = UINT64_MAX;
        t->cancel = true;
    }
}

Result<FrameResult> FrameService::render(const FrameSpec& spec) {
    if (spec.volume >= volumes_.size()) return Status(ErrorCode::kInvalidArgument, "no such volume");
    FrameResult result;
    auto t = tab(spec.tab);
    if (!t) {
        result.kind = FrameResult::Kind::kBusy;
        return result;
    }
    uint64_t seen = t->newest.load();
    while (seen < spec.seq && !t->newest.compare_exchange_weak(seen, spec.seq)) {
    }
    result.kind = FrameResult::Kind::kSuperseded;
    if (spec.seq < t->newest.load()) return result;
    t->cancel = true;  // the frame in flight, if any, stops at its next tile
    std::unique_lock lock(t->render_mutex);
    t->cancel = false;
    // Checked after clearing: a newer request that came in between has set cancel again.
    if (spec.seq < t->newest.load() || !acquire_slot(*t, spec.seq)) return result;
    struct Slot {
        FrameService* s;
        ~Slot() { s->release_slot(); }
    } slot{this};

    struct Borrowed {
        FrameService* s;
        uint32_t volume;
        std::unique_ptr<render::VolumeRenderer> r;
        ~Borrowed() { s->give_back(volume, std::move(r)); }
    } renderer{this, spec.volume, take_renderer(spec.volume)};
    render::RenderOptions ro;
    ro.width = spec.width;
    ro.height = spec.height;
    ro.threads = threads_;
    ro.cancel = &t->cancel;
    if (spec.quality == Quality::kMoving) {
        ro.lod = render::kLodAuto;
        ro.budget_ms = spec.budget_ms;
    }
    render::RenderStats stats;
    const auto t0 = Clock::now();
    auto image = renderer.r->render(spec.camera, spec.tf, ro, &stats);
    if (!image.ok()) {
        if (t->cancel.load() || spec.seq < t->newest.load()) return result;
        return image.status();
    }
    const double render_ms = ms_since(t0);
    const auto t1 = Clock::now();
    auto rgba = io::srgb8_from_linear(image->width, image->height, image->rgba.data());
    if (!rgba.ok()) return rgba.status();
    auto bytes = spec.quality == Quality::kStill
                     ? io::encode_png(image->width, image->height, 4, rgba->data(), true)
                     : io::encode_jpeg(image->width, image->height, over_black(*rgba).data(), 85);
    if (!bytes.ok()) return bytes.status();
    result.kind = FrameResult::Kind::kImage;
    result.content_type = spec.quality == Quality::kStill ? "image/png" : "image/jpeg";
    result.bytes = std::move(*bytes);
    result.stats_json = stats_json(spec, stats, render_ms, ms_since(t1), result.bytes.size());
    return result;
}

}  // namespace wvol::viewer::detail
