// The live pipeline with the rig's camera time offsets (reconstruct/time_alignment.h): the live
// reconstruction stage moves each camera's blobs to the set's instant exactly as the offline one does,
// and an offset the grouping cannot use is refused naming the camera.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "capture/synthetic/observations.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"
#include "live/live_pipeline.h"
#include "live/live_reconstruction.h"
#include "reconstruct/pipeline.h"
#include "tests/live/fake_camera.h"

namespace glint::live {
namespace {

// Four cameras exposing 0, 2, 5 and 8 ms after the set's instant at 60 Hz; six markers circling.
std::vector<FrameSet> Take(const Rig& rig, int frames) {
  const std::vector<double> offsets = {0.0, 0.002, 0.005, 0.008};
  std::mt19937 rng(9);
  synthetic::ObservationOptions o;
  o.noise_px = 0.1;
  std::vector<FrameSet> out;
  for (int k = 0; k < frames; ++k) {
    FrameSet set;
    set.index = k;
    set.timestamp = k / 60.0;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      const double t = set.timestamp + offsets[c];
      std::vector<std::optional<Eigen::Vector3d>> points;
      for (int m = 0; m < 6; ++m)
        points.push_back(Eigen::Vector3d(0.8 * std::cos(1.5 * t + m), 0.8 * std::sin(1.5 * t + m), 0.5 + 0.15 * m));
      std::vector<std::vector<int>> blob_point;
      set.cameras.push_back(synthetic::ProjectFrame(o, rig, points, rng, &blob_point).cameras[c]);
    }
    out.push_back(set);
  }
  return out;
}

TEST(LiveTimeAlignment, TheLiveStageUsesTheRigsOffsetsAsTheOfflineOneDoes) {
  Rig rig = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  const std::vector<FrameSet> take = Take(rig, 120);
  const std::vector<std::string> offsets = {"0", "0.002", "0.005", "0.008"};
  Rig with = rig;
  for (int c = 0; c < 4; ++c) with.cameras[c].extra["time_offset_s"] = offsets[c];

  LiveReconstructionOptions lo;
  lo.fill.method = predict::FillMethod::kNone;
  lo.watch_cameras = false;
  LiveReconstruction live(lo, with), live_ignoring(lo, rig);
  reconstruct::PipelineOptions po;
  po.camera_check.enabled = false;
  reconstruct::SequenceReconstructor offline(po, with);
  double live_sum = 0.0, ignoring_sum = 0.0;
  int n = 0;
  for (const FrameSet& set : take) {
    const LiveFrame a = live.Process(set);
    const LiveFrame b = live_ignoring.Process(set);
    const reconstruct::FrameResult& r = offline.Push(set);
    ASSERT_EQ(a.markers.size(), r.markers.size()) << "set " << set.index;
    for (size_t m = 0; m < r.markers.size(); ++m)
      EXPECT_EQ(a.markers[m].position, r.markers[m].position) << "set " << set.index << " marker " << m;
    for (const LiveMarker& m : a.markers) live_sum += m.residual_m, ++n;
    for (const LiveMarker& m : b.markers) ignoring_sum += m.residual_m;
  }
  ASSERT_GT(n, 0);
  // The ignoring stage's residuals are far larger (the 8 ms camera is centimetres off).
  EXPECT_GT(ignoring_sum, 4 * live_sum);
}

TEST(LiveTimeAlignment, AnOffsetOfHalfAPeriodOrMoreIsRefusedNamingTheCamera) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 2;
  ring.width = ring.height = 64;
  ring.focal_length = 50;
  Rig rig = synthetic::MakeRingRig(ring);
  rig.cameras[1].extra["time_offset_s"] = "0.006";  // over half of 1/120 s
  LivePipelineOptions o;
  o.frame_rate = 120.0;
  o.fill.method = predict::FillMethod::kNone;
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  for (int c = 0; c < 2; ++c) sources.push_back(std::make_unique<testing::FakeCamera>(testing::FakeCameraScript()));
  try {
    LivePipeline p(o, rig, std::move(sources));
    FAIL() << "accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("\"cam1\""), std::string::npos) << what;
    EXPECT_NE(what.find("half a frame period"), std::string::npos) << what;
    EXPECT_NE(what.find("--time-offsets"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace glint::live
