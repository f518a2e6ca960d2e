#include "studio/calibration_wizard.h"

#include <chrono>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibration/rig_comparison.h"
#include "calibration/wand_simulation.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"
#include "core/rig_covariance.h"

namespace glint::studio {
namespace {

using nlohmann::json;

// Collects the wizard's messages; waits for one that satisfies a predicate.
struct Messages {
  std::mutex mutex;
  json last;
  void Add(const std::string& m) {
    std::lock_guard<std::mutex> lock(mutex);
    last = json::parse(m);
  }
  template <typename Pred>
  json WaitFor(Pred pred, double seconds = 30.0) {
    for (auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
         std::chrono::steady_clock::now() < end;
         std::this_thread::sleep_for(std::chrono::milliseconds(10))) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!last.is_null() && pred(last)) return last;
    }
    std::lock_guard<std::mutex> lock(mutex);
    ADD_FAILURE() << "no such wizard message; the last: " << last.dump().substr(0, 400);
    return last;
  }
};

// Every camera's blobs of a simulated wand sequence through the tap, as the workers hand them over.
void TapAll(CalibrationWizard& wizard, const calibration::WandSequence& seq, size_t first, size_t last) {
  for (size_t k = first; k < last && k < seq.frames.size(); ++k)
    for (const CameraObservation& o : seq.frames[k].cameras) {
      capture::Frame f;
      f.camera = o.camera;
      f.frame_id = static_cast<int64_t>(k);
      f.device_timestamp = k / 60.0;
      wizard.Tap(f, o.blobs);
    }
}

