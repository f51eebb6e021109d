// End-to-end acceptance of the measuring chain (issue 3): two virtual rig cameras on one
// calibration and trajectory -> arucostereo -> stereotriangulate -> posesink, non-live, compared
// with the rig's ground truth; and bad input that must end in a clear element error.
#include <glib/gstdio.h>

#include <fstream>
#include <sstream>

#include "geometry/body.h"
#include "geometry/calibration.h"
#include "render/trajectory.h"
#include "sgtest.h"
#include "tracking_chain.h"

namespace {

constexpr int kFrames = 100;

sgtrack::ChainOptions Options(const std::string &dir) {
  sgtrack::ChainOptions o;
  o.calibration = SgSourcePath("data/virtual-cell/calibration.yml");
  o.dir = dir;
  o.frames = kFrames;
  return o;
}

std::string Join(const std::vector<std::string> &v) {
  std::string s;
  for (const std::string &x : v) s += x + "\n";
  return s;
}

std::string Ids(const std::set<int> &ids) {
  std::string s;
  for (int i : ids) s += std::to_string(i) + " ";
  return s;
}

void RemoveDir(const std::string &dir) {
  GDir *d = g_dir_open(dir.c_str(), 0, nullptr);
  if (!d) return;
  while (const gchar *n = g_dir_read_name(d)) g_remove((dir + "/" + n).c_str());
  g_dir_close(d);
  g_rmdir(dir.c_str());
}

// Runs the chain and checks it reached EOS without an error.
void RunClean(const sgtrack::ChainOptions &o, sgtrack::ChainRun *run) {
  ck_assert(sgtrack::RunChain(o, run));
  ck_assert_msg(run->errors.empty(), "errors:\n%s", Join(run->errors).c_str());
  ck_assert_msg(run->eos, "no EOS");
  ck_assert(!run->branches.empty());
}

// Bounds about 2-3x the figures measured on these deterministic runs (issue 15; issue 3's
// acceptance bounds were 0.05 mm and 0.1 deg). Position and rotation RMS measured: single marker
// 0.0053 mm / 0.0047 deg (clutter 0.0053 / 0.0050), body 0.0041 / 0.0054, turn 0.025 / 0.037.
struct Bound {
  double pos_mm, rot_deg;
};
constexpr Bound kSingleBound{0.012, 0.012};
constexpr Bound kBodyBound{0.010, 0.012};
constexpr Bound kTurnBound{0.06, 0.08};

void AssertAccurate(const sgtrack::Accuracy &a, const Bound &b) {
  ck_assert_msg(a.pos_rms_mm < b.pos_mm, "position RMS %.4f mm (bound %.4f)", a.pos_rms_mm,
                b.pos_mm);
  ck_assert_msg(a.rot_rms_deg < b.rot_deg, "rotation RMS %.4f deg (bound %.4f)", a.rot_rms_deg,
                b.rot_deg);
}

// The marker's corners projected by hand (pinhole and OpenCV's 5-term distortion written out
// here, not lib/render's camera model) from the ground truth, against the corners the detector
// reported: the renderer and the detector agree with plain optics.
struct Projection {
  std::mutex mu;
  std::vector<sg::StereoObservation> obs;
};

std::array<double, 2> Project(const cv::Matx33d &m, const cv::Mat &d, const Eigen::Vector3d &x) {
  const double a = x.x() / x.z(), b = x.y() / x.z();
  const double k1 = d.at<double>(0), k2 = d.at<double>(1), p1 = d.at<double>(2),
               p2 = d.at<double>(3), k3 = d.total() > 4 ? d.at<double>(4) : 0.0;
  const double r2 = a * a + b * b;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  const double ad = a * radial + 2 * p1 * a * b + p2 * (r2 + 2 * a * a);
  const double bd = b * radial + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b;
  return {m(0, 0) * ad + m(0, 1) * bd + m(0, 2), m(1, 1) * bd + m(1, 2)};
}

// RMS and max corner distance (px) of every observed corner of marker 0 from the hand projection.
std::array<double, 2> CornerErrorPx(const Projection &pr, const std::string &truth_csv,
                                    const sg::StereoCalibration &c, double size_mm) {
  std::map<uint64_t, sg::PoseRow> truth;
  for (const sg::PoseRow &r : sg::ReadPoseCsv(truth_csv)) truth[r.t_ns] = r;
  const double h = size_mm / 2;
  const Eigen::Vector3d corner[4] = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  Eigen::Matrix3d r_lr;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r_lr(i, j) = c.R(i, j);
  const Eigen::Vector3d t_lr(c.T[0], c.T[1], c.T[2]);
  double sq = 0, worst = 0;
  size_t n = 0;
  for (const sg::StereoObservation &o : pr.obs) {
    const auto it = truth.find(o.pts_ns);
    ck_assert_msg(it != truth.end(), "observation at %llu ns has no truth row",
                  (unsigned long long)o.pts_ns);
    const sg::PoseRow &t = it->second;
    const Eigen::Quaterniond q(t.orientation.w, t.orientation.x, t.orientation.y, t.orientation.z);
    const Eigen::Vector3d p(t.position_mm.x, t.position_mm.y, t.position_mm.z);
    for (int v = 0; v < 2; ++v) {
      for (const sg::MarkerObservation &m : (v == 0 ? o.left : o.right).markers) {
        ck_assert_int_eq(m.id, 0);
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector3d xl = q * corner[k] + p;
          const auto uv = v == 0 ? Project(c.M1, c.D1, xl) : Project(c.M2, c.D2, r_lr * xl + t_lr);
          const double e = std::hypot(m.corners[k].x - uv[0], m.corners[k].y - uv[1]);
          sq += e * e;
          worst = std::max(worst, e);
          ++n;
        }
      }
    }
  }
  ck_assert_uint_gt(n, 0);
  return {std::sqrt(sq / n), worst};
}

