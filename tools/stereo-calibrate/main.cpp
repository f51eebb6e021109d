// stereo-calibrate: calibrates the stereo pair (intrinsics, distortion, R, T in mm) from views of a
// chessboard or ChArUco board and writes the calibration YAML of DESIGN.md. See --help and
// docs/calibration.md. The procedure itself is lib/calib/stereo_calibrator.h; this file only reads
// images (files, a two-track Matroska recording, or live cameras) and prints.
#include <glob.h>
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/stereo_calibrator.h"
#include "geometry/calibration.h"
#include "vision/stereo_pairing.h"

namespace {

const char kUsage[] =
    "Usage: stereo-calibrate [OPTIONS] --board SPEC --output FILE.yml\n"
    "\n"
    "Calibrates a stereo camera pair from views of a calibration board and writes an OpenCV\n"
    "YAML file (image_width, image_height, M1, D1, M2, D2, R, T; x_right = R x_left + T, T in mm)\n"
    "that stereotriangulate and the virtual rig load.\n"
    "\n"
    "Input (one of):\n"
    "  --left GLOB --right GLOB  image files (PNG, TIFF, ...), paired in sorted file-name order;\n"
    "                            quote the globs: --left 'pairs/left_*.png'; *, ?, [..]\n"
    "                            and {a,b} work\n"
    "  --recording FILE.mkv      a two-track Matroska recording (pipelines/record): the first\n"
    "                            video track is the left camera, frames paired by PTS\n"
    "  --capture DIR             capture from live cameras: keeps only pairs where the whole\n"
    "                            board is seen sharp in both views, writes DIR/left_NNN.png and\n"
    "                            DIR/right_NNN.png, then calibrates if --output is given\n"
    "\n"
    "Board:\n"
    "  --board SPEC   chessboard:COLSxROWS:SQUARE_MM   (COLS x ROWS inner corners)\n"
    "                 charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT   (COLS x ROWS squares,\n"
    "                 DICT an OpenCV name such as DICT_4X4_50)\n"
    "                 seed = chessboard:10x7:26.2 (the seed cell's board: 10 x 7 inner\n"
    "                 corners, i.e. 11 x 8 squares of 26.2 mm). Default: seed\n"
    "\n"
    "Output and procedure:\n"
    "  --output FILE.yml     where to write the calibration (required unless only capturing)\n"
    "  --refine              after the stereo step with fixed intrinsics, refine every\n"
    "                        parameter jointly (cv::stereoCalibrate, intrinsics free)\n"
    "  --fix-k3              estimate k1, k2, p1, p2 only (k3 = 0): for lenses with little\n"
    "                        distortion or poor coverage of the image corners\n"
    "  --min-pairs N         pairs usable in both views needed (default 8)\n"
    "  --max-blur PX         reject views whose chessboard edges are wider than PX pixels\n"
    "                        (10-90 %% rise; default 3.5)\n"
    "\n"
    "Recording options:\n"
    "  --every N             look at every N-th pair only (default 5)\n"
    "  --min-move PX         skip a pair whose board moved less than PX pixels (mean corner\n"
    "                        motion, left view) since the last kept pair (default 20)\n"
    "  --tolerance-ms MS     largest PTS difference of a left/right pair (default 5 for a\n"
    "                        recording, 15 for live cameras: aravissrc do-timestamp=true stamps\n"
    "                        arrival, and the two transfers may be that far apart)\n"
    "  --swap                the first track is the right camera\n"
    "\n"
    "Capture options:\n"
    "  --left-camera NAME --right-camera NAME   aravissrc camera names (e.g. Fake_1)\n"
    "  --source PIPELINE     instead of the cameras: a gst-launch description with two\n"
    "                        appsinks named left and right (GRAY8)\n"
    "  --count N             pairs to keep (default 40)\n"
    "  --still PX            keep a pair only when the board moved less than PX pixels since\n"
    "                        the previous frame looked at (hold it still: the two cameras'\n"
    "                        exposures are not simultaneous); 0 = off (default 2)\n"
    "  (--every, --min-move, --tolerance-ms apply too)\n"
    "\n"
    "  -h, --help            this text\n"
    "\n"
    "Exit status: 0 on success; 1 on bad input (unreadable files, mismatched image sizes,\n"
    "too few views with the board), 2 on bad options.\n"
    "\n"
    "Example:\n"
    "  stereo-calibrate --left 'cal/left_*.png' --right 'cal/right_*.png' --board seed \\\n"
    "      --output calibration.yml\n";

struct Options {
  std::string left_glob, right_glob, recording, capture_dir, output;
  std::string board = "seed";
  std::string left_camera, right_camera, source;
  int every = 5, count = 40;
  double min_move_px = 20, tolerance_ms = -1, still_px = 2;
  bool swap = false;
  sg::StereoCalibratorOptions calib;
};

[[noreturn]] void UsageError(const std::string& msg) {
  std::fprintf(stderr, "stereo-calibrate: %s (see --help)\n", msg.c_str());
  std::exit(2);
}

[[noreturn]] void Fail(const std::string& msg) {
  std::fprintf(stderr, "stereo-calibrate: error: %s\n", msg.c_str());
  std::exit(1);
}

double NumberArg(const std::string& opt, const char* v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (*v == '\0' || *end != '\0' || !std::isfinite(x) || x < lo || x > hi)
    UsageError(opt + " needs a number from " + std::to_string(lo) + " to " + std::to_string(hi));
  return x;
}

Options ParseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--left") {
      o.left_glob = value();
    } else if (a == "--right") {
      o.right_glob = value();
    } else if (a == "--recording") {
      o.recording = value();
    } else if (a == "--capture") {
      o.capture_dir = value();
    } else if (a == "--board") {
      o.board = value();
    } else if (a == "--output") {
      o.output = value();
    } else if (a == "--refine") {
      o.calib.refine = true;
    } else if (a == "--fix-k3") {
      o.calib.fix_k3 = true;
    } else if (a == "--min-pairs") {
      o.calib.min_pairs = static_cast<int>(NumberArg(a, value(), 3, 10000));
    } else if (a == "--max-blur") {
      o.calib.max_edge_width_px = NumberArg(a, value(), 0.5, 100);
    } else if (a == "--every") {
      o.every = static_cast<int>(NumberArg(a, value(), 1, 100000));
    } else if (a == "--min-move") {
      o.min_move_px = NumberArg(a, value(), 0, 10000);
    } else if (a == "--tolerance-ms") {
      o.tolerance_ms = NumberArg(a, value(), 0, 1000);
    } else if (a == "--swap") {
      o.swap = true;
    } else if (a == "--left-camera") {
      o.left_camera = value();
    } else if (a == "--right-camera") {
      o.right_camera = value();
    } else if (a == "--source") {
      o.source = value();
    } else if (a == "--still") {
      o.still_px = NumberArg(a, value(), 0, 10000);
    } else if (a == "--count") {
      o.count = static_cast<int>(NumberArg(a, value(), 1, 100000));
    } else {
      UsageError("unknown option '" + a + "'");
    }
  }
  const int inputs = (!o.left_glob.empty() || !o.right_glob.empty()) + !o.recording.empty() +
                     !o.capture_dir.empty();
  if (inputs != 1) UsageError("give exactly one input: --left/--right, --recording or --capture");
  if (!o.left_glob.empty() && (o.right_glob.empty())) UsageError("--left needs --right");
  if (o.left_glob.empty() && !o.right_glob.empty()) UsageError("--right needs --left");
  if (o.capture_dir.empty() && o.output.empty()) UsageError("--output FILE.yml is required");
  if (!o.capture_dir.empty() && o.source.empty() &&
      (o.left_camera.empty() || o.right_camera.empty()))
    UsageError("--capture needs --left-camera and --right-camera, or --source");
  return o;
}

