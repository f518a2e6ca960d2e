#include "reconstruct/rigid_body_sequence.h"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

const std::vector<Vector3d> kPattern = {Vector3d(0, 0, 0),
                                        Vector3d(0.08, 0, 0),
                                        Vector3d(0, 0.11, 0),
                                        Vector3d(0.05, 0.06, 0.04),
                                        Vector3d(-0.04, 0.03, 0.07)};

Pose TruePose(int f) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.03 * f, Vector3d(0.2, 0.5, 1.0).normalized()));
  return Pose(q, Vector3d(0.5 * std::sin(0.02 * f), 0.004 * f, 1.0 + 0.1 * std::cos(0.05 * f)));
}

// The body's 5 markers (B0..B4, 0.2 mm noise; B2 missing in frames 30..39) and 8 strays (S0..S7).
Trajectories Scene(int frames) {
  std::vector<std::string> labels = {"B0", "B1", "B2", "B3", "B4"};
  for (int k = 0; k < 8; ++k) labels.push_back("S" + std::to_string(k));
  Trajectories t(labels, frames, 120.0);
  t.SetFirstFrame(1);
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0.0, 0.0002);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vector3d> strays;
  for (int k = 0; k < 8; ++k) strays.emplace_back(u(rng), u(rng), 1.0 + 0.5 * u(rng));
  for (int f = 0; f < frames; ++f) {
    for (int i = 0; i < 5; ++i) {
      if (i == 2 && f >= 30 && f < 40) continue;
      Sample& s = t.At(f, i);
      s.position = TruePose(f) * kPattern[i] + Vector3d(noise(rng), noise(rng), noise(rng));
      s.provenance = Provenance::kMeasured;
    }
    for (int k = 0; k < 8; ++k) {
      Sample& s = t.At(f, 5 + k);
      s.position = strays[k] + 0.002 * f * Vector3d(1, 0, 0);
      s.provenance = Provenance::kMeasured;
    }
  }
  return t;
}

TEST(RigidBodySequence, DefinedFromASelectionAndTrackedInEveryFrame) {
  const Trajectories t = Scene(100);
  const RigidBodyDefinition body = DefineRigidBodyFromTrajectories("tree", t, {"B0", "B1", "B2", "B3", "B4"}, 11);
  ASSERT_EQ(body.markers_in_body.size(), 5u);
  const auto poses = TrackRigidBodySequence(RigidBodyOptions(), body, t);
  ASSERT_EQ(poses.size(), 100u);
  for (int f = 0; f < 100; ++f) {
    ASSERT_TRUE(poses[f].has_value()) << "frame " << f;
    EXPECT_EQ(poses[f]->num_matched, f >= 30 && f < 40 ? 4 : 5) << "frame " << f;
    EXPECT_LT(poses[f]->rms, 0.001);  // 0.2 mm noise in the definition and in the frame
    // The placed markers lie on the true ones, the missing one included.
    for (int i = 0; i < 5; ++i)
      EXPECT_LT((poses[f]->world_from_body * body.markers_in_body[i] - TruePose(f) * kPattern[i]).norm(), 0.0015)
          << "frame " << f << " marker " << i;
  }
  // The body frame is world-parallel at the definition frame (file frame 11 = index 10).
  EXPECT_LT(Eigen::AngleAxisd(poses[10]->world_from_body.rotation).angle(), 0.01);
}

TEST(RigidBodySequence, PoseFileHasOneRowPerFrame) {
  Trajectories t = Scene(20);
  const RigidBodyDefinition body = DefineRigidBodyFromTrajectories("tree", t, {"B0", "B1", "B3"});
  // Frames 5..7 without the body at all.
  for (int f = 5; f < 8; ++f)
    for (int i = 0; i < 5; ++i) t.At(f, i).provenance = Provenance::kMissing;
  const auto poses = TrackRigidBodySequence(RigidBodyOptions(), body, t);
  const std::string path = (std::filesystem::temp_directory_path() / "glint_rigid_body_poses.csv").string();
  WriteRigidBodyPoses(path, t, poses);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,time_s,qw,qx,qy,qz,x_mm,y_mm,z_mm,rms_mm,markers");
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string field; std::getline(ss, field, ',');) fields.push_back(field);
    if (line.back() == ',') fields.emplace_back();
    ASSERT_EQ(fields.size(), 11u) << line;
    EXPECT_EQ(std::stoi(fields[0]), rows + 1);
    EXPECT_NEAR(std::stod(fields[1]), rows / 120.0, 1e-6);
    if (rows >= 5 && rows < 8) {
      EXPECT_TRUE(fields[2].empty()) << line;
      EXPECT_EQ(fields[10], "0");
    } else {
      EXPECT_GE(std::stod(fields[2]), 0.0);  // qw >= 0
      EXPECT_EQ(fields[10], "3");
      // The body origin (the centroid of B0, B1, B3) in millimetres.
      const Vector3d c = (t.At(rows, 0).position + t.At(rows, 1).position + t.At(rows, 3).position) / 3.0;
      EXPECT_NEAR(std::stod(fields[6]), 1000.0 * c.x(), 0.5);
      EXPECT_NEAR(std::stod(fields[8]), 1000.0 * c.z(), 0.5);
    }
    ++rows;
  }
  EXPECT_EQ(rows, 20);
  std::filesystem::remove(path);
}

TEST(RigidBodySequence, BadSelectionsAreClearErrors) {
  const Trajectories t = Scene(50);
  auto message = [&](const std::vector<std::string>& labels, int frame) {
    try {
      DefineRigidBodyFromTrajectories("tree", t, labels, frame);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({"B0", "B1", "X9"}, -1).find("\"X9\""), std::string::npos);
  EXPECT_NE(message({"B0", "B1"}, -1).find("at least 3"), std::string::npos);
  EXPECT_NE(message({"B0", "B1", "B3"}, 51).find("outside"), std::string::npos);
  EXPECT_NE(message({"B0", "B1", "B2"}, 35).find("\"B2\" is missing in frame 35"), std::string::npos);
  // Without a frame: the first frame with every marker.
  EXPECT_TRUE(message({"B0", "B1", "B2"}, -1).empty());
}

}  // namespace
}  // namespace glint::reconstruct
