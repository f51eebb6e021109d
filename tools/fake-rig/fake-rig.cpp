// fake-rig: the virtual cell's GigE stereo rig. Two Aravis fake GigE Vision cameras (serials LEFT
// and RIGHT, so `aravissrc camera-name=Aravis-Fake-LEFT` / `-RIGHT`), each in its own network
// namespace joined by a veth pair to a client namespace where the pipeline runs. Two fake cameras
// cannot share one namespace (both bind 255.255.255.255:3956). Both draw the same scene on one
// trajectory clock (rig_scene.h) and the tool writes the ground truth. --link-rate shapes each
// camera's link to a GigE rate (link_shaping.h).
#include <arv.h>
#include <fcntl.h>
#include <getopt.h>
#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/cpu_affinity.h"
#include "link_shaping.h"
#include "render/rig_scene.h"

namespace {

struct Options {
  std::string prefix = "sgcell";
  sg::RigSceneOptions scene;
  double duration_s = 0;
  int mtu = 9000;
  std::string link_rate = "off";
  uint64_t link_rate_bps = 0;  // 0: the veths carry frames at memory speed
  std::string ready_file;
  int rt_priority = 20;
  // The cameras' sending threads run on this CPU (-1: any): their network traffic (~230 MB/s
  // through the veths at 2 x 1920x1200 x 50 fps) is processed in softirqs that no real-time
  // thread can preempt; the virtual cell demo keeps it off the CPU of the RSI exchange.
  int cpu = -1;
  int stop_camera = -1;  // fault injection: this camera stops at stop_after_s
  double stop_after_s = 0;
  bool cleanup_only = false;
  bool quiet = false;
  std::vector<std::string> command;
};

const char* kUsage =
    "Usage: fake-rig [OPTION]... [-- COMMAND [ARG]...]\n"
    "\n"
    "The virtual cell's GigE stereo rig: two Aravis fake GigE Vision cameras, serials LEFT and\n"
    "RIGHT (aravissrc camera-name=Aravis-Fake-LEFT / Aravis-Fake-RIGHT), Mono8, each in its own\n"
    "network namespace PREFIX-left / PREFIX-right joined by a veth pair to the client namespace\n"
    "PREFIX-client, where the pipeline runs:\n"
    "  ip netns exec PREFIX-client sg-run pipelines/virtual-cell.pipeline\n"
    "Addresses (inside the namespaces only): left camera 198.51.100.1/30 <-> client\n"
    "198.51.100.2 (dev cam-left), right camera 198.51.100.5/30 <-> client 198.51.100.6\n"
    "(dev cam-right); lo is up in the client namespace (127.0.0.1 for rsisink <-> krc4-sim).\n"
    "Both cameras fire on multiples of the frame period of CLOCK_REALTIME, so the left and the\n"
    "right frame of one instant show the same trajectory time. Row 0 of each frame starts with a\n"
    "16-pixel stamp (exposure ns, frame index, camera; tools/fake-rig/frame_stamp.h). A frame\n"
    "shows exactly the instant it is stamped with: when its render is late it is skipped (sent\n"
    "flat grey without a stamp, as no marker) and counted. A trajectory that repeats on the\n"
    "frame grid (figure8, static) is rendered for its whole period before the cameras start\n"
    "(a few seconds), and each frame is then composed from those renders: none is skipped.\n"
    "\n"
    "With COMMAND, runs it in the client namespace once the cameras are up, then removes\n"
    "everything and exits with COMMAND's status. Without, runs until SIGINT/SIGTERM or\n"
    "--duration. Namespaces left behind by a crashed run are removed at start (or --cleanup).\n"
    "Needs root (network namespaces). Without root, use the in-process Fake interface instead:\n"
    "  sg-run --fake-rig pipelines/virtual-cell.pipeline CAMERA_LEFT=Fake_1 CAMERA_RIGHT=Fake_1\n"
    "\n"
    "Options:\n"
    "  --prefix NAME        namespace name prefix (default sgcell)\n"
    "  --scene NAME         what the cameras draw: marker (default: the marker body seen by\n"
    "                       each camera of the calibrated pair, lib/render) or pattern (a\n"
    "                       ramp a test can check pixel by pixel, frame_stamp.h)\n"
    "  --calibration FILE   stereo calibration YAML; its image size is the cameras' size\n"
    "                       (default data/virtual-cell/calibration.yml)\n"
    "  --body FILE          marker body YAML (default data/virtual-cell/body.yml)\n"
    "  --trajectory SPEC    the body's motion, lib/render/trajectory.h: figure8[:period=8,...],\n"
    "                       static[:x=..], hand[:random-seed=..], csv:FILE (default figure8)\n"
    "  --hide START:SECONDS hide the marker from both cameras from START for SECONDS\n"
    "                       (trajectory time, s); may be repeated\n"
    "  --noise DN           sensor noise, Gaussian sigma in grey levels (default 1)\n"
    "  --random-seed N      seed of the sensor noise (default 1; --seed is its old name)\n"
    "  --supersample N      render samples per pixel along each axis, 1..16 (default 4: the\n"
    "                       renderer's 8 costs about 2x the time per frame on this machine)\n"
    "  --width PX           pattern scene: image width (default 1920)\n"
    "  --height PX          pattern scene: image height (default 1200)\n"
    "  --fps HZ             frame rate (default 50)\n"
    "  --no-stamp           do not write the frame stamp into row 0\n"
    "  --truth FILE         ground-truth pose CSV, one row per instant a camera fired (t_ns =\n"
    "                       exposure, CLOCK_REALTIME ns; columns t_ns,valid,x,y,z,a,b,c,qw,qx,\n"
    "                       qy,qz,frame,t_traj_ns,mono_ns,skipped; mm, degrees, body in the left\n"
    "                       camera frame; mono_ns = the same instant on CLOCK_MONOTONIC, the\n"
    "                       clock of GStreamer pipelines and of krc4-sim's IPOC; skipped: bit 0\n"
    "                       left, bit 1 right, that camera's frame was skipped)\n"
    "  --epoch-ns NS        trajectory time zero, CLOCK_REALTIME ns (default: the first frame)\n"
    "  --duration S         stop after S seconds (default: run until a signal)\n"
    "  --mtu BYTES          veth MTU (default 9000: jumbo frames, aravissrc packet-size 8192)\n"
    "  --link-rate RATE     shape each camera's link to RATE in the camera -> client direction,\n"
    "                       as a GigE link: tc's bit rate (1gbit, 10gbit, 500mbit) or off\n"
    "                       (default off: frames arrive at memory speed, ~5 ms after exposure).\n"
    "                       A tbf qdisc on the camera's side (rate with 24 bytes of Ethernet\n"
    "                       overhead a packet, burst two packets, a queue of two frames): at\n"
    "                       1gbit a 1920x1200 frame with packet-size 8192 takes ~18.6 ms. The\n"
    "                       final line gives each link's packets, qdisc drops and UDP send\n"
    "                       errors (tools/fake-rig/link_shaping.h)\n"
    "  --ready-file FILE    create FILE once the cameras are up (for scripts); removed at exit\n"
    "  --rt-priority N      SCHED_FIFO priority of the cameras' sending threads, so frames leave\n"
    "                       on time on a busy host as from a real camera (default 20, 0 = off)\n"
    "  --cpu N              run the cameras' sending threads on CPU N (default -1 = any):\n"
    "                       their network traffic is processed in softirqs no real-time thread\n"
    "                       preempts; keep rsisink (cpu-affinity) and krc4-sim (--cpu) on\n"
    "                       another CPU\n"
    "  --stop-camera SIDE:S fault injection: camera left or right stops S seconds after start\n"
    "  --cleanup            remove the namespaces of PREFIX (from a crashed run) and exit\n"
    "  --quiet              no status line every second\n"
    "  -h, --help           this help\n"
    "\n"
    "Exit status: 0 on success (or COMMAND's status), 1 on a runtime error, 2 on bad usage,\n"
    "3 when network namespaces cannot be made (not root).\n";

volatile sig_atomic_t g_stop = 0;

int Run(const std::vector<std::string>& argv, bool quiet_errors = false) {
  pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    if (quiet_errors) {
      int fd = open("/dev/null", O_WRONLY);
      if (fd >= 0) dup2(fd, 2);
    }
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool NetnsExists(const std::string& name) {
  struct stat st;
  return stat(("/run/netns/" + name).c_str(), &st) == 0;
}

class Namespaces {
 public:
  explicit Namespaces(std::string prefix) : prefix_(std::move(prefix)) {}
  std::string client() const { return prefix_ + "-client"; }
  std::string camera(int i) const { return prefix_ + (i ? "-right" : "-left"); }

  void RemoveAll() {
    for (const std::string& ns : {camera(0), camera(1), client()})
      if (NetnsExists(ns)) Run({"ip", "netns", "del", ns}, true);
  }

  // Throws std::runtime_error naming the failing command.
  void Create(int mtu) {
    Must({"ip", "netns", "add", client()});
    Must({"ip", "-n", client(), "link", "set", "lo", "up"});
    const char* cam_addr[2] = {"198.51.100.1/30", "198.51.100.5/30"};
    const char* cli_addr[2] = {"198.51.100.2/30", "198.51.100.6/30"};
    const char* cli_dev[2] = {"cam-left", "cam-right"};
    for (int i = 0; i < 2; ++i) {
      Must({"ip", "netns", "add", camera(i)});
      Must({"ip", "-n", camera(i), "link", "set", "lo", "up"});
      Must({"ip", "link", "add", "cam0", "netns", camera(i), "mtu", std::to_string(mtu), "type",
            "veth", "peer", "name", cli_dev[i], "netns", client(), "mtu", std::to_string(mtu)});
      Must({"ip", "-n", camera(i), "addr", "add", cam_addr[i], "dev", "cam0"});
      Must({"ip", "-n", client(), "addr", "add", cli_addr[i], "dev", cli_dev[i]});
      Must({"ip", "-n", camera(i), "link", "set", "cam0", "up"});
      Must({"ip", "-n", client(), "link", "set", cli_dev[i], "up"});
    }
  }

  // Each camera's cam0 egress (camera -> client) through `p` (link_shaping.h).
  void Shape(const sg::TbfParams& p) {
    for (int i = 0; i < 2; ++i) Must(sg::TbfCommand(camera(i), "cam0", p));
  }

 private:
  void Must(const std::vector<std::string>& argv) {
    if (Run(argv) != 0) {
      std::string cmd;
      for (auto& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
      throw std::runtime_error("'" + cmd + "' failed");
    }
  }
  std::string prefix_;
};

struct Camera {
  sg::RigScene* scene = nullptr;
  int index = 0;
  ArvGvFakeCamera* gv = nullptr;
  bool warned_format = false;
  int rt_priority = 0;  // SCHED_FIFO for the camera's sending thread (0 = leave it)
  int cpu = -1;         // the CPU of the camera's sending thread (-1 = any)
  bool rt_done = false;
};

void FillPattern(ArvBuffer* buffer, void* data, guint32, guint32, ArvPixelFormat pixel_format) {
  auto* cam = static_cast<Camera*>(data);
  if (!cam->rt_done) {
    // This is Aravis's camera thread (it fills, then sends): a real camera's timing does not
    // depend on the host's load, so keep this one's off the scheduler's queue too.
    cam->rt_done = true;
    if (cam->cpu >= 0 && sg::PinThisThread(cam->cpu) != 0)
      std::fprintf(stderr, "fake-rig: camera %d: CPU %d refused; any CPU\n", cam->index, cam->cpu);
    if (cam->rt_priority > 0) {
      sched_param sp{};
      sp.sched_priority = cam->rt_priority;
      if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0)
        std::fprintf(stderr, "fake-rig: camera %d: SCHED_FIFO refused; normal scheduling\n",
                     cam->index);
    }
  }
  if (pixel_format != ARV_PIXEL_FORMAT_MONO_8) {
    if (!cam->warned_format)
      std::fprintf(stderr, "fake-rig: camera %d: only Mono8 is drawn (PixelFormat 0x%08x)\n",
                   cam->index, pixel_format);
    cam->warned_format = true;
    return;
  }
  // arv_buffer_get_data reports the received size (0 here); the image is width x height.
  size_t unused;
  auto* pixels = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &unused)));
  const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
  if (!pixels || w <= 0 || h <= 0) return;
  const uint64_t woke_ns = arv_buffer_get_timestamp(buffer);
  cam->scene->Draw(cam->index, woke_ns, pixels, w, h, w);
  // The frame's timestamp is its exposure instant, as a real camera latches it, not the moment
  // this thread woke: with both cameras' threads on one CPU, one waits for the other's drawing.
  arv_buffer_set_timestamp(buffer, cam->scene->ExposureNs(woke_ns));
}

