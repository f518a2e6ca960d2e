#include "capture/picture.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace glint::capture {
namespace {

template <typename T>
void ReduceImage(const Image<T>& from, int k, Frame* to) {
  if (!std::holds_alternative<Image<T>>(to->image)) to->image = Image<T>();
  Image<T>& dst = std::get<Image<T>>(to->image);
  if (k <= 1) {
    dst.width = from.width;
    dst.height = from.height;
    dst.pixels.assign(from.pixels.begin(), from.pixels.end());
    return;
  }
  dst.width = from.width / k;
  dst.height = from.height / k;
  dst.pixels.assign(static_cast<size_t>(dst.width) * dst.height, 0);
  for (int y = 0; y < dst.height * k; ++y) {
    const T* row = from.pixels.data() + static_cast<size_t>(y) * from.width;
    T* out = dst.pixels.data() + static_cast<size_t>(y / k) * dst.width;
    for (int x = 0; x < dst.width; ++x) {
      T m = out[x];
      for (int i = 0; i < k; ++i) m = std::max(m, row[x * k + i]);
      out[x] = m;
    }
  }
}

}  // namespace

void ReduceBrightest(const Frame& from, int k, Frame* to) {
  to->bit_depth = from.bit_depth;
  if (from.Is16Bit())
    ReduceImage(from.image16(), k, to);
  else
    ReduceImage(from.image8(), k, to);
}

std::vector<uint8_t> EncodePicture(const Frame& frame, int max_width, int quality, double* scale) {
  cv::Mat gray;
  if (frame.Is16Bit()) {
    const Image16& im = frame.image16();
    const cv::Mat m16(im.height, im.width, CV_16UC1, const_cast<uint16_t*>(im.pixels.data()));
    const int bits = frame.bit_depth > 8 && frame.bit_depth <= 16 ? frame.bit_depth : 16;
    m16.convertTo(gray, CV_8UC1, 255.0 / static_cast<double>((1 << bits) - 1));
  } else {
    const Image8& im = frame.image8();
    gray = cv::Mat(im.height, im.width, CV_8UC1, const_cast<uint8_t*>(im.pixels.data()));
  }
  *scale = 1.0;
  cv::Mat out = gray;
  if (gray.cols > max_width && gray.cols > 0) {
    *scale = static_cast<double>(max_width) / gray.cols;
    const int h = std::max(1, static_cast<int>(std::lround(gray.rows * *scale)));
    cv::resize(gray, out, cv::Size(max_width, h), 0, 0, cv::INTER_AREA);
  }
  std::vector<uint8_t> jpeg;
  if (out.empty()) return jpeg;
  cv::imencode(".jpg", out, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
  return jpeg;
}

EncodedPicture MakePicture(const Frame& frame, int max_width, int quality, Frame* work) {
  EncodedPicture p;
  p.width = frame.width();
  p.height = frame.height();
  p.frame_id = frame.frame_id;
  const int k = max_width > 0 ? std::max(1, p.width / max_width) : 1;
  const Frame* source = &frame;
  if (k > 1) {
    ReduceBrightest(frame, k, work);
    source = work;
  }
  p.jpeg = EncodePicture(*source, max_width, quality, &p.scale);
  p.scale /= k;
  return p;
}

}  // namespace glint::capture
