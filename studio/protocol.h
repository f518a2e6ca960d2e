#pragma once
// The WebSocket API of glint studio (docs/studio.md): JSON text messages both ways, and binary
// picture messages from the server.
//
// Server to browser (text): {"type": "hello", ...} once on connecting (the rig's cameras with
// intrinsics and pose for the frusta, the mode, the detector thresholds), "status" (per camera fps,
// drops, blobs, state; per stage latency; the clients' send queues), "markers" (one LiveFrame:
// markers with id, position in metres and provenance, rigid bodies), "review" (one frame of the
// recorded footage: the reconstructed markers with their provenance), "ok" / "error" (the answer to
// a request, with its "id"), "watch" (the live camera monitor's state per camera, at once when a
// camera is found moved or used again; the same array as a status's "watch").
//
// Server to browser (binary): a picture: uint32 little-endian n, then n bytes of JSON header
// {"type": "picture", "camera", "name", "frame", "width", "height" (of the camera image), "scale"
// (picture pixels per image pixel), "blobs": [[x, y, area, flags], ...] in image pixels, "cap_hit",
// "review" (true: a frame of the recorded footage)}, then the JPEG.
//
// Browser to server: {"type": T, "id": ANY (optional, echoed)} with T one of
//   "set_threshold" {"camera": NAME|"all", "value": 1..65535}
//   "view"          {"camera": NAME|null}: this camera's pictures at full size (null: none)
//   "review_frame"  {"frame": 0..frames-1}: one frame of the recorded footage
//   "record"        {"on": true|false}: start a new take (in the folder given by --record-to) or stop
//   "set_control"   {"camera": NAME, "control": "exposure"|"gain"|"frame_rate", "value": >= 0}: on
//                   the device while it runs (capture/camera_controls.h units), saved in the rig
//   "mask"          {"camera": NAME|"all", "action": "learn"|"clear", "frames": 1..600 (learn)}:
//                   the static-reflection mask (studio/reflection_mask.h)
//   "list_cameras"  {"aravis": true|false}: the connected cameras (V4L2; Aravis when true: GigE
//                   discovery broadcasts on every interface)
//   "make_rig"      {"cameras": [{"name", "backend": "v4l2"|"aravis", "device", "width", "height",
//                   "frame_rate" (optional)}, ...]}: writes the --rig file (setup mode only)
//   "wizard"        {"action": "record_wand" ("wand": "3:A,B"|"1", optional: Glint's wand),
//                   "stop_wand", "calibrate" ("focal": 1..100000 px, optional: the rig's intrinsics),
//                   "calibrate_board" ("board": a board spec as glint calibrate board takes,
//                   "intrinsics": true to hold the rig's intrinsics as known, optional; the board
//                   take: the last take recorded from the page, else --recording),
//                   "lframe" ("frames": 1..10000, optional), "save"}: the calibration wizard
//                   (calibration_wizard.h); its state comes as "wizard" messages
//   "save_refined_rig" {}: the rig with the poses the live camera monitor re-estimated for cameras
//                   that moved, written to the refined rig file (never the --rig file unless named so)
// Everything is validated: unknown types or fields, wrong types, values out of range and unknown
// camera names are answered with an error naming the field and what was expected.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capture/camera_controls.h"
#include "core/blob.h"
#include "core/rig.h"
#include "core/trajectories.h"
#include "live/live_frame.h"
#include "live/live_pipeline.h"
#include "studio/web_server.h"

