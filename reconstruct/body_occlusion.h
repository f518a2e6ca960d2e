#pragma once
// Self-occlusion of a marker-set body, for synthetic benchmarks: which markers a camera cannot see
// because the body is in the way. The body is modelled from the motion's own markers in each frame
// (Vicon Plug-in Gait names, as in the CMU and HDM05 full-body sets; a "Subject:" prefix is ignored):
//
//  - the torso: a capsule from the pelvis centre (mean of LFWT, RFWT, LBWT, RBWT) to the top of the
//    thorax (mean of C7 and CLAV), whose radius is torso_radius_scale times the median distance of
//    the torso markers (pelvis, C7, T10, CLAV, STRN, RBAC) from that axis: the markers lie on the
//    skin, just outside the occluding volume;
//  - the head: a sphere at the mean of LFHD, RFHD, LBHD, RBHD, radius head_radius_scale times their
//    mean distance from it;
//  - limbs: capsules between markers with fixed radii: upper arm (SHO-ELB), forearm (ELB-wrist, the
//    wrist being the mean of WRA and WRB), hand (wrist-FIN), thigh (hip, the mean of FWT and BWT,
//    to KNE), shank (KNE-ANK), foot (HEE-TOE), for both sides.
//
// A marker is hidden from a camera when the segment from the camera centre to the marker passes
// within a capsule's radius of its axis (or through the head sphere). A marker inside an occluder
// (the end markers of a limb capsule lie on its axis) is not hidden by that occluder: markers sit on
// the surface. Segments missing a marker in a frame are left out of that frame. Metres.
//
// Closest points of two segments: C. Ericson, Real-Time Collision Detection, 2005, section 5.1.9.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace glint::reconstruct {

struct BodyOcclusionOptions {
  double torso_radius_scale = 0.8;  // torso capsule radius / median torso-marker distance from its axis
  double head_radius_scale = 0.8;   // head sphere radius / mean head-marker distance from its centre
  double upper_arm_radius = 0.045;  // m
  double forearm_radius = 0.035;
  double hand_radius = 0.025;
  double thigh_radius = 0.065;
  double shank_radius = 0.045;
  double foot_radius = 0.035;

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// A capsule: the points within `radius` of the segment a-b (a sphere when a = b). Metres.
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

// The squared distance between segments p0-p1 and q0-q1.
double SegmentSegmentDistanceSquared(const Eigen::Vector3d& p0,
                                     const Eigen::Vector3d& p1,
                                     const Eigen::Vector3d& q0,
                                     const Eigen::Vector3d& q1);

class BodyOcclusion {
 public:
  // `labels`: the motion's marker names. Throws glint::Error for bad options.
  BodyOcclusion(const BodyOcclusionOptions& options, const std::vector<std::string>& labels);

  // The number of body parts the labels allow (0: no known marker names).
  int NumParts() const { return static_cast<int>(parts_.size()); }

  // The occluders of one frame (markers: nullopt where missing).
  std::vector<Capsule> Occluders(const std::vector<std::optional<Eigen::Vector3d>>& markers) const;

  // True if marker `marker` (at markers[marker]) is hidden from `camera_centre` by `occluders`.
  static bool Hidden(const std::vector<Capsule>& occluders,
                     const Eigen::Vector3d& camera_centre,
                     const Eigen::Vector3d& marker);

 private:
  enum class Kind { kTorso, kHead, kLimb };
  struct Part {
    Kind kind;
    std::vector<int> a, b;     // markers averaged into each end (head: a only)
    std::vector<int> surface;  // torso: the markers whose distances set the radius
    double radius = 0.0;       // limbs
  };
  BodyOcclusionOptions options_;
  std::vector<Part> parts_;
};

}  // namespace glint::reconstruct
