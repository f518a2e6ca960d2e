// Board description files (calibration/board.h ReadBoardFile) and their thickness beside the
// command line's ":thickness=M".

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "calibration/board.h"
#include "core/error.h"

namespace glint::calibration {
namespace {

std::string WriteBoardFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

std::string ErrorOf(const std::string& spec) {
  try {
    ParseBoardSpec(spec);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(BoardFile, HoldsEveryFieldOfTheSpecWithTheThickness) {
  const std::string path = WriteBoardFile("board_file_full.json",
                                          R"({"type": "charuco", "cols": 5, "rows": 7, "square": 0.08,
                                              "marker_ratio": 0.7, "dictionary": "DICT_5X5_100",
                                              "inverted": true, "thickness": 0.012})");
  const BoardSpec b = ParseBoardSpec(path);
  EXPECT_EQ(b.type, BoardSpec::Type::kCharuco);
  EXPECT_EQ(b.cols, 5);
  EXPECT_EQ(b.rows, 7);
  EXPECT_EQ(b.square, 0.08);
  EXPECT_EQ(b.marker_ratio, 0.7);
  EXPECT_EQ(b.dictionary, "DICT_5X5_100");
  EXPECT_TRUE(b.inverted);
  EXPECT_EQ(b.thickness, 0.012);
  // The same thickness on the command line is accepted; another is refused naming both.
  EXPECT_EQ(ParseBoardSpec(path + ":thickness=0.012").thickness, 0.012);
  const std::string clash = ErrorOf(path + ":thickness=0.02");
  EXPECT_NE(clash.find("the board file says \"thickness\": 0.012"), std::string::npos) << clash;
  EXPECT_NE(clash.find("thickness=0.02"), std::string::npos) << clash;
  // A file without one (a thin sheet) takes the command line's.
  const std::string thin =
      WriteBoardFile("board_file_thin.json", R"({"type": "charuco", "cols": 5, "rows": 7, "square": 0.04})");
  EXPECT_EQ(ParseBoardSpec(thin).thickness, 0.0);
  EXPECT_EQ(ParseBoardSpec(thin).dictionary, BoardSpec().dictionary);
  EXPECT_EQ(ParseBoardSpec(thin + ":thickness=0.004").thickness, 0.004);
  const std::string chess =
      WriteBoardFile("board_file_chess.json", R"({"type": "chess", "cols": 9, "rows": 6, "square": 0.025})");
  EXPECT_EQ(ParseBoardSpec(chess).type, BoardSpec::Type::kChessboard);
}

TEST(BoardFile, BadFilesNameTheFileAndTheField) {
  const struct {
    const char* text;
    const char* says;
  } cases[] = {
      {R"({"type": "charuco", "cols": 5, "rows": 7})", "\"square\" is missing"},
      {R"({"type": "charuco", "cols": "5", "rows": 7, "square": 0.08})", "\"cols\" is \"5\"; expected a whole number"},
      {R"({"type": "charuco", "cols": 5, "rows": 7, "square": 0.08, "thickness": "1cm"})", "\"thickness\" is"},
      {R"({"type": "charuco", "cols": 5, "rows": 7, "square": 0.08, "thickness": -0.01})", "thickness must be in"},
      {R"({"type": "circles", "cols": 5, "rows": 7, "square": 0.08})", "expected \"chess\" or \"charuco\""},
      {R"({"type": "charuco", "cols": 5, "rows": 7, "square": 0.08, "thicknes": 0.01})", "unknown field \"thicknes\""},
      {R"([1, 2])", "expected a JSON object"},
      {R"({"type": )", "not JSON"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const std::string path = WriteBoardFile("board_file_bad" + std::to_string(n++) + ".json", c.text);
    const std::string what = ErrorOf(path);
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(c.says), std::string::npos) << c.text << " -> " << what;
  }
  const std::string missing = ErrorOf(::testing::TempDir() + "no_such_board.json");
  EXPECT_NE(missing.find("cannot open"), std::string::npos) << missing;
}

// A chessboard is not searched from behind (its back view cannot be told from a front view of the
// board turned over): a thickness for one is refused saying why and what to use.
TEST(BoardSpec, AChessboardFromBehindIsRefusedSayingWhyAndWhatToUse) {
  for (const std::string& spec :
       {std::string("chess:9x6:0.025:thickness=0.004"),
        WriteBoardFile("board_file_chess_thick.json",
                       R"({"type": "chess", "cols": 9, "rows": 6, "square": 0.025, "thickness": 0.004})")}) {
    const std::string what = ErrorOf(spec);
    EXPECT_NE(what.find("a chessboard cannot be used from behind"), std::string::npos) << what;
    EXPECT_NE(what.find("no view tells the sides apart"), std::string::npos) << what;
    EXPECT_NE(what.find("print a ChArUco board instead"), std::string::npos) << what;
  }
  EXPECT_EQ(ParseBoardSpec("chess:9x6:0.025:thickness=0").thickness, 0.0);  // a thin sheet seen from the front
}

}  // namespace
}  // namespace glint::calibration
