// Calibration boards for stereo-calibrate: the --board option and sub-pixel detection in one grey
// image. The board itself (BoardSpec, its parser, frame and corner list) is
// lib/geometry/board_spec.h, shared with the virtual rig that renders it:
//  - chessboard: origin at the first inner corner, x along the COLS inner corners, y along ROWS;
//    object point k = (k % cols, k / cols) * square; the top-left square is black.
//  - ChArUco: OpenCV's CharucoBoard frame; COLSxROWS counts squares.
#pragma once

#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "geometry/board_spec.h"

namespace sg {

// The --board option: "seed" (the seed cell's board, chessboard:10x7:26.2) or what
// ParseBoardSpec (lib/geometry/board_spec.h) accepts. Throws BoardError saying what is wrong.
BoardSpec ParseBoardOption(const std::string& text);

// "chessboard 10x7 inner corners, 26.2 mm squares"
std::string DescribeBoard(const BoardSpec& spec);

struct BoardDetection {
  bool found = false;                      // enough corners for calibration
  bool complete = false;                   // every corner of the board seen
  std::vector<cv::Point2f> image_points;   // px, OpenCV pixel centres, sub-pixel
  std::vector<cv::Point3f> object_points;  // mm, board frame
  std::vector<int> ids;                    // corner ids (index into Board::AllCorners())
  double edge_width_px = -1.0;             // blur figure (larger = blurrier), < 0 unknown
  std::string problem;                     // why not found, empty when found
};

class Board {
 public:
  explicit Board(const BoardSpec& spec);
  ~Board();
  Board(const Board&) = delete;
  Board& operator=(const Board&) = delete;

  const BoardSpec& spec() const { return spec_; }
  // Every corner of the board, indexed by corner id.
  const std::vector<cv::Point3f>& AllCorners() const { return corners_; }
  // Detects the board with sub-pixel corners. Never throws on image content.
  BoardDetection Detect(const cv::Mat& gray) const;

 private:
  BoardDetection DetectChessboard(const cv::Mat& gray) const;
  BoardDetection DetectCharuco(const cv::Mat& gray) const;

  BoardSpec spec_;
  std::vector<cv::Point3f> corners_;
  struct Aruco;  // ChArUco board and dictionary (OpenCV aruco types kept out of this header)
  Aruco* aruco_ = nullptr;
};

}  // namespace sg
