#include "capture/mirrored_cameras.h"

#include "core/error.h"

namespace glint::capture {

std::vector<char> MirroredCameras(const Rig& rig) {
  std::vector<char> out(rig.cameras.size(), 0);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const auto it = rig.cameras[c].extra.find("mirrored");
    if (it == rig.cameras[c].extra.end() || it->second == "false") continue;
    if (it->second != "true")
      throw Error("rig camera \"" + rig.cameras[c].name + "\": \"mirrored\" is " + it->second +
                  "; expected true (its driver mirrors the picture horizontally) or false");
    out[c] = 1;
  }
  return out;
}

void UnmirrorBlobs(int width, BlobList* blobs) {
  for (Blob2D& b : blobs->blobs) b.x = static_cast<double>(width - 1) - b.x;
}

void UnmirrorBlobs(const Rig& rig, const std::vector<char>& mirrored, FrameSet* set) {
  for (CameraObservation& o : set->cameras)
    if (o.present && o.camera >= 0 && o.camera < static_cast<int>(mirrored.size()) && mirrored[o.camera])
      UnmirrorBlobs(rig.cameras[o.camera].intrinsics.width, &o.blobs);
}

}  // namespace glint::capture