// The fake camera binds its sockets, and starts its thread, in the calling thread's network
// namespace: create it from a thread that has joined the camera's namespace.
ArvGvFakeCamera* CreateCameraInNamespace(const std::string& ns, const char* serial,
                                         std::string* error) {
  ArvGvFakeCamera* result = nullptr;
  std::thread t([&] {
    int fd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) {
      *error = "cannot enter network namespace " + ns + ": " + std::strerror(errno);
      if (fd >= 0) close(fd);
      return;
    }
    close(fd);
    result = arv_gv_fake_camera_new("cam0", serial);
    if (!result || !arv_gv_fake_camera_is_running(result)) {
      *error = std::string("fake camera ") + serial + " did not start in " + ns;
      if (result) g_object_unref(result);
      result = nullptr;
    }
  });
  t.join();
  return result;
}

bool ParseDouble(const char* s, double* out) {
  char* end;
  errno = 0;
  *out = std::strtod(s, &end);
  return errno == 0 && end != s && *end == '\0';
}

int ParseArgs(int argc, char** argv, Options* o) {
  enum {
    kPrefix = 1000,
    kCalib,
    kBody,
    kTraj,
    kHide,
    kNoise,
    kSeed,
    kSuper,
    kRt,
    kCpu,
    kStop,
    kWidth,
    kHeight,
    kFps,
    kScene,
    kNoStamp,
    kTruth,
    kEpoch,
    kDuration,
    kMtu,
    kLinkRate,
    kReady,
    kCleanup,
    kQuiet
  };
  static const option longopts[] = {{"prefix", required_argument, nullptr, kPrefix},
                                    {"calibration", required_argument, nullptr, kCalib},
                                    {"body", required_argument, nullptr, kBody},
                                    {"trajectory", required_argument, nullptr, kTraj},
                                    {"hide", required_argument, nullptr, kHide},
                                    {"noise", required_argument, nullptr, kNoise},
                                    {"random-seed", required_argument, nullptr, kSeed},
                                    {"seed", required_argument, nullptr, kSeed},  // old name
                                    {"supersample", required_argument, nullptr, kSuper},
                                    {"rt-priority", required_argument, nullptr, kRt},
                                    {"cpu", required_argument, nullptr, kCpu},
                                    {"stop-camera", required_argument, nullptr, kStop},
                                    {"width", required_argument, nullptr, kWidth},
                                    {"height", required_argument, nullptr, kHeight},
                                    {"fps", required_argument, nullptr, kFps},
                                    {"scene", required_argument, nullptr, kScene},
                                    {"no-stamp", no_argument, nullptr, kNoStamp},
                                    {"truth", required_argument, nullptr, kTruth},
                                    {"epoch-ns", required_argument, nullptr, kEpoch},
                                    {"duration", required_argument, nullptr, kDuration},
                                    {"mtu", required_argument, nullptr, kMtu},
                                    {"link-rate", required_argument, nullptr, kLinkRate},
                                    {"ready-file", required_argument, nullptr, kReady},
                                    {"cleanup", no_argument, nullptr, kCleanup},
                                    {"quiet", no_argument, nullptr, kQuiet},
                                    {"help", no_argument, nullptr, 'h'},
                                    {nullptr, 0, nullptr, 0}};
  int c;
  double v;
  auto bad = [](const char* what, const char* value) {
    std::fprintf(stderr, "fake-rig: invalid %s '%s' (see --help)\n", what, value);
    return 2;
  };
  while ((c = getopt_long(argc, argv, "+h", longopts, nullptr)) != -1) {
    switch (c) {
      case kPrefix:
        o->prefix = optarg;
        if (o->prefix.empty() || o->prefix.size() > 20 ||
            o->prefix.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") !=
                std::string::npos)
          return bad("--prefix (1-20 of a-z 0-9 _)", optarg);
        break;
      case kWidth:
        if (!ParseDouble(optarg, &v) || v < 16 || v > 2048 || v != static_cast<int>(v))
          return bad("--width (16..2048)", optarg);
        o->scene.width = static_cast<int>(v);
        break;
      case kHeight:
        if (!ParseDouble(optarg, &v) || v < 1 || v > 2048 || v != static_cast<int>(v))
          return bad("--height (1..2048)", optarg);
        o->scene.height = static_cast<int>(v);
        break;
      case kFps:
        if (!ParseDouble(optarg, &v) || v <= 0 || v > 1000) return bad("--fps", optarg);
        o->scene.fps = v;
        break;
      case kScene:
        o->scene.scene = optarg;
        break;
      case kCalib:
        o->scene.calibration = optarg;
        break;
      case kBody:
        o->scene.body = optarg;
        break;
      case kTraj:
        o->scene.trajectory = optarg;
        break;
      case kHide: {
        const char* colon = std::strchr(optarg, ':');
        double start, len;
        if (!colon || !ParseDouble(std::string(optarg, colon - optarg).c_str(), &start) ||
            !ParseDouble(colon + 1, &len) || start < 0 || len <= 0)
          return bad("--hide (START:SECONDS)", optarg);
        o->scene.hidden.push_back({start, start + len});
        break;
      }
      case kNoise:
        if (!ParseDouble(optarg, &v) || v < 0 || v > 50) return bad("--noise (0..50)", optarg);
        o->scene.noise_sigma = v;
        break;
      case kSeed:
        if (!ParseDouble(optarg, &v) || v < 0) return bad("--random-seed", optarg);
        o->scene.random_seed = std::strtoull(optarg, nullptr, 10);
        break;
      case kSuper:
        if (!ParseDouble(optarg, &v) || v < 1 || v > 16 || v != static_cast<int>(v))
          return bad("--supersample (1..16)", optarg);
        o->scene.supersample = static_cast<int>(v);
        break;
      case kRt:
        if (!ParseDouble(optarg, &v) || v < 0 || v > 99 || v != static_cast<int>(v))
          return bad("--rt-priority (0..99)", optarg);
        o->rt_priority = static_cast<int>(v);
        break;
      case kCpu:
        if (!ParseDouble(optarg, &v) || v < -1 || v > 1023 || v != static_cast<int>(v))
          return bad("--cpu (-1..1023)", optarg);
        o->cpu = static_cast<int>(v);
        break;
      case kStop: {
        const std::string a = optarg;
        const size_t colon = a.find(':');
        const std::string side = a.substr(0, colon);
        if (colon == std::string::npos || (side != "left" && side != "right") ||
            !ParseDouble(a.substr(colon + 1).c_str(), &v) || v < 0)
          return bad("--stop-camera (left:S or right:S)", optarg);
        o->stop_camera = side == "right";
        o->stop_after_s = v;
        break;
      }
      case kNoStamp:
        o->scene.stamp = false;
        break;
      case kTruth:
        o->scene.truth_path = optarg;
        break;
      case kEpoch:
        if (!ParseDouble(optarg, &v) || v < 0) return bad("--epoch-ns", optarg);
        o->scene.epoch_ns = std::strtoull(optarg, nullptr, 10);
        break;
      case kDuration:
        if (!ParseDouble(optarg, &v) || v < 0) return bad("--duration", optarg);
        o->duration_s = v;
        break;
      case kMtu:
        if (!ParseDouble(optarg, &v) || v < 576 || v > 65535) return bad("--mtu", optarg);
        o->mtu = static_cast<int>(v);
        break;
      case kLinkRate:
        if (!sg::ParseLinkRate(optarg, &o->link_rate_bps))
          return bad("--link-rate (e.g. 1gbit, 500mbit, 10gbit, off; 1mbit..100gbit)", optarg);
        o->link_rate = optarg;
        break;
      case kReady:
        o->ready_file = optarg;
        break;
      case kCleanup:
        o->cleanup_only = true;
        break;
      case kQuiet:
        o->quiet = true;
        break;
      case 'h':
        std::fputs(kUsage, stdout);
        std::exit(0);
      default:
        return 2;
    }
  }
  for (int i = optind; i < argc; ++i) o->command.push_back(argv[i]);
  return 0;
}

