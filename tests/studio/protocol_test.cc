#include "studio/protocol.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace glint::studio {
namespace {

Rig TwoCameras() {
  Rig rig;
  for (const char* name : {"cam0", "cam1"}) {
    Camera c;
    c.name = name;
    c.intrinsics.width = 640;
    c.intrinsics.height = 480;
    rig.cameras.push_back(c);
  }
  return rig;
}

std::string Error(const std::string& text, int64_t review_frames = 10) {
  std::string error, id;
  EXPECT_FALSE(ParseControl(text, TwoCameras(), review_frames, &error, &id).has_value()) << text;
  return error;
}

TEST(ParseControl, SetThresholdOfOneCameraOrAll) {
  std::string error, id;
  auto r = ParseControl(R"({"type":"set_threshold","camera":"cam1","value":60,"id":7})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->kind, ControlRequest::Kind::kSetThreshold);
  EXPECT_EQ(r->camera, 1);
  EXPECT_EQ(r->value, 60);
  EXPECT_EQ(r->id_json, "7");
  r = ParseControl(R"({"type":"set_threshold","camera":"all","value":1})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->camera, -1);
}

TEST(ParseControl, ViewAndReviewFrame) {
  std::string error, id;
  auto r = ParseControl(R"({"type":"view","camera":null})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->camera, -1);
  r = ParseControl(R"({"type":"review_frame","frame":9})", TwoCameras(), 10, &error, &id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->frame, 9);
  r = ParseControl(R"({"type":"record","on":true})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, ControlRequest::Kind::kRecord);
  EXPECT_TRUE(r->on);
  EXPECT_NE(Error(R"({"type":"record","on":1})").find("on: expected true"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"record","on":true,"folder":"/tmp"})").find("field \"folder\": not expected"),
            std::string::npos);
}

TEST(ParseControl, RejectsMalformedMessagesNamingTheField) {
  EXPECT_EQ(Error("{oops"), "not valid JSON");
  EXPECT_EQ(Error("[1,2]"), "expected a JSON object {\"type\": ...}");
  EXPECT_NE(Error(R"({"camera":"cam0"})").find("type: missing"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"format_disk"})").find("type \"format_disk\": unknown"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam9","value":5})")
                .find("camera \"cam9\": no such camera; expected one of cam0, cam1"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":3,"value":5})").find("camera: expected a camera name"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam0","value":0})").find("value 0: out of range"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam0","value":70000})").find("out of range"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam0","value":1e30})").find("expected an integer"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam0","value":18446744073709551615})").find("out of range"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"set_threshold","camera":"cam0","value":5,"file":"/etc/passwd"})")
                .find("field \"file\": not expected"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"view","camera":"all"})").find("no such camera"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"review_frame","frame":10})").find("frame 10: out of range; expected 0..9"),
            std::string::npos);
  EXPECT_NE(Error(R"({"type":"review_frame","frame":1})", 0).find("no recorded footage"), std::string::npos);
  EXPECT_NE(Error(R"({"type":"view","camera":null,"id":{"a":1}})").find("id: expected"), std::string::npos);
}

TEST(PictureMessage, HeaderLengthJsonThenJpeg) {
  PictureHeader h;
  h.camera = 1;
  h.name = "cam1";
  h.frame = 42;
  h.width = 640;
  h.height = 480;
  h.scale = 0.5;
  BlobList blobs;
  Blob2D b;
  b.x = 10.25;
  b.y = 20.5;
  b.area = 12;
  b.flags = Blob2D::kSaturated;
  blobs.blobs.push_back(b);
  const std::vector<uint8_t> jpeg = {0xff, 0xd8, 0xff, 0xd9};
  const std::string m = PictureMessage(h, blobs, jpeg);
  const uint32_t n = static_cast<uint8_t>(m[0]) | static_cast<uint8_t>(m[1]) << 8 | static_cast<uint8_t>(m[2]) << 16 |
                     static_cast<uint32_t>(static_cast<uint8_t>(m[3])) << 24;
  ASSERT_EQ(m.size(), 4 + n + jpeg.size());
  const auto j = nlohmann::json::parse(m.substr(4, n));
  EXPECT_EQ(j["name"], "cam1");
  EXPECT_EQ(j["frame"], 42);
  EXPECT_EQ(j["blobs"][0][0], 10.25);
  EXPECT_EQ(j["blobs"][0][3], 1);
  EXPECT_EQ(static_cast<uint8_t>(m[4 + n]), 0xff);
}

TEST(MarkersJson, NeverHoldsNaN) {
  live::LiveFrame f;
  live::LiveMarker m;
  m.id = 3;
  m.position = Eigen::Vector3d(std::nan(""), 1.0, 2.0);
  m.predicted = true;
  f.markers.push_back(m);
  const auto j = nlohmann::json::parse(MarkersJson(f));
  EXPECT_EQ(j["markers"][0]["p"][0], 0.0);
  EXPECT_EQ(j["markers"][0]["prov"], "predicted");
  EXPECT_TRUE(j["markers"][0]["ell"].is_null());  // no covariance: no ellipsoid
}

