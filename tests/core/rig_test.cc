#include "core/rig.h"

#include <cstdio>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rig_covariance.h"
#include "tests/core/written_back.h"

namespace glint {
namespace {

const char* kDesignExample = R"({
  "format": "glint-rig", "version": 1, "units": "m",
  "cameras": [
    { "name": "cam0", "width": 1280, "height": 1024,
      "fx": 1100.0, "fy": 1100.0, "cx": 639.5, "cy": 511.5,
      "dist": [0.0, 0.0, 0.0, 0.0, 0.0],
      "R": [1,0,0, 0,1,0, 0,0,1], "t": [0.0, 0.0, 0.0] }
  ]
})";

Rig TwoCameraRig() {
  Rig rig;
  for (int i = 0; i < 2; ++i) {
    Camera cam;
    cam.name = "cam" + std::to_string(i);
    cam.intrinsics.width = 1280;
    cam.intrinsics.height = 1024;
    cam.intrinsics.fx = 1100.123456789012 + i;
    cam.intrinsics.fy = 1099.9876543210987;
    cam.intrinsics.cx = 639.5 + 0.1 * i;
    cam.intrinsics.cy = 511.25;
    cam.intrinsics.dist = {-0.0512345678901234, 0.0123, 1e-4, -2e-4, 1.0 / 3.0};
    cam.cam_from_world = LookAt(Eigen::Vector3d(2.0 * (i ? 1 : -1), 2.0, 2.5), Eigen::Vector3d(0, 0, 1));
    rig.cameras.push_back(cam);
  }
  rig.cameras[1].extra["serial"] = "\"GX-1234\"";
  rig.cameras[1].extra["time_offset"] = "0.00125";
  return rig;
}

void ExpectSameRig(const Rig& a, const Rig& b) {
  ASSERT_EQ(a.NumCameras(), b.NumCameras());
  for (int i = 0; i < a.NumCameras(); ++i) {
    const Camera &x = a.cameras[i], &y = b.cameras[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.intrinsics.width, y.intrinsics.width);
    EXPECT_EQ(x.intrinsics.height, y.intrinsics.height);
    EXPECT_EQ(x.intrinsics.Params(), y.intrinsics.Params());  // bit-exact
    EXPECT_EQ(x.cam_from_world.translation, y.cam_from_world.translation);
    EXPECT_LT((x.cam_from_world.RotationMatrix() - y.cam_from_world.RotationMatrix()).norm(), 1e-15);
  }
}

TEST(Rig, ReadsTheDesignDocumentExample) {
  const Rig rig = ParseRig(kDesignExample);
  ASSERT_EQ(rig.NumCameras(), 1);
  const Camera& cam = rig.cameras[0];
  EXPECT_EQ(cam.name, "cam0");
  EXPECT_EQ(cam.intrinsics.width, 1280);
  EXPECT_EQ(cam.intrinsics.cy, 511.5);
  EXPECT_EQ(rig.FindCamera("cam0"), 0);
  EXPECT_EQ(rig.FindCamera("nope"), -1);
}

TEST(Rig, SerializeParseRoundTripIsExact) {
  const Rig rig = TwoCameraRig();
  const std::string text = SerializeRig(rig);
  const Rig back = ParseRig(text);
  ExpectSameRig(rig, back);
  EXPECT_EQ(back.cameras[1].extra.at("serial"), "\"GX-1234\"");
  // Text round trip: writing what was read gives the same bytes.
  EXPECT_EQ(SerializeRig(back), text);
}

TEST(Rig, ExternalFileTextRoundTripKeepsRotationAsWritten) {
  // A rotation matrix written by another tool with its own rounding must come back as written.
  const std::string text =
      R"({"format":"glint-rig","version":1,"units":"m","cameras":[{"name":"a","width":640,"height":480,
    "fx":600,"fy":600,"cx":320,"cy":240,"dist":[0,0,0,0,0],
    "R":[0.36,0.48,-0.8,-0.8,0.6,0.0,0.48,0.64,0.6],"t":[0.1,0.2,3.0],"exposure_us":800}]})";
  const Rig rig = ParseRig(text);
  const Rig again = ParseRig(SerializeRig(rig));
  EXPECT_EQ(SerializeRig(again), SerializeRig(rig));
  EXPECT_NE(SerializeRig(rig).find("0.36"), std::string::npos);
  EXPECT_NE(SerializeRig(rig).find("\"exposure_us\": 800"), std::string::npos);
}

