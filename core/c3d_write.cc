// C3D writer: Intel float, mm (see core/c3d.h for the layout and the provenance parameter).

#include <algorithm>
#include <cmath>

#include "core/c3d.h"
#include "core/c3d_internal.h"
#include "core/error.h"
#include "core/trajectory_io_internal.h"

namespace glint {
namespace {

using c3d_internal::kBlock;
using c3d_internal::kKey;
using c3d_internal::Writer;

constexpr int kMaxParamData = 32000;  // the next-entry offset is a signed 16-bit word

// One entry of the parameter section: a group (id < 0) or a parameter (id > 0).
struct Entry {
  int id = 0;
  std::string name;
  int type = 0;  // parameters: -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  std::string data;  // little-endian bytes
  std::string description;
};

std::string Int16Bytes(const std::vector<int>& values) {
  Writer w;
  for (int v : values) w.I16(static_cast<int16_t>(static_cast<uint16_t>(v & 0xffff)));
  return w.Bytes();
}

std::string FloatBytes(float f) {
  Writer w;
  w.F32(f);
  return w.Bytes();
}

Entry Group(int id, const std::string& name, const std::string& description) {
  Entry e;
  e.id = -id;
  e.name = name;
  e.description = description;
  return e;
}

Entry Int16Param(int group, const std::string& name, int value, const std::string& description) {
  Entry e;
  e.id = group;
  e.name = name;
  e.type = 2;
  e.data = Int16Bytes({value});
  e.description = description;
  return e;
}

Entry FloatParam(int group, const std::string& name, float value, const std::string& description) {
  Entry e;
  e.id = group;
  e.name = name;
  e.type = 4;
  e.data = FloatBytes(value);
  e.description = description;
  return e;
}

// A character parameter holding `strings`, padded with spaces to a common width.
Entry StringsParam(int group,
                   const std::string& name,
                   const std::vector<std::string>& strings,
                   bool one_dim,
                   const std::string& description) {
  Entry e;
  e.id = group;
  e.name = name;
  e.type = -1;
  size_t width = 1;
  for (const std::string& s : strings) width = std::max(width, s.size());
  if (one_dim) {
    e.dims = {static_cast<int>(width)};
  } else {
    e.dims = {static_cast<int>(width), static_cast<int>(strings.size())};
  }
  for (const std::string& s : strings) e.data += s + std::string(width - s.size(), ' ');
  e.description = description;
  return e;
}

// Splits strings over NAME, NAME2, NAME3, ...: at most 255 per parameter and 32000 bytes.
void AddStringParams(std::vector<Entry>* entries,
                     int group,
                     const std::string& name,
                     const std::vector<std::string>& strings,
                     const std::string& description) {
  size_t width = 1;
  for (const std::string& s : strings) width = std::max(width, s.size());
  for (size_t i = 0; i < strings.size(); ++i)
    if (strings[i].size() > c3d_internal::kMaxLabelLength)
      throw Error("C3D: POINT:" + name + " entry " + std::to_string(i + 1) + " (\"" + strings[i].substr(0, 40) +
                  "...\") is " + std::to_string(strings[i].size()) + " characters; at most 255 fit");
  const size_t per = std::min<size_t>(255, kMaxParamData / width);
  size_t k = 1;
  for (size_t i = 0; i < strings.size() || (i == 0 && k == 1); i += per, ++k) {
    const std::vector<std::string> part(
        strings.begin() + static_cast<std::ptrdiff_t>(i),
        strings.begin() + static_cast<std::ptrdiff_t>(std::min(strings.size(), i + per)));
    entries->push_back(StringsParam(group, k == 1 ? name : name + std::to_string(k), part, false, description));
    if (strings.empty()) break;
  }
}

void WriteEntry(Writer* w, const Entry& e, bool last) {
  if (e.name.empty() || e.name.size() > 127) GLINT_CHECK_MSG(false, "bad C3D parameter name " << e.name);
  w->I8(static_cast<int8_t>(e.name.size()));
  w->I8(static_cast<int8_t>(e.id));
  w->Bytes(e.name);
  const size_t desc = std::min<size_t>(e.description.size(), 255);
  size_t body = 0;
  if (e.id < 0) {
    body = 2 + 1 + desc;
  } else {
    body = 2 + 1 + 1 + e.dims.size() + e.data.size() + 1 + desc;
  }
  GLINT_CHECK(body < 32768);
  w->I16(last ? 0 : static_cast<int16_t>(body));
  if (e.id > 0) {
    w->I8(static_cast<int8_t>(e.type));
    w->U8(static_cast<uint8_t>(e.dims.size()));
    for (int d : e.dims) w->U8(static_cast<uint8_t>(d));
    w->Bytes(e.data);
  }
  w->U8(static_cast<uint8_t>(desc));
  w->Bytes(e.description.substr(0, desc));
}

// Runs of consecutive frames of one marker whose provenance cannot be told from the data alone.
std::vector<int> ProvenanceRuns(const Trajectories& t) {
  std::vector<int> runs;
  auto code_of = [](const Sample& s) -> int {
    if (!s.Valid()) return 0;
    const bool unknown_residual = s.residual < 0.0f;
    if (s.provenance == Provenance::kMeasured && !unknown_residual) return 0;
    return static_cast<int>(s.provenance) | (unknown_residual ? 8 : 0) | (s.method << 8);
  };
  for (int m = 0; m < t.NumMarkers(); ++m) {
    int f = 0;
    while (f < t.NumFrames()) {
      const int code = code_of(t.At(f, m));
      if (code == 0) {
        ++f;
        continue;
      }
      int end = f + 1;
      while (end < t.NumFrames() && code_of(t.At(end, m)) == code) ++end;
      const int len = end - f;
      runs.insert(runs.end(), {m, f & 0xffff, f >> 16, len & 0xffff, len >> 16, code});
      f = end;
    }
  }
  return runs;
}

bool Writable(const Sample& s) {
  return s.Valid() && std::isfinite(s.position.x()) && std::isfinite(s.position.y()) && std::isfinite(s.position.z());
}

// Float C3D holds coordinates up to FLT_MAX mm: beyond that a value would be written as inf.
void CheckFitsFloat(const Trajectories& t, double max_mm) {
  constexpr double kMaxMm = 1e38;  // FLT_MAX is 3.4e38; the scale computed from it must fit too
  if (max_mm <= kMaxMm) return;
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int m = 0; m < t.NumMarkers(); ++m) {
      const Sample& s = t.At(f, m);
      if (Writable(s) && s.position.cwiseAbs().maxCoeff() * 1000.0 > kMaxMm)
        throw Error("C3D: marker \"" + t.Label(m) + "\" frame " + std::to_string(f) + ": a coordinate of " +
                    io_internal::FormatShortest(s.position.cwiseAbs().maxCoeff() * 1000.0) +
                    " mm does not fit a C3D float (at most 1e38 mm)");
    }
}

}  // namespace

