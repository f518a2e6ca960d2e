#pragma once
// Viewers for measuring what watching costs the live pipeline (glint bench live --viewers): a
// WebServer on 127.0.0.1 (any free port) with a LiveViewer attached to the pipeline, and WebSocket
// clients on this machine, some reading every message as fast as they can, some connected and never
// reading (a stalled browser).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/rig.h"
#include "live/live_pipeline.h"
#include "studio/live_viewer.h"
#include "studio/web_server.h"
#include "studio/ws_client.h"

namespace glint::studio {

struct ViewerLoadReport {
  int readers = 0, stalled = 0;
  PictureStats pictures;             // encoded by the viewer
  std::vector<ClientStats> clients;  // the server's side: sent, dropped, queued per client
  std::vector<int64_t> read;         // messages each client read (stalled: 0)
};

class ViewerLoad {
 public:
  // Throws glint::Error when the server cannot start or a client cannot connect.
  ViewerLoad(const Rig& rig, int readers, int stalled, const std::string& web_root);
  ~ViewerLoad();
  ViewerLoad(const ViewerLoad&) = delete;
  ViewerLoad& operator=(const ViewerLoad&) = delete;

  void Attach(live::LivePipeline& pipeline) { viewer_->Attach(pipeline); }
  ViewerLoadReport Report() const;

 private:
  int readers_, stalled_;
  std::unique_ptr<WebServer> server_;
  std::unique_ptr<LiveViewer> viewer_;
  std::vector<std::unique_ptr<WsClient>> clients_;
};

}  // namespace glint::studio