TEST(Rig, FileRoundTrip) {
  const std::string path = ::testing::TempDir() + "/glint_rig_test.json";
  const Rig rig = TwoCameraRig();
  WriteRig(path, rig);
  ExpectSameRig(rig, ReadRig(path));
  std::remove(path.c_str());
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseRig(text, "bad.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Rig, BadFilesNameTheFieldAndWhatWasExpected) {
  EXPECT_NE(ErrorOf("{not json").find("bad.json"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"format":"other","version":1,"cameras":[]})").find("format"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"format":"glint-rig","version":2,"cameras":[]})").find("version"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"format":"glint-rig","version":1,"units":"mm","cameras":[]})").find("units"),
            std::string::npos);
  std::string base = kDesignExample;
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    s.replace(s.find(from), from.size(), to);
    return ErrorOf(s);
  };
  const std::string no_fx = replaced("\"fx\": 1100.0,", "");
  EXPECT_NE(no_fx.find("cam0"), std::string::npos) << no_fx;
  EXPECT_NE(no_fx.find("fx"), std::string::npos) << no_fx;
  EXPECT_NE(replaced("[0.0, 0.0, 0.0, 0.0, 0.0]", "[0.0, 0.0]").find("dist"), std::string::npos);
  EXPECT_NE(replaced("[1,0,0, 0,1,0, 0,0,1]", "[2,0,0, 0,1,0, 0,0,1]").find("rotation"), std::string::npos);
  EXPECT_NE(replaced("\"width\": 1280", "\"width\": -3").find("width"), std::string::npos);
  EXPECT_NE(replaced("\"cx\": 639.5", "\"cx\": \"middle\"").find("cx"), std::string::npos);
  EXPECT_THROW(ReadRig("/nonexistent/rig.json"), Error);
}

// The optional calibration covariance (core/rig_covariance.h): read back identical, old rigs without
// it load, a malformed one is an error naming the camera and the field.
CalibrationCovariance SomeCovariance() {
  CalibrationCovariance cov;
  cov.intrinsics = {0, 1, 4, 5};  // fx, fy, k1, k2
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(10, 10) * 1e-3;
  cov.matrix = A * A.transpose() + 1e-9 * Eigen::MatrixXd::Identity(10, 10);
  cov.matrix(3, 3) += 1.0 / 3.0 * 1e-6;  // a number with a long decimal expansion
  return cov;
}

TEST(Rig, CalibrationCovarianceReadsBackIdentical) {
  Rig rig = TwoCameraRig();
  EXPECT_FALSE(GetCalibrationCovariance(rig.cameras[0]).has_value());  // a rig without it
  const CalibrationCovariance cov = SomeCovariance();
  SetCalibrationCovariance(cov, &rig.cameras[1]);
  const std::string text = SerializeRig(rig);
  EXPECT_NE(text.find("\"calibration_covariance\": {\"parameters\":[\"wx\""), std::string::npos) << text;
  const Rig back = ParseRig(text);
  const auto read = GetCalibrationCovariance(back.cameras[1]);
  ASSERT_TRUE(read.has_value());
  EXPECT_EQ(read->intrinsics, cov.intrinsics);
  const Eigen::MatrixXd symmetric = 0.5 * (cov.matrix + cov.matrix.transpose());
  EXPECT_EQ(read->matrix, symmetric);  // bit-exact
  EXPECT_FALSE(GetCalibrationCovariance(back.cameras[0]).has_value());
  EXPECT_EQ(SerializeRig(back), text);
  EXPECT_EQ(ParseRig(kDesignExample).NumCameras(), 1);  // old rigs still load
}