TEST(CalibrationWizard, CoverageFillsInAndTheCalibrationMatchesTheTruth) {
  const Rig truth = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  calibration::WandSimulationOptions sim;
  sim.frames = 400;
  calibration::WandTruth markers;
  const calibration::WandSequence seq = calibration::SimulateWand(sim, truth, &markers);
  Messages messages;
  WizardOptions options;
  options.poll_s = 0.02;
  CalibrationWizard wizard(options, truth, [&messages](const std::string& m) { messages.Add(m); });
  EXPECT_FALSE(wizard.WandPath());             // nothing calibrated
  EXPECT_THROW(wizard.Calibrate(0.0), Error);  // no take
  EXPECT_THROW(wizard.Result(), Error);        // nothing calibrated
  TapAll(wizard, seq, 0, seq.frames.size());   // not recording: ignored
  wizard.RecordWand(calibration::GlintWand());
  TapAll(wizard, seq, 0, 40);
  const json early = messages.WaitFor([](const json& m) { return m["frames"] == 40; });
  for (const json& c : early["cameras"]) EXPECT_FALSE(c["enough"].get<bool>()) << c.dump();
  TapAll(wizard, seq, 40, seq.frames.size());
  const json full = messages.WaitFor([&](const json& m) { return m["frames"] == static_cast<int>(seq.frames.size()); });
  // The same figures as ExtractWandObservations + WandCoverage on the whole sequence (glint calibrate wand's).
  const auto obs = calibration::ExtractWandObservations(options.calibration.wand, seq, truth.NumCameras());
  const auto grids = calibration::WandCoverage(options.calibration.wand, truth, obs);
  for (int c = 0; c < truth.NumCameras(); ++c) {
    int n = 0;
    for (const auto& o : obs) n += o.camera == c ? 1 : 0;
    EXPECT_EQ(full["cameras"][c]["samples"].get<int>(), n);
    EXPECT_DOUBLE_EQ(full["cameras"][c]["coverage"].get<double>(), grids[c].Coverage());
    EXPECT_GT(full["cameras"][c]["samples"].get<int>(), early["cameras"][c]["samples"].get<int>());
    EXPECT_EQ(full["cameras"][c]["enough"].get<bool>(), n >= 150 && grids[c].Coverage() >= 0.25);
  }
  wizard.StopWand();
  EXPECT_THROW(wizard.StopWand(), Error);
  wizard.Calibrate(1.03 * truth.cameras[0].intrinsics.fx);
  EXPECT_THROW(wizard.Calibrate(0.0), Error);  // one at a time
  const json done = messages.WaitFor([](const json& m) { return m["phase"] == "idle" && !m["result"].is_null(); });
  EXPECT_EQ(done["error"], "");
  EXPECT_LT(done["result"]["rms_px"].get<double>(), 0.2);
  EXPECT_LT(std::abs(done["result"]["wand_check_mean_mm"].get<double>()), 0.5);
  const Rig rig = wizard.Result();
  ASSERT_EQ(rig.NumCameras(), truth.NumCameras());
  // Frame-free check: every camera-to-camera distance within 5 mm of the truth.
  for (int a = 0; a < rig.NumCameras(); ++a)
    for (int b = a + 1; b < rig.NumCameras(); ++b) {
      const double d = (rig.cameras[a].CentreInWorld() - rig.cameras[b].CentreInWorld()).norm();
      const double t = (truth.cameras[a].CentreInWorld() - truth.cameras[b].CentreInWorld()).norm();
      EXPECT_NEAR(d, t, 0.005) << a << "-" << b;
    }
  EXPECT_EQ(rig.cameras[0].extra.at("calibrated"), "true");
  EXPECT_EQ(rig.cameras[0].extra.at("scale"), "\"three-marker wand\"");
  // Where the wand was seen, in the frame of the rig to save: a row per frame set of the take, on the
  // true wand's path once that rig is aligned to the truth.
  const std::optional<Trajectories> path = wizard.WandPath();
  ASSERT_TRUE(path);
  ASSERT_EQ(path->NumFrames(), static_cast<int>(seq.frames.size()));
  const geometry::Similarity3 to_truth = calibration::CompareRigs(truth, rig, false).reference_from_estimate;
  int complete = 0;
  for (int f = 0; f < path->NumFrames(); ++f) {
    int in_row = 0;
    for (int m = 0; m < 3; ++m) {
      if (!path->Valid(f, m)) continue;
      ++in_row;
      EXPECT_LT((to_truth * path->At(f, m).position - markers[f][m]).norm(), 0.005) << f << " " << m;
    }
    complete += in_row == 3;
  }
  EXPECT_EQ(complete, done["result"]["wand_samples"].get<int>());
  // The calibration's own uncertainty and its corrected noise (issue 19) are in the rig it saves.
  for (const Camera& cam : rig.cameras) {
    EXPECT_TRUE(cam.extra.count(kWandNoiseKey)) << cam.name;
    EXPECT_TRUE(GetCalibrationCovariance(cam).has_value()) << cam.name;
  }
}

// A camera whose driver mirrors its picture ("mirrored": true): the tap hands over its blobs as it
// delivered them, and the take unmirrors them, so the wand calibration agrees with the truth.
TEST(CalibrationWizard, AMirroredCameraIsCalibratedFromItsUnmirroredBlobs) {
  Rig truth = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  truth.cameras[1].extra["mirrored"] = "true";
  calibration::WandSimulationOptions sim;
  sim.frames = 400;
  calibration::WandSequence seq = calibration::SimulateWand(sim, truth);
  const double w = truth.cameras[1].intrinsics.width;
  for (FrameSet& fs : seq.frames)
    for (Blob2D& b : fs.cameras[1].blobs.blobs) b.x = w - 1 - b.x;  // as that camera's driver delivers them
  Messages messages;
  WizardOptions options;
  options.poll_s = 0.02;
  CalibrationWizard wizard(options, truth, [&messages](const std::string& m) { messages.Add(m); });
  wizard.RecordWand(calibration::GlintWand());
  TapAll(wizard, seq, 0, seq.frames.size());
  messages.WaitFor([&](const json& m) { return m["frames"] == static_cast<int>(seq.frames.size()); });
  wizard.StopWand();
  wizard.Calibrate(1.03 * truth.cameras[0].intrinsics.fx);
  const json done =
      messages.WaitFor([](const json& m) { return m["phase"] == "idle" && !m["result"].is_null(); }, 60.0);
  EXPECT_LT(done["result"]["rms_px"].get<double>(), 0.2) << done.dump().substr(0, 400);
  const Rig rig = wizard.Result();
  for (int b = 0; b < rig.NumCameras(); ++b) {
    if (b == 1) continue;
    const double d = (rig.cameras[1].CentreInWorld() - rig.cameras[b].CentreInWorld()).norm();
    const double t = (truth.cameras[1].CentreInWorld() - truth.cameras[b].CentreInWorld()).norm();
    EXPECT_NEAR(d, t, 0.005) << "1-" << b;
  }
}

