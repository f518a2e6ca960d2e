#pragma once
// Calibration boards (chessboard and ChArUco) and their detection in 8-bit grayscale images, with
// subpixel corner refinement (OpenCV findChessboardCorners / aruco::detectMarkers +
// interpolateCornersCharuco, then cornerSubPix).
//
// Board frame: origin at the first inner corner (chessboard) or at the board's outer corner next to
// corner 0 (ChArUco, as OpenCV's CharucoBoard), x along the columns, y along the rows (down the print),
// z = x cross y into the print (a camera seeing the front is at z < 0), z = 0 on the front face;
// metres.
//
// Boards seen from behind (ChArUco only: a chessboard is symmetric, so its back view is found directly
// and cannot be told from a front view). A camera behind a board printed on a thin or transparent sheet
// sees the pattern mirrored, and ArUco finds no marker in it; a double-sided board whose back carries
// the mirror print of the front (each corner straight behind its front twin) looks the same from
// behind. Detection then also searches the horizontally mirrored image (as caliscope does), maps the
// corners back to the real image and marks the view `mirrored`: its corners lie on the back face,
// BoardSpec::thickness behind the front (CornerOnFace). A camera whose driver mirrors its whole image
// (a webcam with V4L2 horizontal_flip on) sees every board mirrored too, but no camera position agrees
// with that image and the other cameras (board_rig.h tells the two apart).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"

namespace glint::calibration {

struct BoardSpec {
  enum class Type { kChessboard, kCharuco };
  Type type = Type::kChessboard;
  int cols = 9;                              // chessboard: inner corners per row; ChArUco: squares per row (x)
  int rows = 6;                              // chessboard: inner corners per column; ChArUco: squares per column (y)
  double square = 0.025;                     // m, side of one square
  double marker_ratio = 0.75;                // ChArUco: marker side / square side, in (0, 1)
  std::string dictionary = "DICT_4X4_1000";  // ChArUco: OpenCV predefined dictionary name
  bool inverted = false;                     // white-on-black print: the image is inverted before detection
  double thickness = 0.0;                    // m, front face to back face (0: a thin sheet seen through)

  // Throws glint::Error naming the first field that is out of range.
  [[nodiscard]] std::string Check() const;
  // Number of corners with an id: cols * rows (chessboard) or (cols - 1) * (rows - 1) (ChArUco).
  int NumCorners() const;
  // Corner `id` in the board frame (metres, z = 0). Chessboard ids run row-major as OpenCV returns
  // them; ChArUco ids are OpenCV's charuco ids.
  Eigen::Vector3d CornerInBoard(int id) const;
  // Corner `id` on the front face (CornerInBoard) or on the back face (z = thickness).
  Eigen::Vector3d CornerOnFace(int id, bool back) const;
};

// "chess:9x6:0.025" (inner corners, square in m) or
// "charuco:4x5:0.054[:0.75[:DICT_4X4_1000[:inverted]]]" (squares, square in m, marker ratio,
// dictionary, inverted colours), or the path of a board file (ending in ".json", ReadBoardFile), each
// optionally followed by ":thickness=M" (metres, the back face's distance behind the front). A board
// file's "thickness" and a ":thickness=M" must agree when both are given (refused otherwise: neither
// silently wins). Throws glint::Error saying what was expected.
BoardSpec ParseBoardSpec(const std::string& text);

// A board file: a JSON object {"type": "charuco" | "chess", "cols": 5, "rows": 7, "square": 0.08,
// "marker_ratio": 0.75, "dictionary": "DICT_4X4_50", "inverted": false, "thickness": 0.01} (the fields
// of BoardSpec, the first four required; metres). Throws glint::Error naming the file and the field
// (missing, of the wrong type, unknown, out of range).
BoardSpec ReadBoardFile(const std::string& path);

// The corners found in one image.
struct BoardDetection {
  std::string source;                         // image file, or video file
  int64_t frame = -1;                         // frame index in a video (or position in the image list)
  std::vector<int> ids;                       // corner ids (BoardSpec::CornerInBoard)
  std::vector<Eigen::Vector2d> image_points;  // pixels, OpenCV convention
  bool mirrored = false;                      // found in the mirrored image: the board's back (CornerOnFace)
};

struct BoardDetectionOptions {
  int subpix_half_window = 11;  // cornerSubPix half window (OpenCV's Size(11, 11), as its samples)
  int min_charuco_corners = 6;  // ChArUco views with fewer interpolated corners are not kept
  bool fast_check = false;      // chessboard: CALIB_CB_FAST_CHECK (quick reject of board-less images)
  bool search_mirrored = true;  // ChArUco: also search the mirrored image where the direct one finds nothing
  bool image_mirrored = false;  // the camera's driver mirrors its images ("mirrored": true in its rig entry):
                                // each is mirrored back before detection, corners are in the unmirrored image

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// Detects the board in one image. nullopt when it is not found (or too few ChArUco corners). With
// `mirrored_first` (one per camera, false at first) the side that worked last is tried first and the
// side found is remembered there.
std::optional<BoardDetection> DetectBoard(const BoardDetectionOptions& options,
                                          const BoardSpec& board,
                                          const ImageView8& image,
                                          bool* mirrored_first = nullptr);

// The board as printed (ChArUco; white margin of one square around it), `pixels_per_square` texels per
// square: texel (u, v) covers board x in [u, u + 1) * s - margin, y in [v, v + 1) * s - margin with
// s = square / pixels_per_square, margin = square (the front face; the texture of a mirror-printed back
// is the same image by the same (x, y)). For the renderer's sheets (capture/synthetic/sheet_renderer.h).
Image8 DrawBoard(const BoardSpec& board, int pixels_per_square);

// The detections of one camera: every image or video frame where the board was found.
struct BoardViews {
  std::string camera;         // name (for messages and reports)
  int width = 0, height = 0;  // image size, pixels
  int frames_read = 0;        // images or frames looked at
  int mirrored_views = 0;     // views found in the mirrored image (BoardDetection::mirrored)
  std::vector<BoardDetection> views;
};

// Called after each image or video frame is looked at, with the detections so far and the number of
// images or frames in all (0 when a video does not say).
using BoardFrameCallback = std::function<void(const BoardViews& so_far, int total)>;

// Reads the images (any format cv::imread reads; colour is converted to gray) and detects the board.
// Throws glint::Error for an unreadable image, images of different sizes, or a board found in none.
BoardViews DetectBoardInImages(const BoardDetectionOptions& options,
                               const BoardSpec& board,
                               const std::vector<std::string>& paths,
                               const BoardFrameCallback& each_frame = nullptr);

// Reads every `stride`-th frame of a video file. Throws glint::Error if the file cannot be opened or
// decoded, or the board is found in no frame.
BoardViews DetectBoardInVideo(const BoardDetectionOptions& options,
                              const BoardSpec& board,
                              const std::string& path,
                              int stride = 1,
                              const BoardFrameCallback& each_frame = nullptr);

}  // namespace glint::calibration
