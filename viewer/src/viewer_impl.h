// The viewer's state, shared by its routes (routes.cpp) and its setup (viewer.cpp).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "frame_service.h"
#include "http_server.h"
#include "wvol/viewer.h"
#include "wvol/wvol.h"

namespace wvol::viewer {

struct OpenVolume {
    OpenVolume(std::string p, CompressedVolume v) : path(std::move(p)), volume(std::move(v)) {}
    std::string path;  // absolute, for the page's `wvol render` command line
    CompressedVolume volume;
    nlohmann::json facts;  // dims, geometry, sizes, scene, slice geometry
    std::once_flag histogram_once;
    std::string histogram_json;
};

struct Viewer::Impl {
    ViewerOptions options;
    std::string token;
    std::vector<std::unique_ptr<OpenVolume>> volumes;
    std::unique_ptr<detail::FrameService> frames;
    std::unique_ptr<detail::HttpServer> server;
    std::thread warm_up;

    detail::HttpResponse handle(const detail::HttpRequest& request);
    detail::HttpResponse route(const detail::HttpRequest& request, const std::map<std::string, std::string>& query);
    detail::HttpResponse volumes_list() const;
    detail::HttpResponse presets() const;
    detail::HttpResponse histogram(OpenVolume& v);
    detail::HttpResponse slice(OpenVolume& v, const std::map<std::string, std::string>& query);
    detail::HttpResponse frame(const detail::HttpRequest& request);
    detail::HttpResponse parse_tf(const detail::HttpRequest& request) const;
};

// The facts the page shows about a file (volume_facts.cpp).
nlohmann::json volume_facts(const std::string& path, const CompressedVolume& v);

// The page (page.cpp, generated from viewer/web at build time).
extern const char kPageHtml[];

}  // namespace wvol::viewer
