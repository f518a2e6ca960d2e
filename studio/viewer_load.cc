#include "studio/viewer_load.h"

#include <chrono>
#include <thread>

#include "core/error.h"

namespace glint::studio {

ViewerLoad::ViewerLoad(const Rig& rig, int readers, int stalled, const std::string& web_root)
    : readers_(readers), stalled_(stalled) {
  WebServerOptions so;
  so.port = 0;
  so.web_root = web_root;
  server_ = std::make_unique<WebServer>(so, nullptr, nullptr);
  viewer_ = std::make_unique<LiveViewer>(LiveViewerOptions(), rig, server_.get());
  for (int k = 0; k < readers + stalled; ++k) {
    const auto mode = k < readers ? WsClient::Mode::kReader : WsClient::Mode::kStalled;
    clients_.push_back(std::make_unique<WsClient>("127.0.0.1", server_->port(), "/ws", mode));
  }
  // Every client is registered before the pipeline starts.
  for (int i = 0; i < 100 && server_->NumClients() < readers + stalled; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (server_->NumClients() != readers + stalled)
    throw Error("viewer load: " + std::to_string(server_->NumClients()) + " of " + std::to_string(readers + stalled) +
                " clients connected");
}

ViewerLoad::~ViewerLoad() {
  viewer_.reset();
  clients_.clear();  // the stalled ones close: their senders see the error and end
  server_.reset();
}

ViewerLoadReport ViewerLoad::Report() const {
  ViewerLoadReport r;
  r.readers = readers_;
  r.stalled = stalled_;
  r.clients = server_->Clients();
  for (const auto& c : clients_) r.read.push_back(c->messages());
  r.pictures = viewer_->pictures();
  return r;
}

}  // namespace glint::studio