std::vector<std::string> Glob(const std::string& pattern) {
  glob_t g;
  std::memset(&g, 0, sizeof(g));
  std::vector<std::string> out;
  const int rc = glob(pattern.c_str(), GLOB_NOSORT | GLOB_BRACE, nullptr, &g);
  if (rc == 0)
    for (size_t k = 0; k < g.gl_pathc; ++k) out.emplace_back(g.gl_pathv[k]);
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

cv::Mat ReadGray(const std::string& path) {
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH);
  } catch (const cv::Exception& e) {
    Fail("cannot read image '" + path + "': " + e.msg);
  }
  if (img.empty()) {
    struct stat st;
    if (stat(path.c_str(), &st) != 0)
      Fail("cannot read image '" + path + "': " + std::strerror(errno));
    Fail("cannot read image '" + path + "': not an image format OpenCV can decode");
  }
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256);
  return img;
}

// ---- GStreamer pair source: two appsinks "left" and "right", frames paired by PTS. ----

class GstPairs {
 public:
  GstPairs(const std::string& description, const std::string& file, double tolerance_ms, bool swap)
      : pairer_(static_cast<uint64_t>(tolerance_ms * 1e6)) {
    GError* err = nullptr;
    pipe_ = gst_parse_launch(description.c_str(), &err);
    if (!pipe_) Fail(std::string("cannot build the pipeline: ") + (err ? err->message : "?"));
    if (err) g_clear_error(&err);
    if (!file.empty()) {
      GstElement* src = gst_bin_get_by_name(GST_BIN(pipe_), "file");
      g_object_set(src, "location", file.c_str(), nullptr);
      gst_object_unref(src);
    }
    sink_[0] = gst_bin_get_by_name(GST_BIN(pipe_), swap ? "right" : "left");
    sink_[1] = gst_bin_get_by_name(GST_BIN(pipe_), swap ? "left" : "right");
    if (!sink_[0] || !sink_[1]) Fail("the pipeline needs two appsinks named left and right");
    if (gst_element_set_state(pipe_, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) CheckBus(true);
  }
  ~GstPairs() {
    if (short_frames_)
      std::fprintf(stderr,
                   "stereo-calibrate: warning: %ld frames were short or empty and skipped\n",
                   short_frames_);
    gst_element_set_state(pipe_, GST_STATE_NULL);
    gst_object_unref(sink_[0]);
    gst_object_unref(sink_[1]);
    gst_object_unref(pipe_);
  }

  // Next pair; false at the end of the stream.
  bool Next(cv::Mat* left, cv::Mat* right, GstClockTime* pts) {
    for (;;) {
      for (int k = 0; k < 2; ++k)
        if (q_[k].empty() && !Pull(k)) return false;
      // arucostereo's pairing rules (lib/vision/stereo_pairing.h) on the two queue heads.
      sg::PairHeads heads;
      for (int k = 0; k < 2; ++k) {
        heads.has[k] = true;
        heads.t[k] = q_[k].front().pts;
      }
      const sg::PairDecision d = pairer_.Decide(heads);
      if (d.action != sg::PairAction::kPair) {
        q_[d.view < 0 ? 0 : d.view].pop_front();  // without a partner, or late
        continue;
      }
      const bool present[2] = {true, true};
      pairer_.Emitted(present, heads.t);
      *left = q_[0].front().img;
      *right = q_[1].front().img;
      *pts = q_[0].front().pts;
      q_[0].pop_front();
      q_[1].pop_front();
      return true;
    }
  }

 private:
  struct Frame {
    GstClockTime pts;
    cv::Mat img;
  };

  void CheckBus(bool fatal_if_nothing) {
    GstBus* bus = gst_element_get_bus(pipe_);
    GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
    gst_object_unref(bus);
    if (!m) {
      if (fatal_if_nothing) Fail("the pipeline failed to start");
      return;
    }
    GError* e = nullptr;
    gchar* dbg = nullptr;
    gst_message_parse_error(m, &e, &dbg);
    std::string msg = std::string("GStreamer: ") + (e ? e->message : "?") +
                      (dbg ? std::string(" (") + dbg + ")" : "");
    g_clear_error(&e);
    g_free(dbg);
    gst_message_unref(m);
    Fail(msg);
  }

  bool Pull(int k) {
    for (;;) {
      GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink_[k]), GST_SECOND);
      if (!s) {
        CheckBus(false);
        if (gst_app_sink_is_eos(GST_APP_SINK(sink_[k]))) return false;
        continue;  // live source still starting
      }
      GstBuffer* buf = gst_sample_get_buffer(s);
      GstVideoInfo info;
      GstMapInfo map;
      if (!gst_video_info_from_caps(&info, gst_sample_get_caps(s)) ||
          GST_VIDEO_INFO_FORMAT(&info) != GST_VIDEO_FORMAT_GRAY8 ||
          !gst_buffer_map(buf, &map, GST_MAP_READ)) {
        gst_sample_unref(s);
        Fail("a frame that is not GRAY8 video arrived from the pipeline");
      }
      const int w = GST_VIDEO_INFO_WIDTH(&info), h = GST_VIDEO_INFO_HEIGHT(&info);
      const size_t stride = GST_VIDEO_INFO_PLANE_STRIDE(&info, 0);
      if (map.size < stride * (h - 1) + w) {
        // A broken frame (e.g. a camera's dropped transfer recorded as 0 bytes): skip, count.
        if (short_frames_++ < 3)
          std::fprintf(stderr,
                       "stereo-calibrate: warning: %s frame at %.3f s has %zu of %zu "
                       "bytes: skipped\n",
                       k ? "right" : "left", GST_BUFFER_PTS(buf) / 1e9, map.size,
                       stride * (h - 1) + w);
        gst_buffer_unmap(buf, &map);
        gst_sample_unref(s);
        continue;
      }
      cv::Mat img(h, w, CV_8UC1);
      for (int y = 0; y < h; ++y) std::memcpy(img.ptr(y), map.data + y * stride, w);
      Frame f{GST_BUFFER_PTS(buf), img};
      gst_buffer_unmap(buf, &map);
      gst_sample_unref(s);
      q_[k].push_back(std::move(f));
      return true;
    }
  }

  GstElement* pipe_ = nullptr;
  GstElement* sink_[2] = {nullptr, nullptr};
  long short_frames_ = 0;
  std::deque<Frame> q_[2];
  sg::StereoPairer pairer_;
};