std::string PidFile(const std::string& prefix) {
  return "/run/sensorguide-fake-rig-" + prefix + ".pid";
}

// Another live fake-rig on this prefix? (A stale pid file from a crashed run is ignored.)
pid_t LiveOwner(const std::string& prefix) {
  std::ifstream in(PidFile(prefix));
  long pid = 0;
  if (!(in >> pid) || pid <= 0 || pid == getpid()) return 0;
  std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  comm >> name;
  return name == "fake-rig" ? static_cast<pid_t>(pid) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (int rc = ParseArgs(argc, argv, &opt)) return rc;

  if (geteuid() != 0) {
    std::fprintf(stderr,
                 "fake-rig: network namespaces need root (CAP_SYS_ADMIN); running as uid %d.\n"
                 "Fall back to the in-process Fake interface: sg-run --fake-rig "
                 "pipelines/virtual-cell.pipeline CAMERA_LEFT=Fake_1 CAMERA_RIGHT=Fake_1\n",
                 static_cast<int>(geteuid()));
    return 3;
  }
  if (pid_t other = LiveOwner(opt.prefix)) {
    std::fprintf(stderr,
                 "fake-rig: another fake-rig (pid %d) runs with prefix '%s'; stop it or "
                 "use --prefix\n",
                 static_cast<int>(other), opt.prefix.c_str());
    return 1;
  }

  Namespaces ns(opt.prefix);
  ns.RemoveAll();  // leftovers of a crashed run
  unlink(PidFile(opt.prefix).c_str());
  if (opt.cleanup_only) {
    std::printf("fake-rig: removed namespaces of prefix '%s' (if any)\n", opt.prefix.c_str());
    return 0;
  }

  // Signals are handled synchronously by the main thread only; every thread made from here on
  // (Aravis's camera threads) inherits the blocked mask.
  sigset_t sigs;
  sigemptyset(&sigs);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGCHLD}) sigaddset(&sigs, s);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  int rc = 0;
  Camera cams[2];
  pid_t child = 0;
  std::unique_ptr<sg::RigScene> scene;
  try {
    {
      std::ofstream pid(PidFile(opt.prefix));
      pid << getpid() << "\n";
    }
    const auto render_start = std::chrono::steady_clock::now();
    scene = std::make_unique<sg::RigScene>(opt.scene);
    if (scene->all_rendered() && !opt.quiet)
      std::fprintf(
          stderr,
          "fake-rig: rendered the %lld instants of the trajectory's period in %.1f s; "
          "every frame is composed from them (none is skipped for a late render)\n",
          static_cast<long long>(scene->period_frames()),
          std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count());
    ns.Create(opt.mtu);
    sg::TbfParams tbf;
    if (opt.link_rate_bps) {
      tbf = sg::ChooseTbf(opt.link_rate_bps, opt.mtu, scene->width(), scene->height());
      ns.Shape(tbf);
    }
    const char* serial[2] = {"LEFT", "RIGHT"};
    const char* cam_ip[2] = {"198.51.100.1", "198.51.100.5"};
    for (int i = 0; i < 2; ++i) {
      std::string error;
      cams[i].scene = scene.get();
      cams[i].index = i;
      cams[i].rt_priority = opt.rt_priority;
      cams[i].cpu = opt.cpu;
      cams[i].gv = CreateCameraInNamespace(ns.camera(i), serial[i], &error);
      if (!cams[i].gv) throw std::runtime_error(error);
      ArvFakeCamera* fc = arv_gv_fake_camera_get_fake_camera(cams[i].gv);
      arv_fake_camera_write_register(fc, ARV_FAKE_CAMERA_REGISTER_WIDTH, scene->width());
      arv_fake_camera_write_register(fc, ARV_FAKE_CAMERA_REGISTER_HEIGHT, scene->height());
      arv_fake_camera_write_register(fc, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                     static_cast<guint32>(std::llround(1e6 / opt.scene.fps)));
      arv_fake_camera_set_fill_pattern(fc, FillPattern, &cams[i]);
      // A shaped frame waits in the qdisc, counted against the camera's non-blocking GVSP
      // socket: let that hold the whole queue (twice: a packet's kernel size exceeds its bytes).
      if (opt.link_rate_bps &&
          !sg::SetGvspSendBuffer(cam_ip[i], static_cast<int>(2 * tbf.limit_bytes), &error))
        throw std::runtime_error(std::string("camera ") + serial[i] + ": " + error);
    }
    std::printf(
        "fake-rig: ready: Aravis-Fake-LEFT at 198.51.100.1, Aravis-Fake-RIGHT at "
        "198.51.100.5, %dx%d Mono8 %.4g fps, scene %s; client namespace %s\n",
        scene->width(), scene->height(), opt.scene.fps, opt.scene.scene.c_str(),
        ns.client().c_str());
    if (opt.link_rate_bps)
      std::printf(
          "fake-rig: links shaped to %s camera -> client (tbf rate %llubit burst %u limit %u "
          "overhead %d)\n",
          opt.link_rate.c_str(), static_cast<unsigned long long>(tbf.rate_bps), tbf.burst_bytes,
          tbf.limit_bytes, tbf.overhead_bytes);
    std::fflush(stdout);
    if (!opt.ready_file.empty()) std::ofstream(opt.ready_file) << ns.client() << "\n";

    if (!opt.command.empty()) {
      child = fork();
      if (child < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
      if (child == 0) {
        pthread_sigmask(SIG_UNBLOCK, &sigs, nullptr);
        int fd = open(("/run/netns/" + ns.client()).c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) {
          std::fprintf(stderr, "fake-rig: cannot enter %s: %s\n", ns.client().c_str(),
                       std::strerror(errno));
          _exit(127);
        }
        std::vector<char*> args;
        for (auto& a : opt.command) args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        execvp(args[0], args.data());
        std::fprintf(stderr, "fake-rig: cannot run %s: %s\n", args[0], std::strerror(errno));
        _exit(127);
      }
    }

    const auto start = std::chrono::steady_clock::now();
    uint64_t last[2] = {0, 0};
    auto last_t = start;
    bool size_warned = false;
    for (;;) {
      timespec timeout{0, 100000000};
      int sig = sigtimedwait(&sigs, nullptr, &timeout);
      if (sig == SIGCHLD && child > 0) {
        int status;
        if (waitpid(child, &status, WNOHANG) == child) {
          rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
          child = 0;
          break;
        }
      } else if (sig > 0 && sig != SIGCHLD) {
        if (child > 0) {
          // The command decides how to end (sg-run ends with EOS); wait for it.
          kill(child, sig == SIGHUP ? SIGTERM : sig);
          continue;
        }
        break;
      }
      const auto now = std::chrono::steady_clock::now();
      if (opt.stop_camera >= 0 && cams[opt.stop_camera].gv &&
          std::chrono::duration<double>(now - start).count() >= opt.stop_after_s) {
        std::fprintf(stderr, "fake-rig: fault injection: camera %s stops now\n",
                     opt.stop_camera ? "RIGHT" : "LEFT");
        g_object_unref(cams[opt.stop_camera].gv);
        cams[opt.stop_camera].gv = nullptr;
      }
      const double dt = std::chrono::duration<double>(now - last_t).count();
      if (dt >= 1.0) {
        uint64_t n[2] = {scene->frames_drawn(0), scene->frames_drawn(1)};
        if (!opt.quiet)
          std::fprintf(stderr,
                       "fake-rig: left %.1f fps, right %.1f fps (frames %llu / %llu; skipped "
                       "because the render was late %llu / %llu)\n",
                       (n[0] - last[0]) / dt, (n[1] - last[1]) / dt,
                       static_cast<unsigned long long>(n[0]), static_cast<unsigned long long>(n[1]),
                       static_cast<unsigned long long>(scene->skipped(0)),
                       static_cast<unsigned long long>(scene->skipped(1)));
        last[0] = n[0];
        last[1] = n[1];
        last_t = now;
        if (scene->size_errors() && !size_warned) {
          size_warned = true;
          std::fprintf(stderr,
                       "fake-rig: a client asked for an image size other than %dx%d: those "
                       "frames are flat grey (the marker scene draws the calibration's size)\n",
                       scene->width(), scene->height());
        }
        const std::string te = scene->truth_error();
        if (!te.empty()) throw std::runtime_error("ground truth: " + te);
      }
      if (opt.duration_s > 0 &&
          std::chrono::duration<double>(now - start).count() >= opt.duration_s) {
        if (child > 0) {
          kill(child, SIGINT);
          opt.duration_s = 0;  // now wait for the command to end
          continue;
        }
        break;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fake-rig: %s\n", e.what());
    rc = 1;
    if (child > 0) {
      kill(child, SIGTERM);
      waitpid(child, nullptr, 0);
    }
  }
  for (auto& c : cams)
    if (c.gv) g_object_unref(c.gv);
  if (opt.link_rate_bps && NetnsExists(ns.camera(0))) {
    std::string line;
    for (int i = 0; i < 2; ++i) {
      const sg::LinkStats st = sg::ReadLinkStats(ns.camera(i), "cam0");
      char b[256];
      if (st.ok)
        std::snprintf(b, sizeof b,
                      "%s %llu packets %.1f MB, qdisc dropped %llu (overlimits %llu), UDP send "
                      "errors %llu",
                      i ? "right" : "left", static_cast<unsigned long long>(st.sent_packets),
                      st.sent_bytes / 1e6, static_cast<unsigned long long>(st.dropped),
                      static_cast<unsigned long long>(st.overlimits),
                      static_cast<unsigned long long>(st.sndbuf_errors));
      else
        std::snprintf(b, sizeof b, "%s: no qdisc statistics", i ? "right" : "left");
      line += (i ? "; " : "") + std::string(b);
    }
    std::fprintf(stderr, "fake-rig: link %s: %s\n", opt.link_rate.c_str(), line.c_str());
  }
  if (scene)
    std::fprintf(stderr,
                 "fake-rig: frames left %llu, right %llu; skipped because the render was late: "
                 "left %llu, right %llu\n",
                 static_cast<unsigned long long>(scene->frames_drawn(0)),
                 static_cast<unsigned long long>(scene->frames_drawn(1)),
                 static_cast<unsigned long long>(scene->skipped(0)),
                 static_cast<unsigned long long>(scene->skipped(1)));
  scene.reset();  // flushes the ground truth
  ns.RemoveAll();
  if (!opt.ready_file.empty()) unlink(opt.ready_file.c_str());
  unlink(PidFile(opt.prefix).c_str());
  return rc;
}
