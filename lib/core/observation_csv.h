// Observation CSV (DESIGN.md; posesink on application/x-aruco-stereo): what the detector saw, per
// stereo pair, per view, per marker, so that a user can check a recording of their own cell
// offline and a test can compare a run with what it expects. A header line, then per pair the
// left view's rows and then the right view's:
//
//   t_ns,view,present,id,x0,y0,x1,y1,x2,y2,x3,y3,sharpness,sequence,view_t_ns,width,height
//
//   t_ns        running time of the pair (ns; StereoObservation::pts_ns)
//   view        left or right
//   present     1: this camera had a frame for the pair; 0: it had none (timeout, gap)
//   id          the marker id; empty on the one row of a view that has no markers (present or not),
//               so that every view of every pair has at least one row and nothing is invisible
//   x0..y3      the four corners in raw (distorted) pixels, ArUco detection order, 6 decimals;
//               empty when id is
//   sharpness   the detector's quality figure (0 = unknown); empty when id is
//   sequence    the pair's sequence number
//   view_t_ns   running time of this camera's exposure (ns; 0 when the view is absent)
//   width,height  image size (px)
//
// The first 13 columns are DESIGN.md's; the reader finds every column by name.
#pragma once

#include <string>
#include <vector>

#include "core/csv.h"
#include "core/error.h"
#include "core/wire.h"

namespace sg {

class ObservationCsvError : public Error {
 public:
  explicit ObservationCsvError(const std::string& what,
                               ErrorCategory category = ErrorCategory::kData, int os_error = 0)
      : Error(category, what, os_error) {}
};

// The columns, in the order the writer writes them.
const std::vector<std::string>& ObservationCsvColumns();

// Writes pairs with fixed, locale-independent numbers (identical observations, identical bytes).
// Every pair is flushed to the OS as it is written.
class ObservationCsvWriter {
 public:
  // Throws ObservationCsvError (resource) if PATH cannot be created.
  explicit ObservationCsvWriter(const std::string& path);
  // All rows of one pair. False on a write error such as a full disk (see error()).
  bool Write(const StereoObservation& pair);
  bool Flush();
  const std::string& error() const { return file_.error(); }

 private:
  CsvFile file_;
};

// Reads a whole observation CSV back into pairs (consecutive rows of one t_ns and sequence, left
// view first). Throws ObservationCsvError naming the file and line on a malformed file: a missing
// column, a bad number, a view other than left/right, corners without an id, a marker in an absent
// view, a pair without both views.
std::vector<StereoObservation> ReadObservationCsv(const std::string& path);

}  // namespace sg
