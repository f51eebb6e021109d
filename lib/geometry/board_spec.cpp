#include "geometry/board_spec.h"

#include <locale>
#include <opencv2/aruco/charuco.hpp>
#include <sstream>

#include "geometry/body.h"

namespace sg {

namespace {

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

double Number(const std::string& spec, const std::string& text, const char* what) {
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double v;
  if (!(in >> v) || !in.eof())
    throw BoardError("board '" + spec + "': " + what + " '" + text + "' is not a number");
  return v;
}

}  // namespace

BoardSpec ParseBoardSpec(const std::string& spec) {
  const auto parts = Split(spec, ':');
  BoardSpec b;
  const bool chess = !parts.empty() && parts[0] == "chessboard";
  const bool charuco = !parts.empty() && parts[0] == "charuco";
  if (!(chess && parts.size() == 3) && !(charuco && (parts.size() == 4 || parts.size() == 5)))
    throw BoardError("board '" + spec +
                     "': expected chessboard:COLSxROWS:SQUARE_MM (inner corners) or "
                     "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] (squares)");
  b.kind = chess ? BoardSpec::Kind::kChessboard : BoardSpec::Kind::kCharuco;
  const auto size = Split(parts[1], 'x');
  if (size.size() != 2) throw BoardError("board '" + spec + "': size must be COLSxROWS");
  const double c = Number(spec, size[0], "columns"), r = Number(spec, size[1], "rows");
  if (c != static_cast<int>(c) || r != static_cast<int>(r))
    throw BoardError("board '" + spec + "': COLSxROWS must be integers");
  b.cols = static_cast<int>(c);
  b.rows = static_cast<int>(r);
  b.square_mm = Number(spec, parts[2], "square size");
  if (charuco) {
    b.marker_mm = Number(spec, parts[3], "marker size");
    if (parts.size() == 5) b.dictionary = parts[4];
  }
  try {
    ValidateBoard(b);
  } catch (const std::exception& e) {
    throw BoardError("board '" + spec + "': " + e.what());
  }
  return b;
}

void ValidateBoard(const BoardSpec& b) {
  const bool chess = b.kind == BoardSpec::Kind::kChessboard;
  if (b.cols < (chess ? 2 : 3) || b.rows < (chess ? 2 : 3) || b.cols > 100 || b.rows > 100)
    throw BoardError(chess ? "a chessboard needs 2..100 inner corners per side"
                           : "a ChArUco board needs 3..100 squares per side");
  if (!(b.square_mm > 0)) throw BoardError("square size must be positive (mm)");
  if (!chess) {
    if (!(b.marker_mm > 0 && b.marker_mm < b.square_mm))
      throw BoardError("marker size must be positive and smaller than the square (mm)");
    auto dict = cv::aruco::getPredefinedDictionary(
        static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(ArucoDictionaryId(b.dictionary)));
    const int needed = b.cols * b.rows / 2;
    if (dict->bytesList.rows < needed)
      throw BoardError(b.dictionary + " has " + std::to_string(dict->bytesList.rows) +
                       " ids, the board needs " + std::to_string(needed));
  }
}

std::vector<Eigen::Vector3d> BoardCorners(const BoardSpec& b) {
  ValidateBoard(b);
  std::vector<Eigen::Vector3d> out;
  if (b.kind == BoardSpec::Kind::kChessboard) {
    for (int j = 0; j < b.rows; ++j)
      for (int i = 0; i < b.cols; ++i) out.emplace_back(i * b.square_mm, j * b.square_mm, 0);
  } else {
    // OpenCV's order; exact coordinates (the board stores floats)
    auto dict = cv::aruco::getPredefinedDictionary(
        static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(ArucoDictionaryId(b.dictionary)));
    auto board = cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_mm),
                                                 static_cast<float>(b.marker_mm), dict);
    for (const auto& c : board->chessboardCorners)
      out.emplace_back(std::round(c.x / b.square_mm) * b.square_mm,
                       std::round(c.y / b.square_mm) * b.square_mm, 0);
  }
  return out;
}

}  // namespace sg