std::string RecordingPipeline() {
  const char* branch =
      " ! queue max-size-buffers=0 max-size-bytes=0 max-size-time=2000000000 ! decodebin ! "
      "videoconvert ! video/x-raw,format=GRAY8 ! appsink sync=false max-buffers=0 name=";
  return std::string("filesrc name=file ! matroskademux name=d d.video_0") + branch + "left" +
         " d.video_1" + branch + "right";
}

std::string CameraPipeline(const Options& o) {
  auto cam = [](const std::string& name, const char* sink) {
    gchar* quoted = g_strescape(name.c_str(), nullptr);
    std::string s = std::string("aravissrc do-timestamp=true camera-name=\"") + quoted +
                    "\" ! videoconvert ! video/x-raw,format=GRAY8 ! appsink sync=false drop=true "
                    "max-buffers=4 name=" +
                    sink;
    g_free(quoted);
    return s;
  };
  return cam(o.left_camera, "left") + "  " + cam(o.right_camera, "right");
}

double MeanMotion(const sg::BoardDetection& a, const sg::BoardDetection& b) {
  double s = 0;
  int n = 0;
  for (size_t i = 0; i < a.ids.size(); ++i)
    for (size_t j = 0; j < b.ids.size(); ++j)
      if (a.ids[i] == b.ids[j]) {
        s += cv::norm(a.image_points[i] - b.image_points[j]);
        ++n;
        break;
      }
  return n ? s / n : 1e9;
}