void AssertContains(const std::string &text, const std::string &part) {
  ck_assert_msg(text.find(part) != std::string::npos, "'%s' not in: %s", part.c_str(),
                text.c_str());
}

// Runs the chain, checks it reached EOS cleanly and returns the accuracy against the truth.
sgtrack::Accuracy RunAndCompare(const sgtrack::ChainOptions &o, sgtrack::ChainRun *run) {
  RunClean(o, run);
  const sgtrack::Accuracy a = sgtrack::Compare(sgtrack::TruthPath(o), sgtrack::PosePath(o, 0));
  const sgtrack::BranchRecord &b = *run->branches[0];
  std::printf(
      "%s: %zu poses (%zu valid of %zu visible, %.1f %%), position RMS %.4f mm (max %.4f, bias "
      "%.4f %.4f %.4f), rotation RMS %.4f deg (max %.4f), ids seen: %s, used: %s, %.1f s\n",
      o.body.empty() ? "single marker" : "body", a.rows, a.valid, a.truth_visible,
      100 * a.tracked_fraction(), a.pos_rms_mm, a.pos_max_mm, a.pos_bias_mm.x(), a.pos_bias_mm.y(),
      a.pos_bias_mm.z(), a.rot_rms_deg, a.rot_max_deg, Ids(b.observed_ids).c_str(),
      Ids(b.pose_ids).c_str(), run->wall_s);
  std::fflush(stdout);
  // Every frame pair reached the CSV, one row per pair, every valid row at a truth time.
  ck_assert_uint_eq(a.rows, o.frames);
  ck_assert_uint_eq(b.poses, o.frames);
  ck_assert_uint_eq(a.unmatched, 0);
  ck_assert_uint_eq(a.truth_visible, o.frames);
  return a;
}

}  // namespace

