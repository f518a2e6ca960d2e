#pragma once
// glint studio: one process that runs the live pipeline (live/live_pipeline.h) on the rig's cameras,
// or replays a recording folder through it again and again, and serves the browser UI and its
// WebSocket API (protocol.h, web_server.h).
//
//   camera workers --tap--> PictureEncoder (nice 10: downscale, JPEG) --> every client's send queue
//   output thread --sink--> latest LiveFrame --(30 Hz, broadcaster thread)--> markers messages
//   status handler (2 Hz) --> status messages
//   browser --> ParseControl --> detector threshold (live, saved into the rig file's source),
//                                 full-size view, review frames (RecordingReview, own thread)
//
// The pipeline never waits for the UI: its threads only copy a frame now and then (try-lock) or the
// last LiveFrame (a short lock); encoding and sending happen on other threads, and each client's
// queue drops what it cannot send (web_server.h).
//
// Setup mode: --rig names a file that does not exist (and no --recording): nothing runs; the page
// lists the connected cameras (V4L2, Aravis) and writes the rig file from the ones chosen.
//
// Calibration: the wizard (calibration_wizard.h) records wand and L-frame takes from the running
// pipeline and calibrates off the real-time path (also from a board take: the last take recorded
// from the page, else the --recording replayed); "save" writes its rig (poses, intrinsics) into the
// rig file and the studio starts again on it. With --recording and a --rig that does not exist yet,
// the recording's rig is the one run, and the file is written on the first save.
//
// Files: only the rig file named by rig_path is written (thresholds, device controls, the rig made
// in setup mode, the calibration; reflection masks beside it: reflection_mask.h; the refined rig of
// a camera that moved, on request, to refined_rig_path, never rig_path unless named so; a saved wand
// calibration's wand samples to RIG.wand.trc beside it), only the recording folder
// named by recording is read, takes are written only below record_root (a new takeNNN folder each);
// nothing a browser sends names a path.

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "studio/calibration_wizard.h"
#include "studio/live_viewer.h"
#include "studio/review.h"
#include "studio/web_server.h"

namespace glint::nodes {
class NodeHub;
}

namespace glint::studio {

struct StudioOptions {
  std::string rig_path;              // --rig: cameras with "source" objects; thresholds are saved here
  std::string recording;             // --recording: replayed live (looped) and reviewed frame by frame
  std::string record_root;           // --record-to: takes started from the page go to DIR/take001, take002, ...
  std::vector<std::string> streams;  // --stream URL: every live frame sent there (live/stream.h), listed in the page
  // --refined-rig: where "save_refined_rig" writes the rig with the poses the live camera monitor
  // re-estimated; "" : beside the rig file as NAME.refined.json (without --rig: the recording's
  // rig.refined.json, beside it in the recording folder)
  std::string refined_rig_path;
  // --samples: a trajectory file (.trc, .c3d, .csv) whose samples the volume layer draws as where the
  // wand was seen; "" : the rig file's RIG.wand.trc beside it when it exists (calibration_session.h
  // WandPathFile; without --rig: the recording's rig.wand.trc)
  std::string wand_samples_path;
  WebServerOptions server;   // bind, port, web_root, token
  LiveViewerOptions viewer;  // pictures, markers and status to the browsers
  ReviewOptions review;
  WizardOptions wizard;       // the calibration wizard: coverage, "enough", the calibration's options
  double speed = 1.0;         // replay speed of the recording (1: its own rate)
  bool loop = true;           // replay the recording again when it ends
  int realtime_priority = 0;  // live cameras: SCHED_FIFO priority of the pipeline (0: normal)
  // Capture nodes (docs/nodes.md): where takes, thresholds and masks reach the node cameras (the hub
  // the node backend was registered with; null: node cameras record nothing and keep their detector)
  std::shared_ptr<nodes::NodeHub> nodes;

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

// The built web app's folder: $GLINT_STUDIO_WEB when set, else the build folder's studio/web.
std::string DefaultWebRoot();

class Studio {
 public:
  // Reads the rig (rig_path, else the recording's rig.json) and the recording's index and starts the
  // web server. Throws glint::Error naming the file or option that is wrong.
  explicit Studio(const StudioOptions& options);
  ~Studio();
  Studio(const Studio&) = delete;
  Studio& operator=(const Studio&) = delete;

  // The address to open in a browser (with the token when one is required).
  std::string Url() const;
  int port() const;

  // Runs the pipeline and serves until *stop becomes true (false), or until the page wrote the rig
  // file in setup mode or saved a calibration (true: make a Studio again with the same options to
  // run its cameras on it).
  bool Run(const std::atomic<bool>& stop);

  // After Run: the wand samples file the page's saved calibration wrote beside the rig file ("" when
  // it wrote none: a board calibration); nullopt when no calibration was saved.
  std::optional<std::string> SavedWandPath() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::studio
