#include "studio/reflection_mask.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "capture/image_io.h"
#include "core/error.h"

namespace glint::studio {
namespace {

template <typename T>
void CountBright(const Image<T>& im, int threshold, std::vector<uint16_t>* counts) {
  for (size_t i = 0; i < im.pixels.size(); ++i) (*counts)[i] += im.pixels[i] >= threshold ? 1 : 0;
}

}  // namespace

std::string ReflectionMaskOptions::Check() const {
  if (frames < 1 || frames > 600) return "frames: expected 1..600";
  if (!(min_fraction > 0.0 && min_fraction <= 1.0)) return "min_fraction: expected (0, 1]";
  if (grow < 0 || grow > 16) return "grow: expected 0..16 pixels";
  return "";
}

ReflectionMaskLearner::ReflectionMaskLearner(const ReflectionMaskOptions& options, int threshold)
    : options_(options), threshold_(threshold) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("reflection mask: " + why);
}

bool ReflectionMaskLearner::Add(const capture::Frame& frame) {
  if (frame.width() != width_ || frame.height() != height_) {
    width_ = frame.width();
    height_ = frame.height();
    seen_ = 0;
    counts_.assign(static_cast<size_t>(width_) * height_, 0);
  }
  if (seen_ >= options_.frames) return true;
  if (frame.Is16Bit())
    CountBright(frame.image16(), threshold_, &counts_);
  else
    CountBright(frame.image8(), threshold_, &counts_);
  return ++seen_ >= options_.frames;
}

Image8 ReflectionMaskLearner::Mask() const {
  Image8 mask;
  mask.width = width_;
  mask.height = height_;
  mask.pixels.assign(counts_.size(), 0);
  if (seen_ == 0) return mask;
  const int need = std::max(1, static_cast<int>(std::ceil(options_.min_fraction * seen_ - 1e-9)));
  const int g = options_.grow;
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      if (counts_[static_cast<size_t>(y) * width_ + x] < need) continue;
      for (int yy = std::max(0, y - g); yy <= std::min(height_ - 1, y + g); ++yy)
        std::fill_n(mask.pixels.begin() + static_cast<size_t>(yy) * width_ + std::max(0, x - g),
                    std::min(width_ - 1, x + g) - std::max(0, x - g) + 1,
                    uint8_t{255});
    }
  return mask;
}

int64_t MaskedPixels(const Image8& mask) {
  return std::count_if(mask.pixels.begin(), mask.pixels.end(), [](uint8_t v) { return v != 0; });
}

std::string MaskPath(const std::string& rig_path, const std::string& camera) {
  std::filesystem::path p(rig_path);
  p.replace_extension();
  return p.string() + ".mask." + camera + ".pgm";
}

void WriteMask(const std::string& path, const Image8& mask) {
  const cv::Mat m(mask.height, mask.width, CV_8UC1, const_cast<uint8_t*>(mask.pixels.data()));
  const std::string tmp = path + ".tmp.pgm";
  if (mask.pixels.empty() || !cv::imwrite(tmp, m)) throw Error(path + ": cannot write the mask");
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error(path + ": cannot replace: " + ec.message());
}

Image8 ReadMask(const std::string& path, int width, int height) {
  if (!std::filesystem::exists(path)) return Image8();
  const capture::GrayImage g = capture::ReadGrayImage(path);
  if (g.bits != 8 || g.Width() != width || g.Height() != height)
    throw Error(path + ": a reflection mask must be an 8-bit image of " + std::to_string(width) + " x " +
                std::to_string(height) + " (the camera's size); delete it to start without a mask");
  return g.image8;
}

}  // namespace glint::studio