std::string SerializeC3d(const Trajectories& t) {
  const int num_markers = t.NumMarkers();
  const int num_frames = t.NumFrames();
  if (num_markers > 32767) throw Error("C3D: " + std::to_string(num_markers) + " markers; at most 32767 fit");
  io_internal::CheckRate(t.Rate(), "C3D", "the frame rate");
  const float rate = static_cast<float>(t.Rate());

  // Scale: 0.1 mm steps for the residual byte unless coordinates exceed what int16 × 0.1 holds.
  double max_mm = 0.0;
  for (int f = 0; f < num_frames; ++f)
    for (int m = 0; m < num_markers; ++m) {
      const Sample& s = t.At(f, m);
      if (Writable(s)) max_mm = std::max(max_mm, s.position.cwiseAbs().maxCoeff() * 1000.0);
    }
  CheckFitsFloat(t, max_mm);
  const float scale = static_cast<float>(-0.1 * std::max(1.0, std::ceil(max_mm / 3200.0)));
  const double abs_scale = std::fabs(static_cast<double>(scale));

  const int first_frame = std::clamp(t.FirstFrame(), 1, 65535);
  const int64_t last_frame64 = static_cast<int64_t>(first_frame) + num_frames - 1;
  // 0 frames: last = first - 1, which every reader takes as an empty trial.
  const int last_frame = static_cast<int>(std::min<int64_t>(last_frame64, 65535));

  // --- Parameters.
  constexpr int kPoint = 1, kAnalog = 2, kTrial = 3, kManufacturer = 4;
  std::vector<Entry> entries;
  entries.push_back(Group(kPoint, "POINT", "3-D point parameters"));
  entries.push_back(Int16Param(kPoint, "USED", num_markers, "Number of points per frame"));
  entries.push_back(FloatParam(kPoint, "SCALE", scale, "Negative: float data; |scale| mm per residual step"));
  entries.push_back(FloatParam(kPoint, "RATE", rate, "Frames per second"));
  const size_t data_start_index = entries.size();
  entries.push_back(Int16Param(kPoint, "DATA_START", 0, "Block number of the 3-D data"));
  if (num_frames <= 32767) {
    entries.push_back(Int16Param(kPoint, "FRAMES", num_frames, "Number of frames"));
  } else if (num_frames <= 65535) {
    entries.push_back(Int16Param(kPoint, "FRAMES", num_frames, "Number of frames (unsigned)"));
  } else {
    entries.push_back(FloatParam(kPoint, "FRAMES", static_cast<float>(num_frames), "Number of frames"));
  }
  AddStringParams(&entries, kPoint, "LABELS", t.Labels(), "Point labels");
  AddStringParams(
      &entries, kPoint, "DESCRIPTIONS", std::vector<std::string>(t.Labels().size(), ""), "Point descriptions");
  entries.push_back(StringsParam(kPoint, "UNITS", {"mm"}, true, "Length units"));
  const std::vector<int> runs = ProvenanceRuns(t);
  const size_t per_param = 255 * 6;
  for (size_t i = 0, k = 1; i < runs.size(); i += per_param, ++k) {
    Entry e;
    e.id = kPoint;
    e.name = k == 1 ? "GLINT_PROVENANCE" : "GLINT_PROVENANCE" + std::to_string(k);
    e.type = 2;
    const std::vector<int> part(runs.begin() + static_cast<std::ptrdiff_t>(i),
                                runs.begin() + static_cast<std::ptrdiff_t>(std::min(runs.size(), i + per_param)));
    e.dims = {6, static_cast<int>(part.size() / 6)};
    e.data = Int16Bytes(part);
    e.description = "Glint: runs of non-measured samples (point, first lo/hi, length lo/hi, code)";
    entries.push_back(std::move(e));
  }
  entries.push_back(Group(kAnalog, "ANALOG", "Analog data parameters"));
  entries.push_back(Int16Param(kAnalog, "USED", 0, "Number of analog channels"));
  entries.push_back(FloatParam(kAnalog, "RATE", rate, "Analog samples per second"));
  entries.push_back(FloatParam(kAnalog, "GEN_SCALE", 1.0f, "General analog scale"));
  entries.push_back(Group(kTrial, "TRIAL", "Trial parameters"));
  {
    const int64_t end = static_cast<int64_t>(first_frame) + num_frames - 1;
    Entry s = Int16Param(kTrial, "ACTUAL_START_FIELD", 0, "First frame (low, high word)");
    s.dims = {2};
    s.data = Int16Bytes({first_frame & 0xffff, first_frame >> 16});
    entries.push_back(s);
    Entry e = Int16Param(kTrial, "ACTUAL_END_FIELD", 0, "Last frame (low, high word)");
    e.dims = {2};
    e.data = Int16Bytes({static_cast<int>(end & 0xffff), static_cast<int>(end >> 16)});
    entries.push_back(e);
  }
  entries.push_back(Group(kManufacturer, "MANUFACTURER", "Software that wrote the file"));
  entries.push_back(StringsParam(kManufacturer, "COMPANY", {"Glint"}, true, "Company"));
  entries.push_back(StringsParam(kManufacturer, "SOFTWARE", {"glint"}, true, "Software"));
  entries.push_back(StringsParam(kManufacturer, "VERSION_LABEL", {"0.1.0"}, true, "Software version"));

  auto serialize_params = [&]() {
    Writer w;
    w.U8(1);  // first parameter block (conventional bytes of the parameter section header)
    w.U8(kKey);
    w.U8(0);  // number of blocks: patched below
    w.U8(static_cast<uint8_t>(c3d_internal::Processor::kIntel));
    for (size_t i = 0; i < entries.size(); ++i) WriteEntry(&w, entries[i], i + 1 == entries.size());
    w.U8(0);  // an empty name ends the section for readers that ignore the 0 offset
    w.U8(0);
    w.PadToBlock();
    return w.Bytes();
  };
  std::string params = serialize_params();
  const size_t param_blocks = params.size() / kBlock;
  if (param_blocks > 255)
    throw Error("C3D: the parameters need " + std::to_string(param_blocks) +
                " blocks; at most 255 fit (too many labels or provenance runs)");
  const int data_start = 2 + static_cast<int>(param_blocks);
  entries[data_start_index].data = Int16Bytes({data_start});
  params = serialize_params();
  params[2] = static_cast<char>(param_blocks);

  // --- Header.
  Writer h;
  h.U8(2);
  h.U8(kKey);
  h.I16(static_cast<int16_t>(num_markers));
  h.I16(0);  // analog values per frame
  h.U16(static_cast<uint16_t>(first_frame));
  h.U16(static_cast<uint16_t>(last_frame));
  h.I16(0);  // maximum interpolation gap
  h.F32(scale);
  h.I16(static_cast<int16_t>(data_start));
  h.I16(0);  // analog samples per frame
  h.F32(rate);
  h.PadTo(294);
  h.I16(0);      // word 148: no label and range section
  h.I16(0);      // word 149: its block
  h.I16(12345);  // word 150: 4-character event labels
  h.I16(0);      // word 151: no events
  h.PadTo(kBlock);

  Writer out;
  out.Bytes(h.Bytes());
  out.Bytes(params);
  for (int f = 0; f < num_frames; ++f) {
    for (int m = 0; m < num_markers; ++m) {
      const Sample& s = t.At(f, m);
      if (!Writable(s)) {
        out.F32(0.0f);
        out.F32(0.0f);
        out.F32(0.0f);
        out.F32(-1.0f);
        continue;
      }
      for (int a = 0; a < 3; ++a) out.F32(static_cast<float>(s.position[a] * 1000.0));
      // The residual byte carries the sample's one-number uncertainty where it is known (c3d.h).
      const double rms = s.covariance.RmsError();
      const double residual = rms > 0.0 ? rms : s.residual;
      int low = 0;
      if (residual > 0.0) low = static_cast<int>(std::lround(residual * 1000.0 / abs_scale));
      low = std::clamp(low, 0, 255);
      const int word = ((s.camera_mask & 0x7f) << 8) | low;
      out.F32(static_cast<float>(word));
    }
  }
  out.PadToBlock();
  return out.Bytes();
}

void WriteC3d(const std::string& path, const Trajectories& trajectories) {
  std::string bytes;
  try {
    bytes = SerializeC3d(trajectories);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  io_internal::WriteFileBytes(path, bytes);
}

}  // namespace glint
