#pragma once
// C3D motion files (the biomechanics standard, c3d.org "The C3D File Format User Guide"): 3D point
// trajectories read into and written from Trajectories, in metres.
//
// Reading handles the Intel, DEC (VAX) and MIPS (SGI, big-endian) processor types, int16 and float
// point data with the POINT:SCALE factor, the residual word (negative = missing; high byte camera
// mask, low byte residual / |POINT:SCALE|), POINT:LABELS (+ LABELS2, LABELS3, ... beyond 255 points),
// RATE and UNITS (mm, cm, m), and the faults found in real files: no POINT group (everything then
// comes from the header), malformed label parameters, DATA_START of zero, parameters with negative
// (locked) ids, frame counts beyond 16 bits (POINT:FRAMES as int16, uint16 or float,
// POINT:LONG_FRAMES, TRIAL:ACTUAL_*_FIELD, else the file size), POINT:USED different from the header.
// A sample is missing when its residual word is negative, a coordinate is NaN or x = y = z = 0.
// Points listed as model outputs (POINT:ANGLES/FORCES/MOMENTS/POWERS) are left out. Analog data is
// skipped. Labels are trimmed; empty ones become "M012" (1-based point number), duplicates get "_2".
// Vicon's unlabelled trajectories ("*12") are kept unless C3dReadOptions says otherwise.
//
// Writing: Intel float, mm, POINT:SCALE = -0.1 × ceil(max |coordinate| mm / 3200) (so the residual
// byte has 0.1 mm steps in usual volumes), residuals and camera masks kept, missing samples with
// residual word -1 and coordinates 0. Where a sample's position covariance is known, the residual
// byte holds its RMS 3D uncertainty sqrt(trace Σ) (PositionCovariance::RmsError, mm) instead of
// the triangulation residual: the one number of a sample that says how far off it may be, for
// measured, predicted and filled samples alike (docs/accuracy.md). Predicted and filled samples stay valid C3D points
// (residual word >= 0, so other software sees them); their provenance is stored in POINT:GLINT_PROVENANCE (continued in
// GLINT_PROVENANCE2, 3, ... after 255 runs): int16 [6, n], one column per run of consecutive frames of one point with
// the same code:
//   point index (0-based), first frame index (low 16 bits, high 16 bits, 0-based from the first
//   frame), run length (low, high), code = provenance (bits 0-2, see Provenance) | 8 if the
//   residual is unknown (negative in memory) | method << 8.
// Samples that are plain measurements with a known residual are not listed. A written file reads
// back identical (Trajectories::operator==) when positions and residuals are representable (float
// mm, residual steps of |scale|) and rate is a float value.

#include <string>

#include "core/trajectories.h"

namespace glint {

struct C3dInfo {
  std::string processor;     // "intel", "dec" or "mips"
  bool float_data = false;   // false: int16 with POINT:SCALE
  double scale = 1.0;        // POINT:SCALE as stored (negative means float data)
  std::string units;         // POINT:UNITS as stored ("mm" when absent)
  int analog_per_frame = 0;  // analog values per 3D frame (header word 3)
  bool had_point_group = true;
  int points_in_file = 0;         // points per frame in the data section
  int model_outputs_skipped = 0;  // points left out as ANGLES/FORCES/MOMENTS/POWERS
  int unlabelled = 0;             // points whose label starts with '*' (kept or dropped, see options)
  int labels_repaired = 0;        // empty or duplicate labels renamed
  std::string warnings;           // faults that were worked around, one per line
};

struct C3dReadOptions {
  bool keep_unlabelled = true;  // keep points labelled "*N" (unlabelled trajectories)
};

// Throws glint::Error naming the file, the byte offset or parameter, and what was expected.
Trajectories ReadC3d(const std::string& path, C3dInfo* info = nullptr);
Trajectories ReadC3d(const C3dReadOptions& options, const std::string& path, C3dInfo* info = nullptr);
// The same from the bytes of a file in memory; `source` names it in error messages.
Trajectories ParseC3d(const C3dReadOptions& options,
                      const std::string& bytes,
                      const std::string& source,
                      C3dInfo* info = nullptr);

void WriteC3d(const std::string& path, const Trajectories& trajectories);
// The bytes WriteC3d writes.
std::string SerializeC3d(const Trajectories& trajectories);

}  // namespace glint
