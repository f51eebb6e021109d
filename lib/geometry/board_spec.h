// Planar calibration boards: a chessboard or a ChArUco board, their frame and corners. Rendered
// by CameraRenderer like a marker body (lib/render/renderer.h), detected by lib/calib/board.h.
//
// Board frame (OpenCV's): x right, y down on the printed face, z into the board (the printed
// face looks toward -z), mm. A board at identity orientation in front of the left camera is seen
// upright from the front.
//   chessboard: origin at the first inner corner; inner corner (i, j) (column i, row j) at
//     (i * square, j * square, 0), the order cv::findChessboardCorners reports for an upright
//     board; the top-left square is black; white margin around the squares.
//   ChArUco: cv::aruco::CharucoBoard::create(cols, rows, square, marker, dictionary) exactly:
//     origin at the board's outer top-left corner, the same marker ids and corners, chessboard
//     corners in its order (board->chessboardCorners).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/error.h"

namespace sg {

class BoardError : public Error {
 public:
  explicit BoardError(const std::string& what,
                      ErrorCategory category = ErrorCategory::kConfiguration, int os_error = 0)
      : Error(category, what, os_error) {}
};

struct BoardSpec {
  enum class Kind { kChessboard, kCharuco };
  Kind kind = Kind::kChessboard;
  int cols = 9, rows = 6;  // chessboard: inner corners; ChArUco: squares
  double square_mm = 25;
  double marker_mm = 0;  // ChArUco: marker edge (mm), < square
  std::string dictionary = "DICT_4X4_50";
  double margin_mm = -1;  // white margin around the squares; < 0: one square
};

// "chessboard:COLSxROWS:SQUARE_MM" (inner corners, e.g. chessboard:9x6:25) or
// "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT]" (squares, e.g. charuco:10x7:30:22).
// Throws BoardError naming the spec and the problem.
BoardSpec ParseBoardSpec(const std::string& spec);
// Throws BoardError if the board cannot exist (sizes, too few ids in the dictionary).
void ValidateBoard(const BoardSpec& board);

// The corners a detector reports, in the board frame (mm): chessboard inner corners row by row,
// or the ChArUco chessboard corners in OpenCV's order.
std::vector<Eigen::Vector3d> BoardCorners(const BoardSpec& board);

}  // namespace sg
