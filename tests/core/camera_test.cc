#include "core/camera.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace glint {
namespace {

// Typical IR-camera intrinsics, and a strongly distorted lens (PS3 Eye class, k1 ≈ -0.42).
std::vector<CameraIntrinsics> TestIntrinsics() {
  CameraIntrinsics mild;
  mild.width = 1280;
  mild.height = 1024;
  mild.fx = 1100.0;
  mild.fy = 1098.0;
  mild.cx = 639.5;
  mild.cy = 511.5;
  mild.dist = {-0.05, 0.02, 0.0005, -0.0003, -0.001};
  CameraIntrinsics strong = mild;
  strong.width = 640;
  strong.height = 480;
  strong.fx = 670.0;
  strong.fy = 668.0;
  strong.cx = 320.7;
  strong.cy = 241.3;
  strong.dist = {-0.42, 0.18, 0.001, 0.002, -0.03};
  CameraIntrinsics none = mild;
  none.dist = {0, 0, 0, 0, 0};
  return {mild, strong, none};
}

Camera MakeCamera(const CameraIntrinsics& intr, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 0.3);
  Camera cam;
  cam.name = "cam";
  cam.intrinsics = intr;
  cam.cam_from_world = Pose(QuaternionFromRotationVector(Eigen::Vector3d(n(rng), n(rng), n(rng))),
                            Eigen::Vector3d(n(rng), n(rng), 3.0 + n(rng)));
  return cam;
}

// A random world point that projects inside the image (within `margin` of the centre region).
Eigen::Vector3d RandomVisiblePoint(const Camera& cam, std::mt19937& rng, double fraction = 0.9) {
  std::uniform_real_distribution<double> u(-0.5 * fraction, 0.5 * fraction);
  std::uniform_real_distribution<double> depth(1.0, 6.0);
  const auto& in = cam.intrinsics;
  const double x = u(rng) * in.width / in.fx, y = u(rng) * in.height / in.fy, z = depth(rng);
  return cam.cam_from_world.Inverse() * Eigen::Vector3d(x * z, y * z, z);
}

cv::Mat CameraMatrix(const CameraIntrinsics& in) {
  return (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
}

cv::Mat DistCoeffs(const CameraIntrinsics& in) {
  return (cv::Mat_<double>(1, 5) << in.dist[0], in.dist[1], in.dist[2], in.dist[3], in.dist[4]);
}

TEST(Camera, ProjectAgreesWithOpenCvProjectPoints) {
  std::mt19937 rng(10);
  for (const auto& intr : TestIntrinsics()) {
    const Camera cam = MakeCamera(intr, rng);
    std::vector<cv::Point3d> object;
    std::vector<Eigen::Vector2d> ours;
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d p = RandomVisiblePoint(cam, rng);
      Eigen::Vector2d px;
      ASSERT_TRUE(Project(cam, p, &px));
      object.emplace_back(p.x(), p.y(), p.z());
      ours.push_back(px);
    }
    const Eigen::Vector3d rvec = RotationVectorFromQuaternion(cam.cam_from_world.rotation);
    const Eigen::Vector3d& t = cam.cam_from_world.translation;
    std::vector<cv::Point2d> theirs;
    cv::projectPoints(object,
                      cv::Vec3d(rvec.x(), rvec.y(), rvec.z()),
                      cv::Vec3d(t.x(), t.y(), t.z()),
                      CameraMatrix(intr),
                      DistCoeffs(intr),
                      theirs);
    for (size_t i = 0; i < ours.size(); ++i) {
      EXPECT_NEAR(ours[i].x(), theirs[i].x, 1e-9);
      EXPECT_NEAR(ours[i].y(), theirs[i].y, 1e-9);
    }
  }
}

TEST(Camera, PointBehindCameraIsNotProjected) {
  Camera cam;
  cam.intrinsics = TestIntrinsics()[0];
  Eigen::Vector2d px(-7, -7);
  EXPECT_FALSE(Project(cam, Eigen::Vector3d(0.1, 0.2, -1.0), &px));
  EXPECT_FALSE(Project(cam, Eigen::Vector3d(0.1, 0.2, 0.0), &px));
  EXPECT_EQ(px, Eigen::Vector2d(-7, -7));
}

TEST(Camera, UndistortAgreesWithOpenCvUndistortPoints) {
  std::mt19937 rng(11);
  for (const auto& intr : TestIntrinsics()) {
    std::uniform_real_distribution<double> ux(0.0, intr.width - 1.0), uy(0.0, intr.height - 1.0);
    std::vector<cv::Point2d> pixels;
    for (int i = 0; i < 500; ++i) pixels.emplace_back(ux(rng), uy(rng));
    // OpenCV iterates a fixed point a set number of times; ask it to converge fully.
    std::vector<cv::Point2d> theirs;
    cv::undistortPoints(pixels,
                        theirs,
                        CameraMatrix(intr),
                        DistCoeffs(intr),
                        cv::noArray(),
                        CameraMatrix(intr),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-16));
    for (size_t i = 0; i < pixels.size(); ++i) {
      const auto ours = UndistortPixel(intr, Eigen::Vector2d(pixels[i].x, pixels[i].y));
      ASSERT_TRUE(ours.has_value());
      EXPECT_NEAR(ours->x(), theirs[i].x, 1e-9);
      EXPECT_NEAR(ours->y(), theirs[i].y, 1e-9);
    }
  }
}

