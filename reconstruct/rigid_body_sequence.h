#pragma once
// Rigid bodies over a whole sequence of labelled trajectories (reconstruct/rigid_body.h per frame):
// a definition from markers selected by label in one frame, the body's 6-DoF pose in every frame,
// and the pose file that `glint reconstruct --rigid-body` writes.
//
// Pose file (CSV, one row per frame, header first):
//   frame,time_s,qw,qx,qy,qz,x_mm,y_mm,z_mm,rms_mm,markers
// frame: the trajectory file's frame number (FirstFrame-based, as in the C3D written beside it);
// time_s: (frame - first frame) / rate; (qw, qx, qy, qz): the unit quaternion of world_from_body's
// rotation (scalar first, qw >= 0); (x, y, z): the body origin in the world, millimetres (as Vicon
// and Qualisys export positions); rms_mm: RMS distance between the placed body markers and the
// points they matched; markers: how many matched. Frames where the body is not found have the frame
// and time, empty pose fields and markers = 0.

#include <optional>
#include <string>
#include <vector>

#include "core/trajectories.h"
#include "reconstruct/rigid_body.h"

namespace glint::reconstruct {

// A definition from the markers `labels` (>= 3) of `trajectories` at file frame number `frame`
// (FirstFrame-based); frame < 0: the first frame where all of them are valid. The body frame is at
// their centroid with world-parallel axes (DefineRigidBody). Throws glint::Error naming an unknown
// label, a frame outside the file, or a marker missing in that frame.
RigidBodyDefinition DefineRigidBodyFromTrajectories(const std::string& name,
                                                    const Trajectories& trajectories,
                                                    const std::vector<std::string>& labels,
                                                    int frame = -1);

// The body's pose in every frame among that frame's valid samples (world, metres), each frame
// searched near the last pose found; nullopt where fewer than min_markers match.
std::vector<std::optional<RigidBodyPose>> TrackRigidBodySequence(const RigidBodyOptions& options,
                                                                 const RigidBodyDefinition& body,
                                                                 const Trajectories& trajectories);

// Writes the pose file (format above) for `trajectories`' frames. Throws glint::Error naming the
// file if it cannot be written.
void WriteRigidBodyPoses(const std::string& path,
                         const Trajectories& trajectories,
                         const std::vector<std::optional<RigidBodyPose>>& poses);

}  // namespace glint::reconstruct