namespace glint::studio {

struct ControlRequest {
  enum class Kind {
    kSetThreshold,
    kView,
    kReviewFrame,
    kRecord,
    kSetControl,
    kMask,
    kListCameras,
    kMakeRig,
    kWizard,
    kSaveRefinedRig
  };
  struct NewCamera {  // make_rig: one camera of the rig to write
    std::string name, backend, device;
    int width = 0, height = 0;
    double frame_rate = 0.0;  // 0: the device's
  };
  Kind kind = Kind::kSetThreshold;
  std::string id_json = "null";  // the request's "id", as JSON, echoed in the answer
  int camera = -1;               // rig index; -1: all cameras (set_threshold) or none (view)
  int value = 0;                 // set_threshold: the threshold
  int64_t frame = 0;             // review_frame
  bool on = false;               // record: start (true) or stop; mask: learn (true) or clear
  capture::CameraControl control = capture::CameraControl::kExposure;  // set_control
  double number = 0.0;                                                 // set_control: the value
  std::vector<NewCamera> new_cameras;                                  // make_rig
  std::string action;                                                  // wizard: record_wand, stop_wand, ...
  std::string wand = "3:0.2,0.5";                                      // wizard record_wand: the wand (ParseWandSpec)
  std::string board;  // wizard calibrate_board: the board (ParseBoardSpec); `on`: the rig's intrinsics as known
};

// Parses and validates one message from a browser. nullopt with *error (what is wrong, naming the
// field) for anything malformed; *id_json is the request's id when it could be read, else "null".
std::optional<ControlRequest> ParseControl(
    const std::string& text, const Rig& rig, int64_t review_frames, std::string* error, std::string* id_json);

std::string OkJson(const std::string& id_json, const std::string& message);
// An answer with figures besides the message ("data": the JSON object `data_json`).
std::string OkJson(const std::string& id_json, const std::string& message, const std::string& data_json);
std::string ErrorJson(const std::string& id_json, const std::string& message);

struct HelloInfo {
  std::string mode;                   // "live" or "recording"
  std::string rig_path;               // where thresholds are saved ("" when not saved)
  std::string recording;              // the recording folder ("" when none)
  std::vector<int> thresholds;        // per rig camera
  std::vector<std::string> backends;  // per rig camera: "v4l2", "aravis", "playback" ("" : none)
  std::vector<std::string> controls;  // per rig camera: JSON object of the device controls saved
  int64_t review_frames = 0;          // frames of the recorded footage to scrub (0: none)
  std::string record_root;            // where takes are recorded ("" : recording from the page is off)
  double rate_hz = 0.0;
};
std::string HelloJson(const Rig& rig, const HelloInfo& info);

// One camera as the page draws it (hello's "cameras" and the wizard's results): name, index, size,
// intrinsics, "R" (cam_from_world, row-major) and "centre" (world, metres).
std::string CameraViewJson(const Camera& camera, int index);

// Per camera fps, drops, blobs and state; latency per stage (ms); the clients' queues and drops;
// the picture encoder's counts.
struct PictureStats {
  int64_t encoded = 0;     // pictures encoded
  int64_t skipped = 0;     // frames offered while the encoder was busy with that camera
  double encode_ms = 0.0;  // mean time to scale and encode one picture
};
std::string StatusJson(const live::LiveStats& stats,
                       const std::vector<int>& thresholds,
                       const std::vector<ClientStats>& clients,
                       const PictureStats& pictures,
                       const std::string& review_state,
                       int64_t pipeline_runs);

// The live camera monitor's state per rig camera (live::LiveStats::watched; reconstruct/camera_drift.h):
// {"type": "watch", "cameras": [{"name", "state": "learning"|"ok"|"moved"|"confirming"|"re-estimated",
// "left_out", "excess_px" (residual level above its normal, px, of the last 2 s window),
// "baseline_px" (its normal), "since_s" (take time of the last change), "moved_mm", "turned_deg"
// (re-estimated so far), "pose_pairs" (confirming: clean pairs collected for the final pose),
// "window_pairs" (marker / blob matches of the last window)}]};
// a status carries the same array as "watch" (empty when cameras are not watched).
std::string WatchJson(const Rig& rig, const std::vector<reconstruct::CameraDriftState>& watched);

std::string MarkersJson(const live::LiveFrame& frame);

// One frame of reconstructed trajectories: markers with label, position and provenance.
std::string ReviewJson(const Trajectories& trajectories, int frame, int64_t recording_frame);

struct PictureHeader {
  int camera = 0;
  std::string name;
  int64_t frame = 0;
  int width = 0, height = 0;  // camera image
  double scale = 1.0;         // picture / image pixels
  bool review = false;
};
// The binary message: header (with the blobs) and the JPEG bytes.
std::string PictureMessage(const PictureHeader& header, const BlobList& blobs, const std::vector<uint8_t>& jpeg);

}  // namespace glint::studio