TEST(Camera, UnprojectInvertsProject) {
  std::mt19937 rng(12);
  for (const auto& intr : TestIntrinsics()) {
    const Camera cam = MakeCamera(intr, rng);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d p = RandomVisiblePoint(cam, rng, 1.0);
      Eigen::Vector2d px;
      ASSERT_TRUE(Project(cam, p, &px));
      const auto xy = UndistortToNormalized(intr, px);
      ASSERT_TRUE(xy.has_value());
      // Reprojecting the recovered ray lands on the same pixel to 1e-9 px.
      EXPECT_LT((DistortNormalized(intr, *xy) - px).norm(), 1e-9);
      const auto ray = UnprojectToWorldRay(cam, px);
      ASSERT_TRUE(ray.has_value());
      const Eigen::Vector3d expected = (p - cam.CentreInWorld()).normalized();
      EXPECT_LT((*ray - expected).norm(), 1e-10);
    }
  }
}

TEST(Camera, UndistortOfUnreachablePixelFailsCleanly) {
  // Strong barrel distortion turns over beyond some radius: far outside the image no ray maps there.
  CameraIntrinsics intr = TestIntrinsics()[1];
  const auto xy = UndistortToNormalized(intr, Eigen::Vector2d(1e6, -1e6));
  if (xy) {
    EXPECT_TRUE(xy->allFinite());
  }
}

// Central finite differences of Project.
template <int N, typename Perturb>
Eigen::Matrix<double, 2, N> NumericJacobian(Perturb perturbed_projection, double h) {
  Eigen::Matrix<double, 2, N> J;
  for (int k = 0; k < N; ++k) J.col(k) = (perturbed_projection(k, h) - perturbed_projection(k, -h)) / (2 * h);
  return J;
}

TEST(Camera, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(13);
  for (const auto& intr : TestIntrinsics()) {
    const Camera cam = MakeCamera(intr, rng);
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d p = RandomVisiblePoint(cam, rng);
      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, 3> J_point;
      Eigen::Matrix<double, 2, 6> J_pose;
      Eigen::Matrix<double, 2, 9> J_intr;
      ASSERT_TRUE(Project(cam, p, &px, &J_point, &J_pose, &J_intr));

      const auto by_point = [&](int k, double h) {
        Eigen::Vector3d q = p;
        q[k] += h;
        Eigen::Vector2d out;
        EXPECT_TRUE(Project(cam, q, &out));
        return out;
      };
      const auto by_pose = [&](int k, double h) {
        Camera c = cam;
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        d[k] = h;
        c.cam_from_world.rotation = QuaternionFromRotationVector(d.head<3>()) * cam.cam_from_world.rotation;
        c.cam_from_world.translation += d.tail<3>();
        Eigen::Vector2d out;
        EXPECT_TRUE(Project(c, p, &out));
        return out;
      };
      const auto by_intr = [&](int k, double h) {
        Camera c = cam;
        Eigen::Matrix<double, 9, 1> params = intr.Params();
        params[k] += h;
        c.intrinsics = CameraIntrinsics::FromParams(intr.width, intr.height, params);
        Eigen::Vector2d out;
        EXPECT_TRUE(Project(c, p, &out));
        return out;
      };
      const Eigen::Matrix<double, 2, 3> N_point = NumericJacobian<3>(by_point, 1e-6);
      const Eigen::Matrix<double, 2, 6> N_pose = NumericJacobian<6>(by_pose, 1e-7);
      const Eigen::Matrix<double, 2, 9> N_intr = NumericJacobian<9>(by_intr, 1e-7);
      EXPECT_LT((J_point - N_point).norm(), 1e-5 * (1.0 + N_point.norm()));
      EXPECT_LT((J_pose - N_pose).norm(), 1e-5 * (1.0 + N_pose.norm()));
      EXPECT_LT((J_intr - N_intr).norm(), 1e-5 * (1.0 + N_intr.norm()));
    }
  }
}

TEST(Camera, DistortJacobianMatchesFiniteDifferences) {
  const CameraIntrinsics intr = TestIntrinsics()[1];
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d xy(u(rng), u(rng));
    Eigen::Matrix2d J;
    DistortNormalized(intr, xy, &J);
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      d[k] = 1e-7;
      const Eigen::Vector2d num = (DistortNormalized(intr, xy + d) - DistortNormalized(intr, xy - d)) / 2e-7;
      EXPECT_LT((J.col(k) - num).norm(), 1e-4);
    }
  }
}

TEST(Camera, ParamsRoundTrip) {
  const CameraIntrinsics intr = TestIntrinsics()[0];
  const CameraIntrinsics back = CameraIntrinsics::FromParams(intr.width, intr.height, intr.Params());
  EXPECT_EQ(back.Params(), intr.Params());
  EXPECT_TRUE(intr.HasDistortion());
  EXPECT_FALSE(TestIntrinsics()[2].HasDistortion());
}

}  // namespace
}  // namespace glint
