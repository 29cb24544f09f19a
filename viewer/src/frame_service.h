// Frames for the page's tabs. A tab is the page's camera and its sequence of requests: a
// tab's newer request cancels its frame in flight, and requests made stale while they
// waited are answered "superseded" without rendering. At most `max_in_flight` frames
// render at once over all tabs, each with a VolumeRenderer borrowed from a pool per
// volume (its scratch memory is tens of MB on a large volume, so there are never more
// renderers than frames in flight); the pool hands back the renderer released last, so a
// lone user's moving frames keep one renderer and its level-of-detail budget control.
// All renderers read the process's one CompressedVolume per file.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "frame_request.h"
#include "wvol/wvol.h"

namespace wvol::viewer::detail {

struct FrameResult {
    enum class Kind : uint8_t { kImage, kSuperseded, kBusy } kind = Kind::kImage;
    std::string content_type;  // image/jpeg or image/png
    std::vector<uint8_t> bytes;
    std::string stats_json;    // one line: times, samples, cells, levels
};

class FrameService {
public:
    FrameService(const std::vector<const CompressedVolume*>& volumes, int threads, uint32_t max_tabs,
                 uint32_t max_in_flight);
    ~FrameService();
    Result<FrameResult> render(const FrameSpec& spec);
    // Cancels every frame in flight (shutting down).
    void cancel_all();
    // Renders one small frame of each volume into a pooled renderer, so that the page's
    // first frame does not pay for the renderer's set-up (its ranges, octree and scratch
    // memory: most of a cold frame). From a thread of its own while the browser starts.
    // begin_warm_up() first, from the thread that starts the warm-up, so that no request
    // slips in before it and sets up a renderer of its own.
    void begin_warm_up();
    void warm_up(const render::TransferFunction& tf);

private:
    struct Tab;
    std::shared_ptr<Tab> tab(const std::string& id);
    bool acquire_slot(const Tab& t, uint64_t seq);
    void release_slot();
    std::unique_ptr<render::VolumeRenderer> take_renderer(uint32_t volume);
    void give_back(uint32_t volume, std::unique_ptr<render::VolumeRenderer> r);

    std::vector<const CompressedVolume*> volumes_;
    int threads_;
    uint32_t max_tabs_, max_in_flight_;
    std::mutex mutex_;
    std::vector<std::shared_ptr<Tab>> tabs_;
    std::vector<std::vector<std::unique_ptr<render::VolumeRenderer>>> idle_renderers_;  // per volume
    std::vector<uint8_t> warming_;  // per volume: its warm-up frame is rendering
    std::condition_variable renderer_back_;
    uint32_t in_flight_ = 0;
    std::condition_variable slot_freed_;
};

}  // namespace wvol::viewer::detail
