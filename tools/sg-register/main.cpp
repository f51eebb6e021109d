// sg-register: camera-to-robot-base registration with a marker on the flange (docs/calibration.md).
//
//   sg-register listen  answers the controller's RSI telegrams with zero corrections while the KRL
//                       program krl/sg_register.src drives the flange through its stops, and logs
//                       RIst of every answered telegram to a pose CSV (lib/robot/answerer.h, the
//                       answering loop rsisink uses);
//   sg-register solve   finds the stops in that log and in the tracked marker log (posesink CSV),
//                       pairs them in order, solves base <- camera and flange <- marker
//                       (lib/calib/registration_solver.h), prints the residuals and writes the
//                       registration file rsisink loads (registration=FILE).
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "calib/registration_log.h"
#include "calib/registration_solver.h"
#include "core/kuka_rotation.h"
#include "core/pose_csv.h"
#include "robot/answerer.h"
#include "robot/registration.h"

namespace {

const char kUsage[] =
    "Usage: sg-register listen --config RSI.xml --output ROBOT.csv [options]\n"
    "       sg-register solve --robot ROBOT.csv --marker MARKER.csv --output REG.yml [options]\n"
    "\n"
    "Camera-to-robot-base registration with an ArUco marker on the flange.\n"
    "\n"
    "listen: be the RSI sensor while krl/sg_register.src moves the flange through its stops:\n"
    "answer every <Rob> telegram at once with zero corrections (the robot only follows its\n"
    "program) and log RIst (base <- flange, mm / deg) to a pose CSV (t_ns = this computer's\n"
    "monotonic clock). Meanwhile the tracking pipeline logs the marker with posesink.\n"
    "  --config FILE         RSI configuration XML (SEND must contain DEF_RIst)\n"
    "  --address IP          bind address (default: IP_NUMBER of the XML)\n"
    "  --port N              bind port (default: PORT of the XML)\n"
    "  --controller IP       accept telegrams only from this address (default 127.0.0.1)\n"
    "  --output FILE.csv     the RIst log\n"
    "  --seconds S           stop after S seconds (default: until Ctrl-C, or 10 s of silence\n"
    "                        after the first telegram)\n"
    "\n"
    "solve: find the stops in both logs (stand-stills of at least --min-stop s), pair them in\n"
    "order, solve base <- camera and flange <- marker, print the residuals per stop and write\n"
    "the registration (R, T: x_base = R x_camera + T, T mm) for rsisink's registration=FILE.\n"
    "  --robot FILE.csv      RIst log (sg-register listen, or krc4-sim --csv)\n"
    "  --marker FILE.csv     marker poses in the left camera frame (posesink location=...)\n"
    "  --output FILE.yml     registration file to write\n"
    "  --flange-output FILE  also write flange <- marker (R, T) there\n"
    "  --min-stop S          shortest stand-still that counts as a stop (default 0.5 s)\n"
    "  --tolerance-mm MM     motion within a stop: robot (default 0.05) ...\n"
    "  --marker-tolerance-mm MM   ... and tracked marker (default 0.5)\n"
    "  --lever-mm MM         weight of orientation residuals, mm per radian (default 50)\n"
    "\n"
    "  -h, --help            this text\n"
    "Exit status: 0 on success, 1 on bad input or a failed solve, 2 on bad options.\n";

[[noreturn]] void UsageError(const std::string& m) {
  std::fprintf(stderr, "sg-register: %s (see --help)\n", m.c_str());
  std::exit(2);
}
[[noreturn]] void Fail(const std::string& m) {
  std::fprintf(stderr, "sg-register: error: %s\n", m.c_str());
  std::exit(1);
}

double Num(const std::string& opt, const char* v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (*v == '\0' || *end != '\0' || !std::isfinite(x) || x < lo || x > hi)
    UsageError(opt + " needs a number from " + std::to_string(lo) + " to " + std::to_string(hi));
  return x;
}

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

int Listen(int argc, char** argv) {
  sg::AnswererSettings s;
  std::string output;
  double seconds = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "--config")
      s.config_path = value();
    else if (a == "--address")
      s.address = value();
    else if (a == "--port")
      s.port = static_cast<int>(Num(a, value(), 0, 65535));
    else if (a == "--controller")
      s.controller = value();
    else if (a == "--output")
      output = value();
    else if (a == "--seconds")
      seconds = Num(a, value(), 0.1, 1e6);
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else
      UsageError("unknown option '" + a + "'");
  }
  if (s.config_path.empty() || output.empty()) UsageError("listen needs --config and --output");
  // Zero corrections (the robot only follows its program): no engage input, so the answerer is
  // never engaged and Guidance holds its session-start zero; no status bits either.
  s.engage_input.clear();
  s.status_output.clear();
  // A calibration tool: it ran without SCHED_FIFO and mlockall and needs neither.
  s.realtime = false;
  s.lock_memory = false;
  s.capture_send = "RIst";  // base <- flange

  // Samples come from the answerer's housekeeping thread; this thread writes the CSV.
  std::mutex mu;
  std::vector<sg::CycleSample> pending, batch;
  sg::RsiAnswerer answerer;
  answerer.SetSettings(s);
  answerer.SetLog([](sg::RsiAnswerer::LogLevel level, const std::string& m) {
    if (level != sg::RsiAnswerer::LogLevel::kInfo)
      std::fprintf(stderr, "sg-register: %s\n", m.c_str());
  });
  answerer.SetCycleSink([&](const sg::CycleSample& c) {
    std::lock_guard<std::mutex> lock(mu);
    pending.push_back(c);
  });
  try {
    answerer.Start();
  } catch (const sg::AnswererError& e) {
    Fail(e.what());
  }
  // Opened after Start() so that a bad config or a busy port leaves an earlier log untouched.
  std::unique_ptr<sg::PoseCsvWriter> csv;
  try {
    csv = std::make_unique<sg::PoseCsvWriter>(output, std::vector<std::string>{"ipoc"});
  } catch (const std::exception& e) {
    answerer.Stop();
    Fail(e.what());
  }
  csv->set_flush_every_row(false);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("listening on %s:%d for RSI telegrams from %s; logging RIst to %s\n",
              (s.address.empty() ? answerer.config().ip_number : s.address).c_str(),
              answerer.bound_port(), s.controller.empty() ? "anyone" : s.controller.c_str(),
              output.c_str());
  std::fflush(stdout);
  uint64_t n = 0;
  auto write_pending = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      batch.swap(pending);
    }
    for (const sg::CycleSample& c : batch) {
      if (!c.has_capture) continue;
      sg::PoseRow row;
      row.t_ns = static_cast<uint64_t>(c.mono_ns);
      row.valid = true;
      row.position_mm = {c.capture[0], c.capture[1], c.capture[2]};
      const Eigen::Quaterniond q =
          sg::QuaternionFromAbc({c.capture[3], c.capture[4], c.capture[5]});
      row.orientation = {q.w(), q.x(), q.y(), q.z()};
      if (!csv->Write(row, {std::to_string(c.ipoc)})) {
        answerer.Stop();
        Fail(csv->error());
      }
      ++n;
    }
    batch.clear();
  };
  const int64_t start = sg::RsiAnswerer::NowNs();
  int64_t last_rx = 0;
  uint64_t telegrams = 0;
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    write_pending();
    const int64_t now = sg::RsiAnswerer::NowNs();
    const uint64_t t = answerer.stats().telegrams;
    if (t != telegrams) {
      telegrams = t;
      last_rx = now;
    }
    if (seconds > 0 && now - start > static_cast<int64_t>(seconds * 1e9)) break;
    if (seconds <= 0 && last_rx && now - last_rx > 10'000'000'000LL) break;
  }
  answerer.Stop();  // hands on the last samples
  write_pending();
  if (!csv->Flush()) Fail(csv->error());
  const sg::AnswerStats st = answerer.stats();
  if (st.cycle_log_dropped)
    std::fprintf(stderr, "sg-register: %llu telegrams not logged (the log fell behind)\n",
                 static_cast<unsigned long long>(st.cycle_log_dropped));
  std::printf("%llu telegrams logged, %llu rejected\n", static_cast<unsigned long long>(n),
              static_cast<unsigned long long>(st.rejected));
  return n ? 0 : 1;
}

