#include "studio/review.h"

#include <algorithm>
#include <sstream>

#include "capture/blobs/blob_detector.h"
#include "capture/image_io.h"
#include "core/error.h"
#include "predict/offline.h"
#include "reconstruct/pipeline.h"
#include "studio/picture_encoder.h"
#include "studio/protocol.h"

namespace glint::studio {

RecordingReview::RecordingReview(const ReviewOptions& options, const Rig& rig, const std::string& folder)
    : options_(options), rig_(rig), folder_(folder), index_(ReadRecordingIndex(folder)) {
  capture::CheckRigMatchesRecording(rig_, index_);
  int64_t first = -1, last = -1;
  for (const auto& cam : index_.cameras) {
    if (cam.frames.empty() || rig_.FindCamera(cam.name) < 0) continue;
    first = first < 0 ? cam.frames.front() : std::min(first, cam.frames.front());
    last = std::max(last, cam.frames.back());
  }
  if (first < 0) throw Error(folder + ": no frames of the rig's cameras");
  first_frame_ = first;
  num_frames_ = last - first + 1;
  thread_ = std::thread([this] { Reconstruct(); });
}

RecordingReview::~RecordingReview() {
  if (thread_.joinable()) thread_.join();
}

std::string RecordingReview::State() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

void RecordingReview::Reconstruct() {
  try {
    reconstruct::PipelineOptions po;
    po.blobs.threads = 1;  // leave the other core to the live replay
    Trajectories t = reconstruct::ReconstructRecording(po, rig_, folder_, nullptr);
    if (options_.fill != predict::FillMethod::kNone && t.NumFrames() > 0 && t.NumMarkers() > 0)
      t = predict::FillWithMethod(options_.fill, t);
    std::ostringstream os;
    os << "ready: " << t.NumMarkers() << " markers, " << t.Count(Provenance::kMeasured) << " measured / "
       << t.Count(Provenance::kPredicted) << " predicted / " << t.Count(Provenance::kFilled) << " filled samples";
    std::lock_guard<std::mutex> lock(mutex_);
    trajectories_ = std::move(t);
    state_ = os.str();
    ready_ = true;
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = std::string("failed: ") + e.what();
  }
}

std::vector<std::string> RecordingReview::Pictures(int64_t k, const std::vector<int>& thresholds, int full_view) const {
  std::vector<std::string> out;
  const int64_t frame_id = first_frame_ + k;
  for (int c = 0; c < rig_.NumCameras(); ++c) {
    const int i = index_.FindCamera(rig_.cameras[c].name);
    if (i < 0) continue;
    const auto& files = index_.cameras[i];
    if (!std::binary_search(files.frames.begin(), files.frames.end(), frame_id)) continue;
    const std::string path = FrameImagePath(folder_, files.name, frame_id, files.extension);
    capture::GrayImage image = capture::ReadGrayImage(path);
    capture::BlobDetectorOptions o;
    if (c < static_cast<int>(thresholds.size())) o.threshold = thresholds[c];
    capture::BlobDetector detector(o);
    capture::Frame frame;
    frame.camera = c;
    frame.frame_id = frame_id;
    BlobList blobs;
    if (image.bits == 16) {
      blobs = detector.Detect(image.image16.View());
      frame.bit_depth = 16;
      frame.image = std::move(image.image16);
    } else {
      blobs = detector.Detect(image.image8.View());
      frame.image = std::move(image.image8);
    }
    PictureHeader h;
    h.camera = c;
    h.name = rig_.cameras[c].name;
    h.frame = frame_id;
    h.width = frame.width();
    h.height = frame.height();
    h.review = true;
    const int width = c == full_view ? options_.full_width : options_.picture_width;
    const std::vector<uint8_t> jpeg = capture::EncodePicture(frame, width, options_.jpeg_quality, &h.scale);
    out.push_back(PictureMessage(h, blobs, jpeg));
  }
  return out;
}

std::string RecordingReview::Markers(int64_t k) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ReviewJson(trajectories_, static_cast<int>(k), first_frame_ + k);
}

}  // namespace glint::studio
