#pragma once
// Writes a synthetic recording folder (the layout of core/recording.h and DESIGN.md): rig.json,
// cam<i>/NNNNNN.png (8-bit grayscale, png_writer.h), timestamps.csv (each camera's clock), and the ground truth in
// truth/: truth.c3d and truth.csv (trajectories at the nominal instants k / rate), centroids_2d.csv
// (projected marker centres with visibility), exposures.csv (true exposure instants) and scene.json
// (what was rendered, with which options and seed).

#include <string>

#include "capture/synthetic/renderer.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/rig.h"

namespace glint::synthetic {

struct RecordingWriterOptions {
  bool overwrite = false;   // replace an earlier recording in the folder (its rig.json, timestamps.csv,
                            // truth/ and camera folders only); otherwise the folder must be empty or new
  bool write_truth = true;  // write truth/
};

struct RecordingSummary {
  std::string folder;
  int cameras = 0;
  int frames = 0;  // per camera
  int markers = 0;
  int64_t images = 0;
  double duration = 0.0;          // s, frames / rate
  double visible_fraction = 0.0;  // of (camera, frame, marker) triples
  double render_seconds = 0.0;    // wall time spent
};

// Renders `scene` with `rig` into `folder`. `truth` is used as given (see TruthForScene to take the
// scene's marker size and scripted gaps). Throws glint::Error when the folder cannot be written or is
// not empty (unless overwrite), or for invalid options.
RecordingSummary WriteSyntheticRecording(const std::string& folder,
                                         const Scene& scene,
                                         const Rig& rig,
                                         const SequenceOptions& sequence,
                                         const RenderTruthOptions& truth,
                                         const RenderNoiseOptions& noise,
                                         const RecordingWriterOptions& writer = {},
                                         const ProgressCallback& progress = nullptr);

// Makes `folder` (and a folder per rig camera) ready for a recording: new or empty, or, with
// `overwrite`, cleared of an earlier recording's files (only what these writers create). Throws
// glint::Error naming the folder.
void PrepareRecordingFolder(const std::string& folder, const Rig& rig, bool overwrite);

// Reads an 8-bit grayscale image (OpenCV; any PNG is converted to 8-bit gray). Throws glint::Error
// naming the path. (Images are written with png_writer.h.)
Image8 ReadPng8(const std::string& path);

}  // namespace glint::synthetic