// 50 mm marker on the figure-eight (0.7-0.8 m, +-25 deg rotations), the rig's default noise;
// rig_props adds e.g. a cluttered background.
static void SingleMarker(const std::string &rig_props) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.rig_props = rig_props;
  Projection pr;
  o.on_built = [&pr](GstElement *pipe) {
    GstElement *det = gst_bin_get_by_name(GST_BIN(pipe), "det0");
    GstPad *src = gst_element_get_static_pad(det, "src");
    gst_pad_add_probe(
        src, GST_PAD_PROBE_TYPE_BUFFER,
        [](GstPad *, GstPadProbeInfo *info, gpointer data) {
          auto *pr = static_cast<Projection *>(data);
          GstMapInfo map;
          GstBuffer *buf = GST_PAD_PROBE_INFO_BUFFER(info);
          if (buf && gst_buffer_map(buf, &map, GST_MAP_READ)) {
            sg::StereoObservation obs;
            std::string err;
            if (sg::Decode(map.data, map.size, &obs, &err)) {
              std::lock_guard<std::mutex> lock(pr->mu);
              pr->obs.push_back(obs);
            }
            gst_buffer_unmap(buf, &map);
          }
          return GST_PAD_PROBE_OK;
        },
        &pr, nullptr);
    gst_object_unref(src);
    gst_object_unref(det);
  };
  sgtrack::ChainRun run;
  const sgtrack::Accuracy a = RunAndCompare(o, &run);
  ck_assert_msg(a.tracked_fraction() >= 0.99, "tracked %.3f", a.tracked_fraction());
  AssertAccurate(a, kSingleBound);
  ck_assert_uint_eq(pr.obs.size(), kFrames);
  // Measured 0.016 px RMS, 0.065 px at most.
  const auto px = CornerErrorPx(pr, sgtrack::TruthPath(o), sg::LoadStereoCalibration(o.calibration),
                                o.marker_size);
  std::printf("corners against the hand projection: RMS %.4f px, max %.4f px\n", px[0], px[1]);
  ck_assert_msg(px[0] < 0.04 && px[1] < 0.15,
                "corners off the projection: RMS %.4f px, max %.4f px", px[0], px[1]);
  // No false marker: the detector reported only the rendered id (0), and the pose used it.
  const sgtrack::BranchRecord &b = *run.branches[0];
  ck_assert_msg(b.observed_ids == std::set<int>{0}, "ids seen: %s", Ids(b.observed_ids).c_str());
  ck_assert_msg(b.pose_ids == std::set<int>{0}, "ids used: %s", Ids(b.pose_ids).c_str());
  // The stats say the pairs were all complete (non-live: nothing dropped, no timeout).
  ck_assert(b.final_stats != nullptr);
  ck_assert_uint_eq(sgtrack::StatU64(b.final_stats, "pairs"), kFrames);
  ck_assert_uint_eq(sgtrack::StatU64(b.final_stats, "dropped-left"), 0);
  ck_assert_uint_eq(sgtrack::StatU64(b.final_stats, "dropped-right"), 0);
  RemoveDir(dir);
}

GST_START_TEST(test_single_marker_figure8) { SingleMarker(""); }
GST_END_TEST;

GST_START_TEST(test_single_marker_clutter) { SingleMarker("clutter=true random-seed=3"); }
GST_END_TEST;

// The three-face body of data/virtual-cell/body.yml: every visible face joins one fit.
GST_START_TEST(test_body_figure8) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.body = SgSourcePath("data/virtual-cell/body.yml");
  sgtrack::ChainRun run;
  const sgtrack::Accuracy a = RunAndCompare(o, &run);
  ck_assert_msg(a.tracked_fraction() >= 0.99, "tracked %.3f", a.tracked_fraction());
  AssertAccurate(a, kBodyBound);
  const sgtrack::BranchRecord &b = *run.branches[0];
  const std::set<int> body_ids = {1, 2, 3};
  for (int id : b.observed_ids)
    ck_assert_msg(body_ids.count(id), "false marker %d (seen: %s)", id,
                  Ids(b.observed_ids).c_str());
  ck_assert_msg(b.pose_ids == b.stereo_ids, "ids used: %s, seen in both views: %s",
                Ids(b.pose_ids).c_str(), Ids(b.stereo_ids).c_str());
  RemoveDir(dir);
}
GST_END_TEST;

// The body turns about its vertical axis from its front face (id 1) to a side face (id 2):
// tracking hands over from one face to the other. Every pair in which a body marker is seen
// in both views gives a valid, accurate pose made of exactly those markers.
GST_START_TEST(test_body_turn) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.body = SgSourcePath("data/virtual-cell/body.yml");
  const sg::TrajectoryFrame frame =
      sg::MakeTrajectoryFrame(sg::LoadStereoCalibration(o.calibration), sg::LoadBody(o.body));
  const std::string csv = dir + "/turn.csv";
  {
    sg::PoseCsvWriter w(csv);
    const double b_deg[2] = {0.0, 75.0};
    for (int k = 0; k < 2; ++k) {
      const sg::BodyPose p =
          sg::MakeTrajectory("static:b=" + std::to_string(b_deg[k]), frame)->At(0);
      sg::PoseRow row;
      row.t_ns = k * (o.frames - 1) * (GST_SECOND / 50);
      row.valid = true;
      row.position_mm = {p.position_mm.x(), p.position_mm.y(), p.position_mm.z()};
      row.orientation = {p.orientation.w(), p.orientation.x(), p.orientation.y(),
                         p.orientation.z()};
      ck_assert(w.Write(row));
    }
  }
  o.trajectory = "csv:" + csv;
  sgtrack::ChainRun run;
  const sgtrack::Accuracy a = RunAndCompare(o, &run);
  const sgtrack::BranchRecord &b = *run.branches[0];
  std::printf("turn: %zu pairs with a marker in both views, %zu valid poses\n", b.stereo_pairs,
              b.valid_poses);
  ck_assert_msg(b.pose_ids == (std::set<int>{1, 2}), "ids used: %s", Ids(b.pose_ids).c_str());
  ck_assert_msg(b.stereo_ids == b.pose_ids, "seen in both views: %s", Ids(b.stereo_ids).c_str());
  ck_assert_uint_eq(b.valid_poses, b.stereo_pairs);
  ck_assert_uint_eq(a.valid, b.valid_poses);
  // Most of the turn has a face in both views (the gap is where each camera sees another face).
  ck_assert_msg(a.valid >= static_cast<size_t>(o.frames) * 3 / 4, "only %zu valid", a.valid);
  AssertAccurate(a, kTurnBound);
  for (int id : b.observed_ids) ck_assert_msg(id >= 1 && id <= 3, "false marker %d", id);
  RemoveDir(dir);
}
GST_END_TEST;