const char* ViewStatus(const sg::ViewCheck& v) { return v.usable ? "ok" : v.reason.c_str(); }

void PrintPair(int n, const sg::PairRecord& p) {
  std::printf("[%3d] %s: left %s; right %s%s\n", n, p.name.c_str(), ViewStatus(p.left),
              ViewStatus(p.right),
              (p.left.usable && p.right.usable && !p.stereo) ? "; too few corners in common" : "");
  std::fflush(stdout);
}

void PrintCamera(const char* name, const sg::CameraFigures& f, const cv::Matx33d& K,
                 const cv::Mat& D) {
  std::printf("%s camera: %d views, RMS %.3f px\n", name, f.views, f.rms_px);
  std::printf("  fx %.2f +- %.2f  fy %.2f +- %.2f  cx %.2f +- %.2f  cy %.2f +- %.2f (px)\n",
              K(0, 0), f.fx_sigma_px, K(1, 1), f.fy_sigma_px, K(0, 2), f.cx_sigma_px, K(1, 2),
              f.cy_sigma_px);
  std::printf("  distortion k1 %.5f k2 %.5f p1 %.6f p2 %.6f k3 %.5f\n", D.at<double>(0),
              D.at<double>(1), D.at<double>(2), D.at<double>(3), D.at<double>(4));
  std::printf("  coverage %.0f %% of the image (8x5 cells), largest tilt %.1f deg:\n",
              100 * f.coverage, f.max_tilt_deg);
  for (const auto& line : f.coverage_map) std::printf("    %s\n", line.c_str());
}

