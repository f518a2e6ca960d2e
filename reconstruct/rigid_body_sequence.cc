#include "reconstruct/rigid_body_sequence.h"

#include <cstdio>
#include <fstream>

#include "core/error.h"

namespace glint::reconstruct {

RigidBodyDefinition DefineRigidBodyFromTrajectories(const std::string& name,
                                                    const Trajectories& trajectories,
                                                    const std::vector<std::string>& labels,
                                                    int frame) {
  if (labels.size() < 3)
    throw Error("rigid body \"" + name + "\": give at least 3 markers (got " + std::to_string(labels.size()) + ")");
  std::vector<int> columns;
  for (const std::string& label : labels) {
    const int m = trajectories.FindMarker(label);
    if (m < 0) throw Error("rigid body \"" + name + "\": the trajectories have no marker \"" + label + "\"");
    columns.push_back(m);
  }
  auto all_valid = [&](int f) {
    for (int m : columns)
      if (!trajectories.Valid(f, m)) return false;
    return true;
  };
  const int first = trajectories.FirstFrame();
  int f = -1;
  if (frame < 0) {
    for (int k = 0; k < trajectories.NumFrames() && f < 0; ++k)
      if (all_valid(k)) f = k;
    if (f < 0) throw Error("rigid body \"" + name + "\": no frame has all of its markers");
  } else {
    f = frame - first;
    if (f < 0 || f >= trajectories.NumFrames())
      throw Error("rigid body \"" + name + "\": frame " + std::to_string(frame) + " is outside the file (frames " +
                  std::to_string(first) + " to " + std::to_string(first + trajectories.NumFrames() - 1) + ")");
    for (size_t i = 0; i < columns.size(); ++i)
      if (!trajectories.Valid(f, columns[i]))
        throw Error("rigid body \"" + name + "\": marker \"" + labels[i] + "\" is missing in frame " +
                    std::to_string(frame));
  }
  std::vector<Eigen::Vector3d> points;
  for (int m : columns) points.push_back(trajectories.At(f, m).position);
  return DefineRigidBody(name, points);
}

std::vector<std::optional<RigidBodyPose>> TrackRigidBodySequence(const RigidBodyOptions& options,
                                                                 const RigidBodyDefinition& body,
                                                                 const Trajectories& trajectories) {
  std::vector<std::optional<RigidBodyPose>> poses(trajectories.NumFrames());
  std::optional<Pose> previous;
  std::vector<Eigen::Vector3d> points;
  for (int f = 0; f < trajectories.NumFrames(); ++f) {
    points.clear();
    for (int m = 0; m < trajectories.NumMarkers(); ++m)
      if (trajectories.Valid(f, m)) points.push_back(trajectories.At(f, m).position);
    poses[f] = TrackRigidBody(options, body, points, previous);
    // Lost: search everywhere again next frame.
    previous = poses[f] ? std::optional<Pose>(poses[f]->world_from_body) : std::nullopt;
  }
  return poses;
}

void WriteRigidBodyPoses(const std::string& path,
                         const Trajectories& trajectories,
                         const std::vector<std::optional<RigidBodyPose>>& poses) {
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot write the rigid-body poses");
  out << "frame,time_s,qw,qx,qy,qz,x_mm,y_mm,z_mm,rms_mm,markers\n";
  const double rate = trajectories.Rate() > 0.0 ? trajectories.Rate() : 1.0;
  char line[256];
  for (size_t f = 0; f < poses.size(); ++f) {
    const int frame = trajectories.FirstFrame() + static_cast<int>(f);
    const double t = static_cast<double>(f) / rate;
    if (!poses[f]) {
      std::snprintf(line, sizeof(line), "%d,%.6f,,,,,,,,,0\n", frame, t);
    } else {
      Eigen::Quaterniond q = poses[f]->world_from_body.rotation.normalized();
      if (q.w() < 0.0) q.coeffs() = -q.coeffs();
      const Eigen::Vector3d x = 1000.0 * poses[f]->world_from_body.translation;
      std::snprintf(line,
                    sizeof(line),
                    "%d,%.6f,%.9f,%.9f,%.9f,%.9f,%.4f,%.4f,%.4f,%.4f,%d\n",
                    frame,
                    t,
                    q.w(),
                    q.x(),
                    q.y(),
                    q.z(),
                    x.x(),
                    x.y(),
                    x.z(),
                    1000.0 * poses[f]->rms,
                    poses[f]->num_matched);
    }
    out << line;
  }
  if (!out) throw Error(path + ": cannot write the rigid-body poses");
}

}  // namespace glint::reconstruct