// Live (is-live=true): both cameras' PTS are the exposure times of the truth CSV (frame x
// period, identical for left and right), so every pose lands on a truth row; and the same
// frames non-live give the same poses.
GST_START_TEST(test_live_timestamps) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.frames = 25;
  o.live = true;
  sgtrack::ChainRun run;
  RunClean(o, &run);
  ck_assert_uint_eq(run.first_pts[0], 0);
  ck_assert_uint_eq(run.first_pts[1], 0);
  const sgtrack::Accuracy a = sgtrack::Compare(sgtrack::TruthPath(o), sgtrack::PosePath(o, 0));
  const sgtrack::BranchRecord &b = *run.branches[0];
  gchar *stats = b.final_stats ? gst_structure_to_string(b.final_stats) : g_strdup("none");
  std::printf("live: %zu poses, %zu valid, %lu pairs, %.1f s\nfinal stats: %s\n", a.rows, a.valid,
              (unsigned long)sgtrack::StatU64(b.final_stats, "pairs"), run.wall_s, stats);
  g_free(stats);
  ck_assert_uint_eq(a.unmatched, 0);
  // Live pairs that time out are invalid rows, never wrong ones: every frame has its row, and
  // the valid ones are as accurate as non-live and identical to them (below). How many are valid
  // is the machine's doing (the rig renders in real time: 6 and 1 of 25 at a load of 19-27 on
  // the shared 2-core box), so no fraction is asserted.
  ck_assert_uint_eq(a.rows, o.frames);
  ck_assert_uint_gt(a.valid, 0);
  AssertAccurate(a, kSingleBound);

  // Replay equals live: the same chain on the same rig non-live (as fast as it goes, nothing can
  // time out) gives, for every pair the live run tracked, the very same pose.
  const std::string dir2 = SgTempDir();
  sgtrack::ChainOptions o2 = Options(dir2);
  o2.frames = o.frames;
  sgtrack::ChainRun run2;
  RunClean(o2, &run2);
  std::map<uint64_t, sg::PoseRow> replay;
  for (const sg::PoseRow &r : sg::ReadPoseCsv(sgtrack::PosePath(o2, 0))) replay[r.t_ns] = r;
  ck_assert_uint_eq(replay.size(), o.frames);
  size_t same = 0;
  for (const sg::PoseRow &r : sg::ReadPoseCsv(sgtrack::PosePath(o, 0))) {
    if (!r.valid) continue;
    const auto it = replay.find(r.t_ns);
    ck_assert_msg(it != replay.end() && it->second.valid, "live pose at %llu ns not replayed",
                  (unsigned long long)r.t_ns);
    const sg::PoseRow &q = it->second;
    ck_assert_msg(r.position_mm.x == q.position_mm.x && r.position_mm.y == q.position_mm.y &&
                      r.position_mm.z == q.position_mm.z && r.orientation.w == q.orientation.w &&
                      r.orientation.x == q.orientation.x && r.orientation.y == q.orientation.y &&
                      r.orientation.z == q.orientation.z,
                  "at %llu ns live %.6f %.6f %.6f, replay %.6f %.6f %.6f",
                  (unsigned long long)r.t_ns, r.position_mm.x, r.position_mm.y, r.position_mm.z,
                  q.position_mm.x, q.position_mm.y, q.position_mm.z);
    ++same;
  }
  std::printf("live = replay: %zu poses identical\n", same);
  ck_assert_uint_eq(same, a.valid);
  RemoveDir(dir2);
  RemoveDir(dir);
}
GST_END_TEST;

