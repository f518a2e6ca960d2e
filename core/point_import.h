#pragma once
// 2D points written by other calibration tools, read into Glint's blob rows (core/recording.h) so
// that `glint import-points` can write a blob-only recording (rig.json + blobs.csv [+ timestamps.csv])
// that `glint calibrate wand` and `glint reconstruct` read. Pixel coordinates are converted to
// Glint's (OpenCV's: the centre of the top-left pixel is (0, 0)).
//
// Layouts (each from the tool's own documentation or code, read, not copied):
// - MultiCamSelfCal (T. Svoboda et al., "A convenient multi-camera self-calibration for virtual
//   environments", PRESENCE 14(4), 2005; CommonCfgAndIO/loaddata.m, FindingPoints/im2points.m):
//   points.dat, a whitespace-separated 3M x N matrix (M cameras, N frames; per camera the rows x, y,
//   1 of its point in every frame, NaN where none); IdMat.dat (optional), M x N of 0/1, which frames
//   hold a point; Res.dat (optional), M x 2 image sizes (width height). Coordinates are MATLAB image
//   coordinates (the top-left pixel's centre at (1, 1)): Glint's are one less.
// - MultiCamSelfCal's per-camera output camK.points4cal.dat (gocal.m): rows X Y Z W x y w, a
//   reconstructed homogeneous 3D point and its distorted image point; the same 3D point in several
//   files is one frame (matched by its exact text), frames numbered in order of first appearance.
// - caliscope's xy.csv (docs/triangulation_api.md): a header naming sync_index, cam_id (older files:
//   port), point_id (its calibration board's files: keypoint_id, the corner, beside object_id),
//   img_loc_x, img_loc_y and optionally frame_time (seconds); OpenCV pixels.
// - Plain per-camera CSV: one file per camera named after it (cam0.csv), rows frame,x,y (OpenCV
//   pixels), an optional header line whose first field is not a number, and an optional fourth
//   column t (seconds).

#include <cstdint>
#include <string>
#include <vector>

#include "core/recording.h"

namespace glint {

struct ImportedPoints {
  std::vector<std::string> cameras;   // names, in the tool's order
  std::vector<int> widths, heights;   // per camera, 0 where the format does not say
  std::vector<BlobRow> rows;          // one blob per point per camera frame
  std::vector<FrameTimestamp> times;  // per camera frame, when the format has times
};

// Reads FOLDER/points.dat (+ IdMat.dat, Res.dat). Cameras are named cam1..camM (MultiCamSelfCal's
// numbering). Throws glint::Error naming the file and line for a malformed matrix.
ImportedPoints ReadMultiCamSelfCalPoints(const std::string& folder);

// Reads every FOLDER/camK.points4cal.dat (K from 1 up, as many as exist; cameras named camK).
ImportedPoints ReadMultiCamSelfCalPoints4Cal(const std::string& folder);

// Reads a caliscope xy.csv; cameras named cam<cam_id>.
ImportedPoints ReadCaliscopeXy(const std::string& path);

// Reads plain per-camera CSV files; each camera is named after its file's stem.
ImportedPoints ReadPerCameraCsv(const std::vector<std::string>& paths);

}  // namespace glint
