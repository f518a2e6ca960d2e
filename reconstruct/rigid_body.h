#pragma once
// Rigid bodies: a named pattern of 3 or more markers fixed to one object, tracked in 6 DoF.
//
// Matching (per frame, among the reconstructed points): the body's inter-marker distances are its
// signature. For each pair of body markers (a, b) and each pair of points whose distance matches
// |a - b| within distance_tolerance, every other body marker m takes the point whose distances to
// the two points match |m - a| and |m - b|; with 3 or more such correspondences the pose is solved
// by Kabsch, all body markers are then re-matched to the nearest point within the tolerance and the
// pose solved again. The match explaining the most markers (then the smallest RMS) wins. A missing
// marker or a stray point near the body does not stop it: the pattern is found from the other pairs.
//
// Kabsch/Umeyama: W. Kabsch, Acta Cryst. A32, 1976; S. Umeyama, "Least-squares estimation of
// transformation parameters between two point patterns", IEEE TPAMI 13(4), 1991 (without scale,
// with the reflection correction).
//
// Body frame: origin at the markers' centroid at definition, axes parallel to the world axes then.
// Metres. File format (JSON): {"format": "glint-rigid-body", "version": 1, "units": "m",
//   "name": "wand", "markers": [[x, y, z], ...]} with the markers in the body frame.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"

namespace glint::reconstruct {

struct RigidBodyDefinition {
  std::string name;
  std::vector<Eigen::Vector3d> markers_in_body;  // metres, >= 3, not collinear
};

// A definition from markers selected in one frame (world, metres): the body frame is at their centroid
// with world-parallel axes. Throws glint::Error for fewer than 3 markers, coincident or collinear ones.
RigidBodyDefinition DefineRigidBody(const std::string& name, const std::vector<Eigen::Vector3d>& markers_in_world);

// JSON (format above). `source` names the file in errors. Throws glint::Error naming the field.
RigidBodyDefinition ParseRigidBody(const std::string& json_text, const std::string& source = "<rigid body>");
std::string SerializeRigidBody(const RigidBodyDefinition& body);
RigidBodyDefinition ReadRigidBody(const std::string& path);
void WriteRigidBody(const std::string& path, const RigidBodyDefinition& body);

// b_from_a minimising Σ w_i |R a_i + t - b_i|². False (an expected failure) with fewer than 3 pairs,
// non-positive weights in total, or (near-)collinear points. weights may be empty (all 1).
bool EstimateRigidTransform(const std::vector<Eigen::Vector3d>& a,
                            const std::vector<Eigen::Vector3d>& b,
                            const std::vector<double>& weights,
                            Pose* b_from_a);

struct RigidBodyOptions {
  double distance_tolerance = 0.004;  // m, how far a point may be from where the pattern says
  int min_markers = 3;                // markers a pose needs (>= 3)
  double max_rms = 0.002;             // m, largest RMS fit error of an accepted pose
  // With a previous pose: only points within the body's radius plus this of its previous centre.
  double search_radius = 0.3;  // m

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

struct RigidBodyPose {
  Pose world_from_body;
  std::vector<int> point_of_marker;  // index into the points for each body marker, -1 where missing
  int num_matched = 0;
  double rms = 0.0;  // m, RMS distance between the placed markers and their points
};

// The body's pose among `points` (world, metres), or nullopt if fewer than min_markers match.
// `previous` (optional) restricts the search to the neighbourhood of the last pose.
std::optional<RigidBodyPose> TrackRigidBody(const RigidBodyOptions& options,
                                            const RigidBodyDefinition& body,
                                            const std::vector<Eigen::Vector3d>& points,
                                            const std::optional<Pose>& previous = std::nullopt);

}  // namespace glint::reconstruct