// Runs a chain that must fail and returns the error texts.
static std::string ExpectError(const sgtrack::ChainOptions &o) {
  sgtrack::ChainRun run;
  ck_assert(sgtrack::RunChain(o, &run, 60));
  ck_assert_msg(!run.errors.empty(), "no error on the bus");
  ck_assert_msg(run.errors[0].rfind("timeout", 0) != 0, "no error, only a timeout");
  ck_assert_msg(!run.eos, "reached EOS despite the error");
  std::printf("error: %s\n", run.errors[0].c_str());
  return Join(run.errors);
}

// stereotriangulate's calibration is for another resolution than the frames.
GST_START_TEST(test_calibration_size_mismatch) {
  const std::string dir = SgTempDir();
  std::ifstream in(SgSourcePath("data/virtual-cell/calibration.yml"));
  std::stringstream text;
  text << in.rdbuf();
  std::string yml = text.str();
  const size_t w = yml.find("image_width");
  ck_assert(w != std::string::npos);
  const size_t eol = yml.find('\n', w);
  yml.replace(w, eol - w, "image_width: 1280");
  const std::string wrong = dir + "/calibration-1280.yml";
  std::ofstream(wrong) << yml;

  sgtrack::ChainOptions o = Options(dir);
  o.frames = 5;
  o.pose_calibration = wrong;
  const std::string err = ExpectError(o);
  AssertContains(err, "tri0: Wrong calibration for this stream");
  AssertContains(err, "1280");
  AssertContains(err, "calibration-1280.yml");
  RemoveDir(dir);
}
GST_END_TEST;

GST_START_TEST(test_missing_body) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.frames = 5;
  const std::string missing = dir + "/no-such-body.yml";
  o.trackers[0].pose_props = "body=\"" + missing + "\"";
  const std::string err = ExpectError(o);
  AssertContains(err, "tri0: Cannot use the marker body");
  AssertContains(err, missing);
  RemoveDir(dir);
}
GST_END_TEST;

// The left camera delivers RGB (caps set only once the pipeline is built, as a camera or a
// recording would announce them at run time): refused with the fix in the message.
GST_START_TEST(test_wrong_format) {
  const std::string dir = SgTempDir();
  sgtrack::ChainOptions o = Options(dir);
  o.frames = 5;
  o.left_source = "appsrc name=bad format=time";
  o.on_built = [](GstElement *pipe) {
    GstElement *src = gst_bin_get_by_name(GST_BIN(pipe), "bad");
    GstCaps *caps =
        gst_caps_from_string("video/x-raw,format=RGB,width=1920,height=1200,framerate=50/1");
    g_object_set(src, "caps", caps, NULL);
    gst_caps_unref(caps);
    GstBuffer *buf = gst_buffer_new_allocate(nullptr, 1920 * 1200 * 3, nullptr);
    gst_buffer_memset(buf, 0, 128, 1920 * 1200 * 3);
    GST_BUFFER_PTS(buf) = 0;
    GST_BUFFER_DURATION(buf) = GST_SECOND / 50;
    GstFlowReturn ret;
    g_signal_emit_by_name(src, "push-buffer", buf, &ret);
    gst_buffer_unref(buf);
    g_signal_emit_by_name(src, "end-of-stream", &ret);
    gst_object_unref(src);
  };
  const std::string err = ExpectError(o);
  AssertContains(err, "det0: sink_left: arucostereo needs video/x-raw,format=GRAY8, got");
  AssertContains(err, "RGB");
  AssertContains(err, "videoconvert");
  RemoveDir(dir);
}
GST_END_TEST;

static Suite *tracking_suite() {
  Suite *s = suite_create("tracking");
  TCase *tc = tcase_create("chain");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, test_single_marker_figure8);
  tcase_add_test(tc, test_single_marker_clutter);
  tcase_add_test(tc, test_body_figure8);
  tcase_add_test(tc, test_body_turn);
  tcase_add_test(tc, test_live_timestamps);
  tcase_add_test(tc, test_calibration_size_mismatch);
  tcase_add_test(tc, test_missing_body);
  tcase_add_test(tc, test_wrong_format);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(tracking);
