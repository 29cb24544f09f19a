#include <filesystem>
#include <system_error>

#include "guard.h"
#include "viewer_impl.h"
#include "wvol/render.h"

namespace wvol::viewer {

Viewer::Viewer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Viewer::~Viewer() {
    if (impl_ && impl_->frames) impl_->frames->cancel_all();
    if (impl_ && impl_->warm_up.joinable()) impl_->warm_up.join();
}

Result<std::unique_ptr<Viewer>> Viewer::open(const ViewerOptions& options) {
    if (options.files.empty()) return Status(ErrorCode::kInvalidArgument, "no .wvol file to view");
    if (!options.token.empty() && options.token.size() < 16)
        return Status(ErrorCode::kInvalidArgument, "a fixed token needs at least 16 characters");
    auto impl = std::make_unique<Impl>();
    impl->options = options;
    impl->token = options.token.empty() ? detail::random_token() : options.token;
    std::vector<const CompressedVolume*> volumes;
    for (const auto& file : options.files) {
        auto cv = CompressedVolume::open(file);
        if (!cv.ok()) return Status(cv.status().code(), file + ": " + cv.status().message());
        std::error_code ec;
        const std::string absolute = std::filesystem::absolute(file, ec).lexically_normal().string();
        auto v = std::make_unique<OpenVolume>(ec ? file : absolute, std::move(*cv));
        v->facts = volume_facts(v->path, v->volume);
        volumes.push_back(&v->volume);
        impl->volumes.push_back(std::move(v));
    }
    impl->frames = std::make_unique<detail::FrameService>(volumes, options.threads, options.max_tabs,
                                                          options.max_frames_in_flight);
    detail::HttpLimits limits;
    limits.max_connections = options.max_connections;
    if (!(options.read_timeout_s > 0 && options.read_timeout_s <= 3600))
        return Status(ErrorCode::kInvalidArgument, "read timeout must be in (0, 3600] s");
    limits.read_timeout_s = options.read_timeout_s;
    Impl* raw = impl.get();
    auto server = detail::HttpServer::bind(options.listen, options.port, limits,
                                           [raw](const detail::HttpRequest& r) { return raw->handle(r); });
    if (!server.ok()) return server.status();
    impl->server = std::move(*server);
    return std::unique_ptr<Viewer>(new Viewer(std::move(impl)));
}

uint16_t Viewer::port() const { return impl_->server->port(); }

std::string Viewer::url() const {
    std::string host = impl_->options.listen;
    if (host == "0.0.0.0") host = "127.0.0.1";
    if (host == "::") host = "::1";
    if (host.find(':') != std::string::npos) host = "[" + host + "]";
    return "http://" + host + ":" + std::to_string(port()) + "/?t=" + impl_->token;
}

void Viewer::serve() {
    if (!impl_->warm_up.joinable()) {
        Impl* impl = impl_.get();
        impl_->frames->begin_warm_up();
        impl_->warm_up = std::thread([impl] {
            auto tf = render::transfer_function_preset("skin");  // the page's first transfer function
            if (tf.ok()) impl->frames->warm_up(*tf);
        });
    }
    impl_->server->run();
}

void Viewer::stop() {
    impl_->frames->cancel_all();
    impl_->server->stop();
}

}  // namespace wvol::viewer
