// The preview of what the tracker sees: both views side by side, scaled, marker outlines and ids,
// the search region, the pose axes, a status text. Pure C++/OpenCV; used by the stereopreview
// element (plugins/preview), which sg-run's --preview PNG snapshots use too.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/wire.h"

namespace cv {
class Mat;
}

namespace sg {

struct StereoCalibration;

struct PreviewFrame {
  std::vector<uint8_t> pixels;  // GRAY8, width x height, tightly packed
  int width = 0, height = 0;
  uint64_t pts_ns = 0;
};

struct PreviewInput {
  PreviewFrame view[2];  // left, right
  bool have_obs = false;
  StereoObservation obs;
  bool have_pose = false;
  MarkerPose pose;
  const StereoCalibration* calib = nullptr;  // for the pose axes (optional)
  double roi_margin_px = 64;                 // arucostereo's roi-margin
  std::string status;                        // the status band's text
};

// Size of the rendered canvas for views of view_width x view_height at out_width (both views):
// each view is out_width/2 wide, the height follows the aspect ratio, plus the status band.
void PreviewSize(int view_width, int view_height, int out_width, int* width, int* height);

// Renders into *bgr (CV_8UC3, PreviewSize). The view size is taken from the first view present;
// false (and *error) when neither view has a frame or out_width < 2.
bool RenderPreview(const PreviewInput& in, int out_width, cv::Mat* bgr, std::string* error);

}  // namespace sg