void PrintPose(const char* what, const Eigen::Isometry3d& T) {
  const sg::KukaAbc abc = sg::AbcFromRotation(T.linear());
  std::printf("%s: X %.3f Y %.3f Z %.3f mm, A %.4f B %.4f C %.4f deg\n", what, T.translation().x(),
              T.translation().y(), T.translation().z(), abc.a_deg, abc.b_deg, abc.c_deg);
}

int Solve(int argc, char** argv) {
  std::string robot, marker, output, flange_output;
  sg::StopFinderOptions ro, mo;
  ro.tolerance_mm = 0.05;
  ro.tolerance_deg = 0.05;
  ro.trim = 0;
  mo.tolerance_mm = 0.5;
  mo.tolerance_deg = 0.5;
  sg::RegistrationSolverOptions so;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "--robot")
      robot = value();
    else if (a == "--marker")
      marker = value();
    else if (a == "--output")
      output = value();
    else if (a == "--flange-output")
      flange_output = value();
    else if (a == "--min-stop")
      ro.min_duration_s = mo.min_duration_s = Num(a, value(), 0.01, 1e4);
    else if (a == "--tolerance-mm")
      ro.tolerance_mm = Num(a, value(), 0, 100);
    else if (a == "--marker-tolerance-mm")
      mo.tolerance_mm = Num(a, value(), 0, 100);
    else if (a == "--lever-mm")
      so.rotation_lever_mm = Num(a, value(), 0, 1e5);
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else
      UsageError("unknown option '" + a + "'");
  }
  if (robot.empty() || marker.empty() || output.empty())
    UsageError("solve needs --robot, --marker and --output");
  std::vector<sg::PoseRow> rrows, mrows;
  try {
    rrows = sg::ReadPoseCsv(robot);
    mrows = sg::ReadPoseCsv(marker);
  } catch (const std::exception& e) {
    Fail(e.what());
  }
  const auto rstops = sg::FindStops(rrows, ro), mstops = sg::FindStops(mrows, mo);
  std::printf("%s: %zu rows, %zu stops; %s: %zu rows, %zu stops\n", robot.c_str(), rrows.size(),
              rstops.size(), marker.c_str(), mrows.size(), mstops.size());
  sg::RegistrationSolution sol;
  std::vector<sg::RegistrationSample> samples;
  try {
    samples = sg::PairStops(rstops, mstops);
    sol = sg::SolveRegistration(samples, so);
  } catch (const sg::RegistrationSolveError& e) {
    Fail(e.what());
  }
  std::printf("per-stop residuals (marker pose predicted from the robot vs measured):\n");
  for (size_t k = 0; k < samples.size(); ++k)
    std::printf("  %-48s %7.3f mm %7.4f deg  (marker noise %.3f mm, %d samples)\n",
                samples[k].label.c_str(), sol.position_residual_mm[k], sol.rotation_residual_deg[k],
                mstops[k].spread_mm, mstops[k].samples);
  std::printf(
      "residual RMS %.3f mm (max %.3f), %.4f deg (max %.4f); %zu stops, flange turned up "
      "to %.1f deg; %d iterations\n",
      sol.rms_mm, sol.max_mm, sol.rms_deg, sol.max_deg, samples.size(), sol.rotation_spread_deg,
      sol.iterations);
  PrintPose("camera in base (base <- camera)", sol.base_from_camera);
  PrintPose("marker on flange (flange <- marker, a TOOL_DATA)", sol.flange_from_marker);
  for (const auto& w : sol.warnings) std::printf("warning: %s\n", w.c_str());
  sg::Registration reg;
  reg.rotation = sol.base_from_camera.linear();
  reg.translation_mm = sol.base_from_camera.translation();
  try {
    sg::SaveRegistration(output, reg);
    sg::LoadRegistration(output);  // what rsisink will read must load
    if (!flange_output.empty()) {
      sg::Registration f;
      f.rotation = sol.flange_from_marker.linear();
      f.translation_mm = sol.flange_from_marker.translation();
      sg::SaveRegistration(flange_output, f);
    }
  } catch (const std::exception& e) {
    Fail(e.what());
  }
  std::printf("wrote %s\n", output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) UsageError("give a command: listen or solve");
  const std::string cmd = argv[1];
  if (cmd == "-h" || cmd == "--help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (cmd == "listen") return Listen(argc, argv);
  if (cmd == "solve") return Solve(argc, argv);
  UsageError("unknown command '" + cmd + "'");
}
