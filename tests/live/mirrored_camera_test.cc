// A camera whose driver mirrors its picture, declared with "mirrored": true in its rig entry
// (capture/mirrored_cameras.h): glint reconstruct (RecordingBlobs) and the live pipeline both
// unmirror its blobs, so that it supports the markers like the others; without the field its blobs
// agree with nothing.

#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "capture/mirrored_cameras.h"
#include "capture/playback_source.h"
#include "capture/synthetic/observations.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/recording.h"
#include "live/live_pipeline.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/trajectory_comparison.h"

namespace glint::live {
namespace {
namespace fs = std::filesystem;

constexpr int kFrames = 90, kMarkers = 5;
constexpr double kRate = 60.0;

Eigen::Vector3d Marker(int m, double t) {
  return Eigen::Vector3d(0.7 * std::cos(1.2 * t + 1.3 * m), 0.7 * std::sin(1.2 * t + 1.3 * m), 0.4 + 0.25 * m);
}

// A blob-only recording of the rig's cameras, camera 1 delivering mirrored pictures; the truth.
Trajectories WriteTake(const Rig& rig, const fs::path& folder) {
  fs::remove_all(folder);
  fs::create_directories(folder);
  Rig declared = rig;
  declared.cameras[1].extra["mirrored"] = "true";
  WriteRig((folder / kRecordingRigFile).string(), declared);
  std::mt19937 rng(4);
  synthetic::ObservationOptions o;
  o.noise_px = 0.1;
  o.blob_area = 10;
  std::vector<std::string> labels;
  for (int m = 0; m < kMarkers; ++m) labels.push_back("T" + std::to_string(m));
  Trajectories truth(labels, kFrames, kRate);
  std::vector<FrameTimestamp> times;
  BlobsCsvWriter writer((folder / kRecordingBlobsFile).string());
  for (int k = 0; k < kFrames; ++k) {
    std::vector<std::optional<Eigen::Vector3d>> points;
    for (int m = 0; m < kMarkers; ++m) {
      points.push_back(Marker(m, k / kRate));
      truth.At(k, m).position = *points.back();
      truth.At(k, m).provenance = Provenance::kMeasured;
    }
    std::vector<std::vector<int>> blob_point;
    FrameSet set = synthetic::ProjectFrame(o, rig, points, rng, &blob_point);
    capture::UnmirrorBlobs(rig.cameras[1].intrinsics.width, &set.cameras[1].blobs);  // what its driver delivers
    for (int c = 0; c < rig.NumCameras(); ++c) {
      times.push_back({rig.cameras[c].name, k, k / kRate});
      writer.Write(rig.cameras[c].name, k, set.cameras[c].blobs);
    }
  }
  WriteTimestampsCsv((folder / kRecordingTimestampsFile).string(), times);
  return truth;
}

TEST(MirroredCamera, ItsBlobsAreUnmirroredOfflineAndLive) {
  const Rig rig = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  const fs::path folder = fs::path(::testing::TempDir()) / "mirrored_camera_take";
  const Trajectories truth = WriteTake(rig, folder);
  const Rig declared = ReadRig((folder / kRecordingRigFile).string());

  // Offline (glint reconstruct), with and without the field.
  reconstruct::PipelineOptions po;
  po.camera_check.enabled = false;
  reconstruct::PipelineSummary with, without;
  const Trajectories offline = reconstruct::ReconstructRecording(po, declared, folder.string(), &with);
  reconstruct::ReconstructRecording(po, rig, folder.string(), &without);
  const reconstruct::TrajectoryComparison cmp = reconstruct::CompareTrajectories(offline, truth);
  EXPECT_EQ(offline.NumMarkers(), kMarkers);
  EXPECT_LT(cmp.measured_rmse_m, 0.001);
  EXPECT_GT(with.per_camera[1].observations, 0.95 * with.per_camera[1].blobs);
  EXPECT_LT(without.per_camera[1].observations, 0.1 * without.per_camera[1].blobs)
      << "without \"mirrored\" the camera's blobs should agree with nothing";

  // Live (glint live on the recording): the same markers.
  LivePipelineOptions lo;
  lo.grouper.mode = capture::FrameGrouperOptions::Mode::kFrameId;
  lo.fill.method = predict::FillMethod::kNone;
  lo.frame_rate = kRate;
  lo.lossless = true;
  const RecordingIndex index = ReadRecordingIndex(folder.string());
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  for (int c = 0; c < declared.NumCameras(); ++c) {
    capture::PlaybackSourceOptions p;
    p.folder = folder.string();
    p.camera = declared.cameras[c].name;
    p.camera_index = c;
    p.rate_hz = kRate;
    p.width = declared.cameras[c].intrinsics.width;
    p.height = declared.cameras[c].intrinsics.height;
    sources.push_back(std::make_unique<capture::PlaybackSource>(p, index));
  }
  LivePipeline pipeline(lo, declared, std::move(sources));
  pipeline.SetMessageHandler([](const std::string&) {});
  pipeline.Run();
  const Trajectories live = pipeline.Collected();
  const reconstruct::TrajectoryComparison live_cmp = reconstruct::CompareTrajectories(live, truth);
  EXPECT_EQ(live.NumMarkers(), kMarkers);
  EXPECT_LT(live_cmp.measured_rmse_m, 0.001);
  EXPECT_GT(live_cmp.measured, static_cast<int64_t>(0.9 * kMarkers * kFrames));
  int four_views = 0, samples = 0;
  for (int k = 0; k < live.NumFrames(); ++k)
    for (int m = 0; m < live.NumMarkers(); ++m)
      if (live.At(k, m).provenance == Provenance::kMeasured) {
        ++samples;
        four_views += live.At(k, m).camera_mask == 0xf ? 1 : 0;
      }
  EXPECT_GT(four_views, 0.9 * samples) << "the mirrored camera supports the live markers too";
}

}  // namespace
}  // namespace glint::live