TEST(Rig, BadCalibrationCovarianceNamesTheCameraAndField) {
  const std::string base = kDesignExample;
  auto with = [&](const std::string& field) {
    std::string s = base;
    s.replace(
        s.find("\"t\": [0.0, 0.0, 0.0] }"), 22, "\"t\": [0.0, 0.0, 0.0], \"calibration_covariance\": " + field + " }");
    return ErrorOf(s);
  };
  const std::string six = R"(["wx","wy","wz","tx","ty","tz"])";
  std::string upper = "[";
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) upper += std::string(upper.size() > 1 ? "," : "") + (r == c ? "1e-6" : "0");
  upper += "]";
  EXPECT_EQ(with("{\"parameters\": " + six + ", \"upper\": " + upper + "}"), "");
  for (const std::string& bad : std::vector<std::string>{
           std::string("3"),
           "{\"parameters\": " + six + "}",
           std::string("{\"parameters\": [\"wx\"], \"upper\": [1]}"),
           R"({"parameters": ["wy","wx","wz","tx","ty","tz"], "upper": )" + upper + "}",
           "{\"parameters\": " + six + ", \"upper\": [1, 2]}",
           "{\"parameters\": " + six + ", \"upper\": " + std::string(upper).replace(1, 4, "-1.0") + "}"}) {
    const std::string error = with(bad);
    EXPECT_NE(error.find("cam0"), std::string::npos) << bad << ": " << error;
    EXPECT_NE(error.find("calibration_covariance"), std::string::npos) << bad << ": " << error;
  }
}

// The corrected wand noise (core/rig_covariance.h's kWandNoiseKey): a positive number, else an
// error naming the camera and the field.
TEST(Rig, BadWandNoiseNamesTheCameraAndField) {
  const std::string base = kDesignExample;
  auto with = [&](const std::string& value) {
    std::string s = base;
    s.replace(s.find("\"t\": [0.0, 0.0, 0.0] }"), 22, "\"t\": [0.0, 0.0, 0.0], \"wand_noise_px\": " + value + " }");
    return ErrorOf(s);
  };
  EXPECT_EQ(with("0.083"), "");
  for (const std::string bad : {"0", "-0.1", "\"small\"", "[0.1]"}) {
    const std::string error = with(bad);
    EXPECT_NE(error.find("cam0"), std::string::npos) << bad << ": " << error;
    EXPECT_NE(error.find("wand_noise_px"), std::string::npos) << bad << ": " << error;
  }
}

TEST(Rig, DuplicateCameraNamesAreRejected) {
  std::string two = kDesignExample;
  const size_t start = two.find("{ \"name\"");
  const size_t end = two.find("}", start) + 1;
  two.insert(end, ", " + two.substr(start, end - start));
  EXPECT_NE(ErrorOf(two).find("duplicate"), std::string::npos);
}

}  // namespace
}  // namespace glint

// --- The faults campaign's rig files (../shared/data/faults/README.md, issue 17).

namespace glint {
namespace {

std::string RigErrorOf(const std::string& path) {
  try {
    ReadRig(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RigFaults, EachIsAnErrorNamingTheFileAndField) {
  if (!testdata::Exists(testdata::FaultPath("README.md"))) GTEST_SKIP();
  const std::pair<const char*, const char*> cases[] = {{"rig_deep_extra_70000.json", "nest"},
                                                       {"rig_deep_extra_100000.json", "nest"},
                                                       {"rig_fx_1e400_literal.json", "JSON"},
                                                       {"rig_fx_1e308_all.json", "fx"},
                                                       {"rig_version_4294967297.json", "version"}};
  for (const auto& [name, field] : cases) {
    const std::string e = RigErrorOf(testdata::FaultPath(name));
    EXPECT_NE(e.find(name), std::string::npos) << name << ": " << e;
    EXPECT_NE(e.find(field), std::string::npos) << name << ": " << e;
  }
}

TEST(RigFaults, ByteOrderMarkIsSkipped) {
  const Rig rig = ParseRig(std::string("\xEF\xBB\xBF") + kDesignExample, "bom.json");
  EXPECT_EQ(rig.NumCameras(), 1);
}

TEST(RigFaults, NestingIsBoundedButBracketsInStringsDoNotCount) {
  std::string deep = kDesignExample;
  deep.insert(deep.find("\"name\""), "\"extra\": " + std::string(100, '[') + std::string(100, ']') + ", ");
  EXPECT_THROW(ParseRig(deep, "deep.json"), Error);
  std::string in_string = kDesignExample;
  in_string.insert(in_string.find("\"name\""), "\"note\": \"" + std::string(100, '[') + "\\\"\", ");
  const Rig rig = ParseRig(in_string, "string.json");
  EXPECT_EQ(rig.cameras[0].extra.count("note"), 1u);
}

}  // namespace
}  // namespace glint
