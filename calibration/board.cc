#include "calibration/board.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/options.h"

namespace glint::calibration {
namespace {

const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME>& Dictionaries() {
  static const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  return names;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

// The board's OpenCV objects, made once per spec.
struct CharucoObjects {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::CharucoBoard> board;
};

CharucoObjects MakeCharuco(const BoardSpec& b) {
  CharucoObjects o;
  o.dictionary = cv::aruco::getPredefinedDictionary(Dictionaries().at(b.dictionary));
  o.board = cv::aruco::CharucoBoard::create(
      b.cols, b.rows, static_cast<float>(b.square), static_cast<float>(b.square * b.marker_ratio), o.dictionary);
  return o;
}

void Refine(const BoardDetectionOptions& options, const cv::Mat& gray, std::vector<cv::Point2f>* corners) {
  const int w = options.subpix_half_window;
  cv::cornerSubPix(gray,
                   *corners,
                   cv::Size(w, w),
                   cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
}

// The offset (px, both axes) of OpenCV's ChArUco corners from the saddle points, measured once on a
// drawn board whose corners lie on known pixel boundaries. interpolateCornersCharuco refines with
// cornerSubPix, but the versions with opencv_contrib PR 3024 (Debian 12's 4.6 among them) shift the
// corners by -0.5 px before it and +0.5 px after, which leaves each 0.5 px right of and below the
// saddle (opencv issue 25539, removed by PR 28380). Measured, not assumed from the version: 0.5 where
// the shift is, else 0.
double CharucoCornerOffset() {
  static const double offset = [] {
    constexpr int kCols = 5, kRows = 4, kPixels = 40;  // 40 px squares, one square of margin
    const auto dictionary = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
    const auto board = cv::aruco::CharucoBoard::create(kCols, kRows, 1.0f, 0.75f, dictionary);
    cv::Mat drawn;
    board->draw(cv::Size((kCols + 2) * kPixels, (kRows + 2) * kPixels), drawn, kPixels, 1);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids, ids;
    std::vector<cv::Point2f> corners;
    cv::aruco::detectMarkers(drawn, dictionary, marker_corners, marker_ids);
    if (marker_ids.empty()) return 0.0;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, drawn, board, corners, ids);
    double sum = 0.0;
    for (size_t i = 0; i < ids.size(); ++i) {
      // Corner (c, r) of the board is where pixels kPixels * (c + 2) - 1 and kPixels * (c + 2) meet.
      const int c = ids[i] % (kCols - 1), r = ids[i] / (kCols - 1);
      sum += corners[i].x - (kPixels * (c + 2) - 0.5) + corners[i].y - (kPixels * (r + 2) - 0.5);
    }
    const double mean = ids.empty() ? 0.0 : sum / (2.0 * static_cast<double>(ids.size()));
    return std::abs(mean - 0.5) < 0.2 ? 0.5 : 0.0;
  }();
  return offset;
}

// One side: the board in `gray` as it is. Corners are in `gray`'s pixels.
std::optional<BoardDetection> DetectSide(const BoardDetectionOptions& options,
                                         const BoardSpec& board,
                                         const CharucoObjects* charuco,
                                         const cv::Mat& gray) {
  BoardDetection det;
  std::vector<cv::Point2f> corners;
  if (board.type == BoardSpec::Type::kChessboard) {
    int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (options.fast_check) flags |= cv::CALIB_CB_FAST_CHECK;
    if (!cv::findChessboardCorners(gray, cv::Size(board.cols, board.rows), corners, flags)) return std::nullopt;
    Refine(options, gray, &corners);
    for (int i = 0; i < static_cast<int>(corners.size()); ++i) det.ids.push_back(i);
  } else {
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(gray, charuco->dictionary, marker_corners, marker_ids);
    if (marker_ids.empty()) return std::nullopt;
    std::vector<int> ids;
    // interpolateCornersCharuco refines the interpolated corners with cornerSubPix itself
    // (OpenCV 4.6 aruco/charuco.cpp, _selectAndRefineChessboardCorners), with its offset.
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, charuco->board, corners, ids);
    if (static_cast<int>(ids.size()) < options.min_charuco_corners) return std::nullopt;
    const float offset = static_cast<float>(CharucoCornerOffset());
    for (cv::Point2f& p : corners) p -= cv::Point2f(offset, offset);
    det.ids = ids;
  }
  for (const cv::Point2f& p : corners) det.image_points.emplace_back(p.x, p.y);
  return det;
}

// Both sides (ChArUco with search_mirrored): the side in *mirrored_first first, then the other; the
// mirrored side's corners mapped back (x -> width - 1 - x, the pixel-centre convention) and marked.
std::optional<BoardDetection> Detect(const BoardDetectionOptions& options,
                                     const BoardSpec& board,
                                     const CharucoObjects* charuco,
                                     const cv::Mat& gray_in,
                                     bool* mirrored_first) {
  // New buffers: gray_in may be the caller's (const) image.
  cv::Mat gray = gray_in;
  if (options.image_mirrored) {
    cv::Mat flipped;
    cv::flip(gray, flipped, 1);
    gray = flipped;
  }
  if (board.inverted) {
    cv::Mat inverted;
    cv::bitwise_not(gray, inverted);
    gray = inverted;
  }
  const bool both = options.search_mirrored && board.type == BoardSpec::Type::kCharuco;
  const bool first = both && mirrored_first && *mirrored_first;
  for (const bool mirrored : {first, !first}) {
    if (mirrored && !both) break;
    cv::Mat side = gray;
    if (mirrored) {
      side = cv::Mat();
      cv::flip(gray, side, 1);
    }
    std::optional<BoardDetection> det = DetectSide(options, board, charuco, side);
    if (!det) {
      if (!both) break;
      continue;
    }
    if (mirrored)
      for (Eigen::Vector2d& p : det->image_points) p.x() = gray.cols - 1 - p.x();
    det->mirrored = mirrored;
    if (mirrored_first) *mirrored_first = mirrored;
    return det;
  }
  return std::nullopt;
}

// What to check when a camera never finds the board: what was searched and the spec's likely mistakes.
std::string NotFoundAdvice(const BoardDetectionOptions& options, const BoardSpec& board) {
  const std::string size = std::to_string(board.cols) + "x" + std::to_string(board.rows);
  if (board.type == BoardSpec::Type::kChessboard)
    return "; a " + size + " chessboard was searched (COLSxROWS counts inner corners, not squares): check that count " +
           "and that the whole board is in view and sharp";
  return std::string("; a ") + size + " ChArUco board of " + board.dictionary + " markers was searched" +
         (options.search_mirrored ? ", also mirrored (as seen from behind)," : "") +
         " (COLSxROWS counts squares): check that count and the dictionary" +
         (board.inverted
              ? "; the colours were inverted (white on black), drop \":inverted\" if it is printed black on white"
              : "; add \":inverted\" for a white-on-black print");
}

cv::Mat ToGray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace

std::string BoardSpec::Check() const {
  const int min_size = type == Type::kChessboard ? 2 : 3;
  if (cols < min_size || rows < min_size)
    return std::string("board: expected at least " + std::to_string(min_size) + "x" + std::to_string(min_size) +
                       (type == Type::kChessboard ? " inner corners" : " squares") + ", got " + std::to_string(cols) +
                       "x" + std::to_string(rows));
  if (!(square > 0.0) || !(square < 10.0))
    return std::string("board: square size must be in (0, 10) m, got " + std::to_string(square));
  if (!(thickness >= 0.0) || !(thickness < 1.0))
    return std::string("board: thickness must be in [0, 1) m, got " + std::to_string(thickness));
  // A chessboard seen through its sheet is, pixel for pixel, a front view of the board turned over
  // (the same grid of corners, numbered by the detector as seen from the front): no view can say
  // which side a camera sees (docs/calibration.md), so a back face cannot be assigned.
  if (type == Type::kChessboard && thickness > 0.0)
    return std::string(
        "board: a chessboard cannot be used from behind (thickness=): seen through the sheet its corners form "
        "the same grid as from the front, which the detector numbers as a front view of the board turned over, "
        "so no view tells the sides apart and a camera behind would be placed in front of a turned board; print "
        "a ChArUco board instead (its markers, read mirrored, say which side a camera sees): --board "
        "charuco:COLSxROWS:SQUARE:RATIO:DICT:thickness=M; or drop thickness= if every camera sees the front");
  if (type == Type::kCharuco) {
    if (!(marker_ratio > 0.0 && marker_ratio < 1.0))
      return std::string("board: ChArUco marker ratio must be in (0, 1), got " + std::to_string(marker_ratio));
    if (!Dictionaries().count(dictionary)) return std::string("board: unknown ArUco dictionary \"" + dictionary + "\"");
  }
  return {};
}

int BoardSpec::NumCorners() const { return type == Type::kChessboard ? cols * rows : (cols - 1) * (rows - 1); }

Eigen::Vector3d BoardSpec::CornerOnFace(int id, bool back) const {
  // z = x cross y points into the print (y runs down the print, as DrawBoard draws it), away from
  // the camera that sees the front: the back face is at z = +thickness.
  return back ? CornerInBoard(id) + Eigen::Vector3d(0.0, 0.0, thickness) : CornerInBoard(id);
}

Eigen::Vector3d BoardSpec::CornerInBoard(int id) const {
  GLINT_CHECK(id >= 0 && id < NumCorners());
  if (type == Type::kChessboard) return Eigen::Vector3d((id % cols) * square, (id / cols) * square, 0.0);
  return Eigen::Vector3d((id % (cols - 1) + 1) * square, (id / (cols - 1) + 1) * square, 0.0);
}

namespace {

// One field of a board file: absent (false), or of the JSON type `want` (else glint::Error naming it).
bool BoardField(const nlohmann::json& j, const std::string& path, const char* name, nlohmann::json::value_t want) {
  if (!j.contains(name)) return false;
  const nlohmann::json& v = j[name];
  const bool number = want == nlohmann::json::value_t::number_float;
  const bool ok = number                                            ? v.is_number()
                  : want == nlohmann::json::value_t::number_integer ? v.is_number_integer()
                                                                    : v.type() == want;
  if (!ok)
    throw Error("board file " + path + ": \"" + name + "\" is " + v.dump() + "; expected " +
                (number                                            ? "a number (metres or a ratio)"
                 : want == nlohmann::json::value_t::number_integer ? "a whole number"
                 : want == nlohmann::json::value_t::boolean        ? "true or false"
                                                                   : "a string"));
  return true;
}

}  // namespace

BoardSpec ReadBoardFile(const std::string& path) {
  using V = nlohmann::json::value_t;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("board file " + path + ": cannot open it");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error("board file " + path + ": not JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw Error("board file " + path + ": expected a JSON object with \"type\", \"cols\", ...");
  for (const auto& [key, value] : j.items()) {
    static const char* const kKnown[] = {
        "format", "type", "cols", "rows", "square", "marker_ratio", "dictionary", "inverted", "thickness"};
    if (std::find(std::begin(kKnown), std::end(kKnown), key) == std::end(kKnown))
      throw Error("board file " + path + ": unknown field \"" + key +
                  "\"; the fields are type, cols, rows, square, marker_ratio, dictionary, inverted, thickness");
  }
  BoardSpec b;
  for (const char* required : {"type", "cols", "rows", "square"})
    if (!j.contains(required)) throw Error("board file " + path + ": \"" + required + "\" is missing");
  BoardField(j, path, "type", V::string);
  const std::string type = j["type"];
  if (type == "chess" || type == "chessboard") {
    b.type = BoardSpec::Type::kChessboard;
  } else if (type == "charuco") {
    b.type = BoardSpec::Type::kCharuco;
  } else {
    throw Error("board file " + path + ": \"type\" is \"" + type + "\"; expected \"chess\" or \"charuco\"");
  }
  BoardField(j, path, "cols", V::number_integer);
  BoardField(j, path, "rows", V::number_integer);
  BoardField(j, path, "square", V::number_float);
  b.cols = j["cols"];
  b.rows = j["rows"];
  b.square = j["square"];
  if (BoardField(j, path, "marker_ratio", V::number_float)) b.marker_ratio = j["marker_ratio"];
  if (BoardField(j, path, "dictionary", V::string)) b.dictionary = j["dictionary"];
  if (BoardField(j, path, "inverted", V::boolean)) b.inverted = j["inverted"];
  if (BoardField(j, path, "thickness", V::number_float)) b.thickness = j["thickness"];
  const std::string why = b.Check();
  if (!why.empty()) throw Error("board file " + path + ": " + why);
  return b;
}

BoardSpec ParseBoardSpec(const std::string& text) {
  const std::string expected =
      "expected \"chess:COLSxROWS:SQUARE_M\" or \"charuco:COLSxROWS:SQUARE_M[:MARKER_RATIO[:DICT[:inverted]]]\", "
      "or a board file (BOARD.json), each optionally followed by \":thickness=M\"";
  std::vector<std::string> f = Split(text, ':');
  BoardSpec b;
  bool thickness_given = false;
  if (f.size() > 1 && f.back().rfind("thickness=", 0) == 0) {
    try {
      size_t used = 0;
      const std::string value = f.back().substr(10);
      b.thickness = std::stod(value, &used);
      if (used != value.size()) throw std::invalid_argument("thickness");
    } catch (const std::exception&) {
      throw Error("board \"" + text + "\": cannot read \"" + f.back() + "\"; expected thickness=METRES (e.g. 0.005)");
    }
    f.pop_back();
    thickness_given = true;
  }
  // A board file: its own "thickness" and one on the command line must agree (neither silently wins).
  const std::string rest = text.substr(0, text.size() - (thickness_given ? Split(text, ':').back().size() + 1 : 0));
  if (rest.size() > 5 && rest.compare(rest.size() - 5, 5, ".json") == 0) {
    const double given = b.thickness;
    b = ReadBoardFile(rest);
    if (thickness_given) {
      if (b.thickness != 0.0 && std::abs(b.thickness - given) > 1e-9)
        throw Error("board \"" + text + "\": the board file says \"thickness\": " + std::to_string(b.thickness) +
                    " m and the command line thickness=" + std::to_string(given) +
                    " m; give it in one place (or make them agree)");
      b.thickness = given;
      CheckOptions(b);
    }
    return b;
  }
  if (f.size() < 3) throw Error("board \"" + text + "\": " + expected);
  if (f[0] == "chess" || f[0] == "chessboard") {
    b.type = BoardSpec::Type::kChessboard;
    if (f.size() != 3) throw Error("board \"" + text + "\": " + expected);
  } else if (f[0] == "charuco") {
    b.type = BoardSpec::Type::kCharuco;
    if (f.size() > 6) throw Error("board \"" + text + "\": " + expected);
  } else {
    throw Error("board \"" + text + "\": unknown board type \"" + f[0] + "\"; " + expected);
  }
  try {
    const size_t x = f[1].find('x');
    if (x == std::string::npos) throw std::invalid_argument("size");
    size_t used = 0;
    b.cols = std::stoi(f[1].substr(0, x), &used);
    b.rows = std::stoi(f[1].substr(x + 1), &used);
    b.square = std::stod(f[2]);
    if (f.size() > 3) b.marker_ratio = std::stod(f[3]);
  } catch (const std::exception&) {
    throw Error("board \"" + text + "\": cannot read the numbers; " + expected);
  }
  if (f.size() > 4) b.dictionary = f[4];
  if (f.size() > 5) {
    if (f[5] != "inverted") throw Error("board \"" + text + "\": the last field may only be \"inverted\"");
    b.inverted = true;
  }
  CheckOptions(b);
  return b;
}

std::string BoardDetectionOptions::Check() const {
  if (subpix_half_window < 1 || subpix_half_window > 50)
    return std::string("board detection: subpix_half_window must be in [1, 50]");
  if (min_charuco_corners < 4) return std::string("board detection: min_charuco_corners must be >= 4");
  return {};
}

std::optional<BoardDetection> DetectBoard(const BoardDetectionOptions& options,
                                          const BoardSpec& board,
                                          const ImageView8& image,
                                          bool* mirrored_first) {
  CheckOptions(options);
  CheckOptions(board);
  const cv::Mat gray(
      image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data), static_cast<size_t>(image.stride_bytes));
  CharucoObjects charuco;
  if (board.type == BoardSpec::Type::kCharuco) charuco = MakeCharuco(board);
  return Detect(options, board, &charuco, gray, mirrored_first);
}

Image8 DrawBoard(const BoardSpec& board, int pixels_per_square) {
  CheckOptions(board);
  GLINT_CHECK(board.type == BoardSpec::Type::kCharuco && pixels_per_square >= 4);
  const CharucoObjects charuco = MakeCharuco(board);
  const int w = (board.cols + 2) * pixels_per_square, h = (board.rows + 2) * pixels_per_square;
  cv::Mat drawn;
  charuco.board->draw(cv::Size(w, h), drawn, pixels_per_square, 1);
  Image8 out(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out.At(x, y) = drawn.at<uint8_t>(y, x);
  return out;
}

BoardViews DetectBoardInImages(const BoardDetectionOptions& options,
                               const BoardSpec& board,
                               const std::vector<std::string>& paths,
                               const BoardFrameCallback& each_frame) {
  CheckOptions(options);
  CheckOptions(board);
  if (paths.empty()) throw Error("board detection: no images given");
  CharucoObjects charuco;
  if (board.type == BoardSpec::Type::kCharuco) charuco = MakeCharuco(board);
  BoardViews out;
  bool mirrored_first = false;
  for (size_t i = 0; i < paths.size(); ++i) {
    cv::Mat image;
    try {
      image = cv::imread(paths[i], cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception& e) {  // a header declaring more pixels than OpenCV's limit
      throw Error(paths[i] + ": cannot decode the image (" + e.err + ")");
    }
    if (image.empty()) throw Error(paths[i] + ": cannot read the image (missing file or unknown format)");
    if (out.frames_read == 0) {
      out.width = image.cols;
      out.height = image.rows;
    } else if (image.cols != out.width || image.rows != out.height) {
      throw Error(paths[i] + ": image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                  ", expected " + std::to_string(out.width) + "x" + std::to_string(out.height) +
                  " like the first image (" + paths[0] + ")");
    }
    ++out.frames_read;
    auto det = Detect(options, board, &charuco, image, &mirrored_first);
    if (det) {
      out.mirrored_views += det->mirrored;
      det->source = paths[i];
      det->frame = static_cast<int64_t>(i);
      out.views.push_back(std::move(*det));
    }
    if (each_frame) each_frame(out, static_cast<int>(paths.size()));
  }
  if (out.views.empty())
    throw Error("board detection: the board was found in none of the " + std::to_string(paths.size()) +
                " images (first: " + paths[0] + ")" + NotFoundAdvice(options, board));
  return out;
}

BoardViews DetectBoardInVideo(const BoardDetectionOptions& options,
                              const BoardSpec& board,
                              const std::string& path,
                              int stride,
                              const BoardFrameCallback& each_frame) {
  CheckOptions(options);
  CheckOptions(board);
  if (stride < 1) throw Error("board detection: video frame stride must be >= 1");
  cv::VideoCapture video(path);
  if (!video.isOpened()) throw Error(path + ": cannot open the video (missing file or no decoder)");
  CharucoObjects charuco;
  if (board.type == BoardSpec::Type::kCharuco) charuco = MakeCharuco(board);
  BoardViews out;
  bool mirrored_first = false;
  const int total = std::max(0, static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT)));
  cv::Mat frame;
  for (int64_t index = 0; video.read(frame); ++index) {
    if (frame.empty()) break;
    if (out.frames_read == 0) {
      out.width = frame.cols;
      out.height = frame.rows;
    }
    ++out.frames_read;
    if (index % stride != 0) continue;
    auto det = Detect(options, board, &charuco, ToGray(frame), &mirrored_first);
    if (det) {
      out.mirrored_views += det->mirrored;
      det->source = path;
      det->frame = index;
      out.views.push_back(std::move(*det));
    }
    if (each_frame) each_frame(out, total);
  }
  if (out.frames_read == 0) throw Error(path + ": no frame could be decoded");
  if (out.views.empty())
    throw Error(path + ": the board was found in none of the " + std::to_string(out.frames_read) + " frames" +
                NotFoundAdvice(options, board));
  return out;
}

}  // namespace glint::calibration