int Calibrate(const Options& o, const sg::Board& board,
              const std::function<bool(std::string*, cv::Mat*, cv::Mat*)>& next) {
  sg::StereoCalibrator cal(board, o.calib);
  std::string name;
  cv::Mat l, r;
  int n = 0;
  try {
    while (next(&name, &l, &r)) PrintPair(++n, cal.AddPair(name, l, r));
  } catch (const sg::StereoCalibrationFailed& e) {
    Fail(e.what());
  }
  if (n == 0) Fail("no image pairs to calibrate from");
  std::printf("%d pairs read, %d usable in both views; calibrating...\n", n, cal.stereo_pairs());
  std::fflush(stdout);
  sg::StereoCalibratorResult res;
  try {
    res = cal.Calibrate();
  } catch (const sg::StereoCalibrationFailed& e) {
    Fail(e.what());
  }
  const auto& c = res.calibration;
  PrintCamera("left", res.left, c.M1, c.D1);
  PrintCamera("right", res.right, c.M2, c.D2);
  std::printf("per-pair stereo reprojection RMS (px):\n");
  for (const auto& p : res.pairs)
    if (p.left_px >= 0)
      std::printf("  %-40s left %.3f  right %.3f\n", p.name.c_str(), p.left_px, p.right_px);
  std::printf("stereo: %d pairs, RMS %.3f px (intrinsics fixed)", res.stereo_pairs,
              res.stereo_rms_px);
  if (res.refined_rms_px >= 0) std::printf(", %.3f px refined", res.refined_rms_px);
  std::printf("\nbaseline %.2f mm, T = [%.2f, %.2f, %.2f] mm, optical axes %.3f deg apart\n",
              res.baseline_mm, c.T[0], c.T[1], c.T[2], res.axes_angle_deg);
  for (const auto& w : res.warnings) std::printf("warning: %s\n", w.c_str());
  try {
    sg::SaveStereoCalibration(o.output, c);
    sg::LoadStereoCalibration(o.output);  // what the pipeline will read must load
  } catch (const sg::CalibrationError& e) {
    Fail(std::string("cannot write the calibration: ") + e.what());
  }
  std::printf("wrote %s\n", o.output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o = ParseArgs(argc, argv);
  std::unique_ptr<sg::Board> board;
  try {
    board = std::make_unique<sg::Board>(sg::ParseBoardOption(o.board));
  } catch (const sg::BoardError& e) {
    UsageError(e.what());
  }
  std::printf("board: %s\n", sg::DescribeBoard(board->spec()).c_str());

  if (!o.left_glob.empty()) {
    const auto lf = Glob(o.left_glob), rf = Glob(o.right_glob);
    if (lf.empty()) Fail("no file matches --left '" + o.left_glob + "'");
    if (rf.empty()) Fail("no file matches --right '" + o.right_glob + "'");
    if (lf.size() != rf.size())
      Fail(std::to_string(lf.size()) + " left files but " + std::to_string(rf.size()) +
           " right files: every left image needs its right partner");
    size_t k = 0;
    return Calibrate(o, *board, [&](std::string* name, cv::Mat* l, cv::Mat* r) {
      if (k == lf.size()) return false;
      *name = lf[k] + " + " + rf[k];
      *l = ReadGray(lf[k]);
      *r = ReadGray(rf[k]);
      ++k;
      return true;
    });
  }

  gst_init(&argc, &argv);
  if (!o.recording.empty()) {
    if (!g_file_test(o.recording.c_str(), G_FILE_TEST_IS_REGULAR))
      Fail("cannot read recording '" + o.recording + "': no such file");
    GstPairs src(RecordingPipeline(), o.recording, o.tolerance_ms < 0 ? 5 : o.tolerance_ms, o.swap);
    long index = -1;
    sg::BoardDetection last;
    return Calibrate(o, *board, [&](std::string* name, cv::Mat* l, cv::Mat* r) {
      GstClockTime pts;
      for (;;) {
        if (!src.Next(l, r, &pts)) return false;
        if (++index % o.every) continue;
        if (o.min_move_px > 0 && !last.ids.empty()) {
          const sg::BoardDetection d = board->Detect(*l);
          if (d.found && MeanMotion(d, last) < o.min_move_px) continue;
          if (d.found) last = d;
        } else {
          last = board->Detect(*l);
        }
        char buf[64];
        std::snprintf(buf, sizeof(buf), "pair %ld (%.3f s)", index, pts / 1e9);
        *name = buf;
        return true;
      }
    });
  }

  // Capture: keep pairs where the whole board is seen, sharp, in both views.
  if (g_mkdir_with_parents(o.capture_dir.c_str(), 0755) != 0)
    Fail("cannot create '" + o.capture_dir + "': " + std::strerror(errno));
  GstPairs src(o.source.empty() ? CameraPipeline(o) : o.source, "",
               o.tolerance_ms < 0 ? 15 : o.tolerance_ms, false);
  sg::StereoCalibrator checker(*board, o.calib);
  std::vector<std::string> lf, rf;
  sg::BoardDetection last, previous;
  long index = -1;
  cv::Mat l, r;
  GstClockTime pts;
  while (static_cast<int>(lf.size()) < o.count && src.Next(&l, &r, &pts)) {
    if (++index % o.every) continue;
    sg::PairRecord rec;
    try {
      rec = checker.AddPair("frame " + std::to_string(index), l, r);
    } catch (const sg::StereoCalibrationFailed& e) {
      Fail(e.what());
    }
    std::string why;
    const bool moving = o.still_px > 0 && (previous.ids.empty() ||
                                           MeanMotion(rec.left.detection, previous) > o.still_px);
    previous = rec.left.detection;
    if (!rec.left.usable || !rec.left.detection.complete)
      why = "left " + (rec.left.usable ? std::string("board partly hidden") : rec.left.reason);
    else if (!rec.right.usable || !rec.right.detection.complete)
      why = "right " + (rec.right.usable ? std::string("board partly hidden") : rec.right.reason);
    else if (moving)
      why = "board moving (hold it still)";
    else if (!last.ids.empty() && MeanMotion(rec.left.detection, last) < o.min_move_px)
      why = "board has not moved since the last kept pair";
    if (!why.empty()) {
      std::printf("frame %ld skipped: %s\n", index, why.c_str());
      continue;
    }
    last = rec.left.detection;
    char lb[32], rb[32];
    std::snprintf(lb, sizeof(lb), "/left_%03zu.png", lf.size());
    std::snprintf(rb, sizeof(rb), "/right_%03zu.png", rf.size());
    lf.push_back(o.capture_dir + lb);
    rf.push_back(o.capture_dir + rb);
    if (!cv::imwrite(lf.back(), l) || !cv::imwrite(rf.back(), r))
      Fail("cannot write '" + lf.back() + "'");
    std::printf("frame %ld kept as pair %zu of %d\n", index, lf.size(), o.count);
    std::fflush(stdout);
  }
  std::printf("captured %zu pairs into %s\n", lf.size(), o.capture_dir.c_str());
  if (o.output.empty()) return lf.empty() ? 1 : 0;
  size_t k = 0;
  return Calibrate(o, *board, [&](std::string* name, cv::Mat* lm, cv::Mat* rm) {
    if (k == lf.size()) return false;
    *name = lf[k];
    *lm = ReadGray(lf[k]);
    *rm = ReadGray(rf[k]);
    ++k;
    return true;
  });
}
