#pragma once
// Rendering a whole multi-camera sequence: per-camera frame timing (nominal rate, trigger phase
// offset, clock offset, seeded jitter), the markers interpolated to each camera's actual exposure
// instant, and the frames rendered on worker threads.
//
// Camera c's frame k is exposed at the true instant
//   t_exposure = k / rate_hz + phase_offset[c] + jitter * N(0, 1)        (seeded by RenderNoiseOptions)
// and its clock stamps it  t_clock = t_exposure + clock_offset[c].
// Time 0 is the first sample of the trajectories.

#include <cstdint>
#include <functional>
#include <vector>

#include "capture/synthetic/renderer.h"
#include "capture/synthetic/scenes.h"
#include "core/image.h"
#include "core/pose.h"
#include "core/rig.h"
#include "core/trajectories.h"

namespace glint::synthetic {

struct CameraTiming {
  double phase_offset = 0.0;  // s, this camera's exposures happen this much after the nominal instants
  double clock_offset = 0.0;  // s, this camera's clock reads true time + clock_offset
};

// A camera that moves during the take (someone bumps it): from its frame first_frame on, rig camera
// `camera` is rendered with cam_from_world instead of the rig's pose (intrinsics unchanged).
struct CameraBump {
  int camera = 0;
  int64_t first_frame = 0;
  Pose cam_from_world;
};

// `pose` (cam_from_world) turned by `degrees` about an axis through the camera's centre, the axis
// given in the camera's own frame (the centre stays where it is).
Pose TurnedAboutCentre(const Pose& cam_from_world, const Eigen::Vector3d& axis_in_camera, double degrees);

struct SequenceOptions {
  double rate_hz = 120.0;            // nominal frame rate of every camera
  int num_frames = 0;                // frames per camera; 0: as many as the trajectories last at rate_hz
  std::vector<CameraTiming> timing;  // one per rig camera, or empty for all zeros
  std::vector<CameraBump> bumps;     // cameras that move during the take (at most one bump per camera)
  int threads = 0;                   // worker threads; 0: the hardware's (at most 8)

  void Check(int num_cameras) const;  // throws glint::Error naming the field
};

// Frames per camera that `options` asks for with these trajectories.
int SequenceFrameCount(const SequenceOptions& options, const Trajectories& trajectories);

double ExposureTime(const SequenceOptions& options, const RenderNoiseOptions& noise, int camera, int64_t frame);
double ClockTime(const SequenceOptions& options, const RenderNoiseOptions& noise, int camera, int64_t frame);

// The trajectories at the nominal instants k / rate_hz, k = 0 .. num_frames - 1 (linear interpolation;
// missing where a neighbouring sample is missing).
Trajectories ResampleTrajectories(const Trajectories& trajectories, double rate_hz, int num_frames);

// Scripted occlusions given in frames at `from_rate` converted to frames at `to_rate` (the render
// frames whose nominal instants fall in the interval).
std::vector<ScriptedOcclusion> RescaleOcclusions(const std::vector<ScriptedOcclusion>& occlusions,
                                                 double from_rate,
                                                 double to_rate);

// The render truth options for a scene: its marker diameter and its scripted gaps (rescaled to the
// render rate) added to `base`.
RenderTruthOptions TruthForScene(const Scene& scene, double render_rate_hz, RenderTruthOptions base = {});

struct RenderedFrame {
  int camera = 0;
  int64_t frame = 0;
  double exposure_time = 0.0;  // s, true
  double clock_time = 0.0;     // s, as the camera's clock says
  const Image8* image = nullptr;
  const std::vector<MarkerTruth2D>* truth = nullptr;  // one per marker
};

// Called once per (camera, frame), from worker threads, in no particular order; must be thread-safe
// for distinct frames. May throw: rendering stops and the exception reaches the caller.
using FrameSink = std::function<void(const RenderedFrame&)>;
// Called on the calling thread with the number of finished frame instants (all cameras) so far.
using ProgressCallback = std::function<void(int frames_done, int frames_total)>;

// Renders every camera's frames 0 .. SequenceFrameCount - 1. Output depends only on the options and
// the seed, not on the number of threads.
void RenderSequence(const SequenceOptions& options,
                    const RenderTruthOptions& truth,
                    const RenderNoiseOptions& noise,
                    const Rig& rig,
                    const Trajectories& trajectories,
                    const FrameSink& sink,
                    const ProgressCallback& progress = nullptr);

}  // namespace glint::synthetic