// The 95 % ellipsoid's semi-axes: sqrt(7.815) σ along each principal axis of the covariance.
TEST(MarkersJson, CarriesThe95PercentEllipsoid) {
  live::LiveFrame f;
  live::LiveMarker m;
  m.position = Eigen::Vector3d(0.0, 1.0, 2.0);
  const Eigen::Vector3d sigma(0.002, 0.01, 0.05);
  m.covariance = PositionCovariance::From(sigma.cwiseProduct(sigma).asDiagonal());
  f.markers.push_back(m);
  const auto j = nlohmann::json::parse(MarkersJson(f));
  const auto& e = j["markers"][0]["ell"];
  ASSERT_EQ(e.size(), 9u);
  std::vector<double> lengths;
  for (int c = 0; c < 3; ++c)
    lengths.push_back(std::hypot(e[c].get<double>(), e[3 + c].get<double>(), e[6 + c].get<double>()));
  std::sort(lengths.begin(), lengths.end());
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(lengths[i], std::sqrt(7.8147) * sigma[i], 1e-5);
}

}  // namespace
}  // namespace glint::studio

namespace glint::studio {
namespace {

TEST(ParseControl, SetControlAndMask) {
  std::string error, id;
  auto r = ParseControl(
      R"({"type":"set_control","camera":"cam0","control":"gain","value":2.5})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->kind, ControlRequest::Kind::kSetControl);
  EXPECT_EQ(r->camera, 0);
  EXPECT_EQ(r->control, capture::CameraControl::kGain);
  EXPECT_EQ(r->number, 2.5);
  r = ParseControl(R"({"type":"mask","camera":"all","action":"learn","frames":12})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->kind, ControlRequest::Kind::kMask);
  EXPECT_EQ(r->camera, -1);
  EXPECT_TRUE(r->on);
  EXPECT_EQ(r->frame, 12);
  r = ParseControl(R"({"type":"mask","camera":"cam1","action":"clear"})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r) << error;
  EXPECT_FALSE(r->on);

  EXPECT_EQ(Error(R"({"type":"set_control","camera":"cam0","control":"zoom","value":1})"),
            "control: expected \"exposure\", \"gain\" or \"frame_rate\"");
  EXPECT_EQ(Error(R"({"type":"set_control","camera":"all","control":"gain","value":1})"),
            "camera \"all\": no such camera; expected one of cam0, cam1");
  EXPECT_EQ(Error(R"({"type":"set_control","camera":"cam0","control":"gain","value":-2})"),
            "value -2: out of range; expected 0.0..10000000.0");
  EXPECT_EQ(Error(R"({"type":"set_control","camera":"cam0","control":"gain","value":"9"})"),
            "value: expected a number in 0.0..10000000.0, found \"9\"");
  EXPECT_EQ(Error(R"({"type":"mask","camera":"cam0","action":"learn","frames":0})"),
            "frames 0: out of range; expected 1..600");
  EXPECT_EQ(Error(R"({"type":"mask","camera":"cam0"})"), "action: expected \"learn\" or \"clear\"");
}

TEST(ParseControl, WizardActionsAndTheirFields) {
  std::string error, id;
  auto r =
      ParseControl(R"({"type":"wizard","action":"record_wand","wand":"3:0.25,0.6"})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->kind, ControlRequest::Kind::kWizard);
  EXPECT_EQ(r->action, "record_wand");
  EXPECT_EQ(r->wand, "3:0.25,0.6");
  r = ParseControl(R"({"type":"wizard","action":"calibrate","focal":1100})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->number, 1100.0);
  r = ParseControl(R"({"type":"wizard","action":"calibrate"})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->number, 0.0);  // the rig's intrinsics
  r = ParseControl(R"({"type":"wizard","action":"lframe","frames":60})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->frame, 60);
  EXPECT_TRUE(ParseControl(R"({"type":"wizard","action":"save"})", TwoCameras(), 0, &error, &id).has_value());
  EXPECT_EQ(Error(R"({"type":"wizard","action":"fly"})"),
            "action: expected \"record_wand\", \"stop_wand\", \"calibrate\", \"calibrate_board\", \"lframe\" or "
            "\"save\"");
  r = ParseControl(R"({"type":"wizard","action":"calibrate_board","board":"charuco:5x7:0.15:0.75:DICT_4X4_50"})",
                   TwoCameras(),
                   0,
                   &error,
                   &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->board, "charuco:5x7:0.15:0.75:DICT_4X4_50");
  EXPECT_FALSE(r->on);
  r = ParseControl(R"({"type":"wizard","action":"calibrate_board","board":"chess:9x6:0.025","intrinsics":true})",
                   TwoCameras(),
                   0,
                   &error,
                   &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_TRUE(r->on);
  EXPECT_EQ(Error(R"({"type":"wizard","action":"calibrate_board"})").substr(0, 25), "board: expected the board");
  EXPECT_NE(Error(R"({"type":"wizard","action":"calibrate_board","board":"charuco:5x7"})").find("charuco"),
            std::string::npos);
  EXPECT_EQ(
      Error(R"({"type":"wizard","action":"calibrate_board","board":"chess:9x6:0.025","intrinsics":1})").substr(0, 22),
      "intrinsics: expected t");
  EXPECT_EQ(
      Error(R"({"type":"wizard","action":"calibrate_board","board":"chess:9x6:0.025","folder":"/etc"})").substr(0, 34),
      "field \"folder\": not expected here;");
  EXPECT_EQ(Error(R"({"type":"wizard","action":"calibrate","focal":0})"),
            "focal 0: out of range; expected 1.0..100000.0");
  EXPECT_EQ(Error(R"({"type":"wizard","action":"calibrate","focal":"big"})").substr(0, 29),
            "focal: expected a number in 1");
  EXPECT_NE(Error(R"({"type":"wizard","action":"record_wand","wand":"2:1"})").find("wand \"2:1\": expected"),
            std::string::npos);
  EXPECT_EQ(Error(R"({"type":"wizard","action":"record_wand","wand":7})").substr(0, 17), "wand: expected \"3");
  EXPECT_EQ(Error(R"({"type":"wizard","action":"lframe","frames":0})"), "frames 0: out of range; expected 1..10000");
  EXPECT_EQ(Error(R"({"type":"wizard","action":"save","path":"/etc/passwd"})").substr(0, 32),
            "field \"path\": not expected here;");
}

TEST(ParseControl, SaveRefinedRigTakesNoFields) {
  std::string error, id;
  const auto r = ParseControl(R"({"type": "save_refined_rig", "id": 4})", TwoCameras(), 0, &error, &id);
  ASSERT_TRUE(r.has_value()) << error;
  EXPECT_EQ(r->kind, ControlRequest::Kind::kSaveRefinedRig);
  EXPECT_EQ(r->id_json, "4");
  EXPECT_NE(Error(R"({"type": "save_refined_rig", "path": "/etc/passwd"})").find("field \"path\": not expected"),
            std::string::npos);
}

TEST(WatchJson, SaysWhichCameraMovedAndHowFar) {
  std::vector<reconstruct::CameraDriftState> watched(2);
  watched[0].status = reconstruct::DriftStatus::kOk;
  watched[0].excess_px = 0.0312;
  watched[1].status = reconstruct::DriftStatus::kDrifted;
  watched[1].excess_px = 1.85;
  watched[1].window_pairs = 147;
  const nlohmann::json moved = nlohmann::json::parse(WatchJson(TwoCameras(), watched));
  EXPECT_EQ(moved["type"], "watch");
  ASSERT_EQ(moved["cameras"].size(), 2u);
  EXPECT_EQ(moved["cameras"][0]["name"], "cam0");
  EXPECT_EQ(moved["cameras"][0]["state"], "ok");
  EXPECT_EQ(moved["cameras"][0]["left_out"], false);
  EXPECT_NEAR(moved["cameras"][0]["excess_px"].get<double>(), 0.031, 1e-9);
  EXPECT_EQ(moved["cameras"][1]["state"], "moved");
  EXPECT_EQ(moved["cameras"][1]["left_out"], true);
  EXPECT_EQ(moved["cameras"][1]["window_pairs"], 147);
  watched[1].confirming = true;
  watched[1].pose_pairs = 600;
  EXPECT_EQ(nlohmann::json::parse(WatchJson(TwoCameras(), watched))["cameras"][1]["state"], "confirming");
  watched[1] = reconstruct::CameraDriftState();
  watched[1].status = reconstruct::DriftStatus::kRecovered;
  watched[1].moved_mm = 0.0004;
  watched[1].turned_deg = 0.2013;
  const nlohmann::json back = nlohmann::json::parse(WatchJson(TwoCameras(), watched));
  EXPECT_EQ(back["cameras"][1]["state"], "re-estimated");
  EXPECT_EQ(back["cameras"][1]["left_out"], false);
  EXPECT_NEAR(back["cameras"][1]["turned_deg"].get<double>(), 0.2013, 1e-9);
  // Not watched (a rig of 2 cameras): no entries.
  EXPECT_TRUE(nlohmann::json::parse(WatchJson(TwoCameras(), {}))["cameras"].empty());
}

}  // namespace
}  // namespace glint::studio
