// The live pipeline's refined rig (LivePipeline::RefinedRig, `glint live --refined-rig`): a camera
// bumped during a take comes out of the pipeline with the pose the live camera monitor re-estimated.

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "live/live_pipeline.h"
#include "tests/live/bumped_take.h"

namespace glint::live {
namespace {

// One camera's blobs of a precomputed take, delivered as detected upstream (Frame::blobs), as fast
// as they are grabbed.
class BlobTakeSource : public capture::CameraSource {
 public:
  BlobTakeSource(std::shared_ptr<const std::vector<FrameSet>> take, int camera) : take_(take), camera_(camera) {}
  std::string Describe() const override { return "blob take"; }
  bool Start() override {
    state_ = capture::SourceState::kStreaming;
    return true;
  }
  void Stop() override {
    if (state_ == capture::SourceState::kStreaming) state_ = capture::SourceState::kStopped;
  }
  std::optional<capture::Frame> Grab(double) override {
    if (state_ != capture::SourceState::kStreaming) return std::nullopt;
    if (next_ >= take_->size()) {
      state_ = capture::SourceState::kEnded;
      return std::nullopt;
    }
    const FrameSet& set = (*take_)[next_];
    capture::Frame f;
    f.frame_id = static_cast<int64_t>(next_++);
    f.device_timestamp = set.timestamp;
    f.host_timestamp = capture::MonotonicNow();
    f.blobs = std::make_shared<BlobList>(set.cameras[camera_].blobs);
    ++frames_;
    return f;
  }
  capture::CameraSourceStats Stats() const override {
    capture::CameraSourceStats s;
    s.frames = frames_;
    return s;
  }
  capture::SourceState state() const override { return state_; }
  std::string last_error() const override { return ""; }

 private:
  std::shared_ptr<const std::vector<FrameSet>> take_;
  int camera_;
  size_t next_ = 0;
  int64_t frames_ = 0;
  capture::SourceState state_ = capture::SourceState::kStopped;
};

TEST(LivePipelineRefinedRig, CarriesThePoseOfACameraReestimatedAfterItMoved) {
  const testing::BumpedTake made = testing::MakeBumpedTake();
  const Rig& calibrated = made.calibrated;
  auto take = std::make_shared<const std::vector<FrameSet>>(made.sets);
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  for (int c = 0; c < calibrated.NumCameras(); ++c) sources.push_back(std::make_unique<BlobTakeSource>(take, c));
  LivePipelineOptions o;
  o.grouper.mode = capture::FrameGrouperOptions::Mode::kFrameId;
  o.fill.method = predict::FillMethod::kNone;
  o.frame_rate = 60.0;
  o.lossless = true;
  LivePipeline pipeline(o, calibrated, std::move(sources));
  std::vector<std::string> lines;
  pipeline.SetMessageHandler([&](const std::string& line) { lines.push_back(line); });
  std::vector<std::string> refined;
  pipeline.RefinedRig(&refined);
  EXPECT_TRUE(refined.empty());  // before the take: the calibrated rig
  pipeline.Run();

  const Rig out = pipeline.RefinedRig(&refined);
  ASSERT_EQ(refined.size(), 1u) << ::testing::PrintToString(lines);
  EXPECT_EQ(refined[0].rfind("cam1 (moved ", 0), 0u) << refined[0];
  const Pose& estimated = out.cameras[1].cam_from_world;
  const Pose& real = made.bumped.cameras[1].cam_from_world;
  EXPECT_LT((estimated.SourceOriginInTarget() - real.SourceOriginInTarget()).norm(), 0.0002);
  EXPECT_LT(Eigen::AngleAxisd(estimated.rotation * real.rotation.conjugate()).angle() * 180.0 / M_PI, 0.01);
  for (int c : {0, 2, 3, 4, 5}) {  // the others keep their calibrated poses exactly
    EXPECT_EQ(out.cameras[c].cam_from_world.rotation.coeffs(), calibrated.cameras[c].cam_from_world.rotation.coeffs());
    EXPECT_EQ(out.cameras[c].cam_from_world.translation, calibrated.cameras[c].cam_from_world.translation);
  }
}

}  // namespace
}  // namespace glint::live