TEST(CalibrationWizard, AFailedCalibrationSaysWhyAndLeavesNothingToSave) {
  const Rig truth = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  calibration::WandSimulationOptions sim;
  sim.frames = 10;  // far too few samples
  const calibration::WandSequence seq = calibration::SimulateWand(sim, truth);
  Messages messages;
  WizardOptions options;
  options.poll_s = 0.02;
  CalibrationWizard wizard(options, truth, [&messages](const std::string& m) { messages.Add(m); });
  wizard.RecordWand(calibration::GlintWand());
  TapAll(wizard, seq, 0, seq.frames.size());
  messages.WaitFor([](const json& m) { return m["frames"] == 10; });
  wizard.Calibrate(0.0);
  const json failed = messages.WaitFor([](const json& m) { return m["phase"] == "idle" && m["error"] != ""; });
  EXPECT_NE(failed["error"].get<std::string>().find("calibration failed"), std::string::npos) << failed["error"];
  EXPECT_TRUE(failed["result"].is_null());
  EXPECT_THROW(wizard.Result(), Error);
}

TEST(CalibrationWizard, ABoardCalibrationNeedsATakeAndSaysWhyItFailed) {
  const Rig truth = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  Messages messages;
  WizardOptions options;
  options.poll_s = 0.02;
  CalibrationWizard wizard(options, truth, [&messages](const std::string& m) { messages.Add(m); });
  try {
    wizard.CalibrateBoard("charuco:5x7:0.15", false);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no board take to calibrate from"), std::string::npos) << e.what();
  }
  wizard.SetBoardTake("/nonexistent/take007");
  EXPECT_EQ(messages.WaitFor([](const json& m) { return m["board_take"] != ""; })["board_take"],
            "/nonexistent/take007");
  EXPECT_THROW(wizard.CalibrateBoard("charuco:5x7", false), Error);  // the spec is checked first
  wizard.CalibrateBoard("charuco:5x7:0.15", false);
  const json failed = messages.WaitFor([](const json& m) { return m["phase"] == "idle" && m["error"] != ""; });
  EXPECT_NE(failed["error"].get<std::string>().find("board calibration failed: "), std::string::npos)
      << failed["error"];
  EXPECT_NE(failed["error"].get<std::string>().find("/nonexistent/take007"), std::string::npos) << failed["error"];
  EXPECT_TRUE(failed["board_result"].is_null());
  EXPECT_EQ(failed["board"]["cameras"].size(), 4u);
  EXPECT_EQ(failed["board"]["spec"], "charuco:5x7:0.15");
  EXPECT_THROW(wizard.Result(), Error);
}

TEST(WizardOptions, CheckNamesTheField) {
  WizardOptions o;
  EXPECT_EQ(o.Check(), "");
  o.enough_coverage = 0.0;
  EXPECT_NE(o.Check().find("enough_coverage"), std::string::npos);
  o = WizardOptions();
  o.enough_samples = 1;
  EXPECT_NE(o.Check().find("enough_samples"), std::string::npos);
}

}  // namespace
}  // namespace glint::studio
