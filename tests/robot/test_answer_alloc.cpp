// Real-time hygiene of the answering thread (lib/robot/answerer.h): after warm-up it allocates
// nothing over thousands of cycles (tracking a moving pose, duplicates included, a SEND field
// captured for the cycle sink), and each late answer is attributed to its cause: a sink busy
// with its own work (late-sink) or a thread that could not run (late-host: a higher-priority
// task on the CPU it is pinned to). The cycle sink, as sg-register listen uses it, sees every
// answered telegram's RIst off the answering thread while the answers stay zero corrections.
#include <dirent.h>
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "robot/answerer.h"
#include "rsi_loopback.h"
#include "sgtest.h"

// Every heap allocation of the process goes through these (malloc is interposed for all
// libraries); the one thread whose id is in g_watched is counted.
extern "C" void *__libc_malloc(size_t);
extern "C" void *__libc_calloc(size_t, size_t);
extern "C" void *__libc_realloc(void *, size_t);
extern "C" void *__libc_memalign(size_t, size_t);
extern "C" void __libc_free(void *);

static std::atomic<pid_t> g_watched{0};
static std::atomic<long> g_allocations{0};
static thread_local pid_t t_tid = 0;

static void CountAllocation() {
  const pid_t w = g_watched.load(std::memory_order_relaxed);
  if (!w) return;
  if (!t_tid) t_tid = gettid();
  if (t_tid == w) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
extern "C" void *malloc(size_t n) {
  CountAllocation();
  return __libc_malloc(n);
}
extern "C" void *calloc(size_t n, size_t m) {
  CountAllocation();
  return __libc_calloc(n, m);
}
extern "C" void *realloc(void *p, size_t n) {
  CountAllocation();
  return __libc_realloc(p, n);
}
extern "C" void *memalign(size_t a, size_t n) {
  CountAllocation();
  return __libc_memalign(a, n);
}
extern "C" void *aligned_alloc(size_t a, size_t n) {
  CountAllocation();
  return __libc_memalign(a, n);
}
extern "C" int posix_memalign(void **p, size_t a, size_t n) {
  CountAllocation();
  *p = __libc_memalign(a, n);
  return *p ? 0 : ENOMEM;
}
extern "C" void free(void *p) { __libc_free(p); }

static std::string Config() { return SgSourcePath("rsi/sensorguide.xml"); }

// The id of this process's thread named `name` (/proc/self/task/*/comm), 0 if none.
static pid_t FindThread(const char *name) {
  DIR *d = opendir("/proc/self/task");
  pid_t found = 0;
  while (dirent *e = d ? readdir(d) : nullptr) {
    std::ifstream comm(std::string("/proc/self/task/") + e->d_name + "/comm");
    std::string n;
    if (std::getline(comm, n) && n == name) found = pid_t(atoi(e->d_name));
  }
  if (d) closedir(d);
  return found;
}

static void PinTo(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  ck_assert_int_eq(pthread_setaffinity_np(pthread_self(), sizeof set, &set), 0);
}

static void Cycle(LoopbackController &c, uint64_t ipoc) {
  c.Send(ipoc);
  sg::RsiTelegram t;
  ck_assert_msg(c.Recv(&t, 2000), "no answer to IPOC %llu", (unsigned long long)ipoc);
  ck_assert_uint_eq(t.ipoc, ipoc);
}

// A sink answering on loopback, tracking a pose that keeps moving (the full limiter path).
struct Sink {
  sg::RsiAnswerer answerer;
  std::atomic<int> fetch_sleep_ms{0};
  std::atomic<uint64_t> captured{0};
  explicit Sink(int cpu = -1) {
    sg::AnswererSettings s;
    s.config_path = Config();
    s.address = "127.0.0.1";
    s.port = 0;
    s.cpu_affinity = cpu;
    s.capture_send = "RIst";  // the capture into the cycle ring must not allocate either
    answerer.SetSettings(s);
    answerer.SetCycleSink([this](const sg::CycleSample &c) { captured += c.has_capture; });
    answerer.SetPoseSource([this](int64_t now, int64_t, sg::BodyPose *pose, int64_t *t) {
      if (const int ms = fetch_sleep_ms.load())
        std::this_thread::sleep_for(std::chrono::milliseconds(ms));
      const double phase = double(now % 2000000000) * 1e-9 * M_PI;
      pose->position_mm = Eigen::Vector3d(50 * std::sin(phase), 20 * std::cos(phase), 700);
      *t = now;
      return true;
    });
    answerer.Start();
    answerer.SetEngaged(true);
  }
};

GST_START_TEST(test_answer_thread_allocates_nothing) {
  // The count works: an allocation on a watched thread is seen.
  g_watched = gettid();
  std::string *probe = new std::string(100, 'x');
  g_watched = 0;
  delete probe;
  ck_assert_int_gt(g_allocations.load(), 0);

  Sink sink;
  LoopbackController c(Config(), sink.answerer.bound_port());
  uint64_t ipoc = 1000;
  for (int i = 0; i < 500; ++i) Cycle(c, ipoc += 4);  // warm-up: buffers reach their size
  const pid_t answer_tid = FindThread("sg-rsi-answer");
  ck_assert_int_gt(answer_tid, 0);
  g_allocations = 0;
  g_watched = answer_tid;
  const int cycles = 5000;
  for (int i = 0; i < cycles; ++i) {
    Cycle(c, ipoc += 4);
    if (i % 100 == 0) Cycle(c, ipoc);  // a duplicate gets the same answer again
  }
  g_watched = 0;
  const sg::AnswerStats st = sink.answerer.stats();
  ck_assert_msg(g_allocations.load() == 0, "the answering thread allocated %ld times in %d cycles",
                g_allocations.load(), cycles);
  ck_assert_uint_ge(st.answered, 500 + cycles + cycles / 100);
  sink.answerer.Stop();  // hands on the last samples; duplicates are not new cycles
  ck_assert_uint_eq(sink.captured.load(), 500 + cycles);
  ck_assert_msg(st.state == sg::GuidanceState::kTracking, "state %s",
                sg::GuidanceStateName(st.state));
  ck_assert_msg(st.memory_locked, "mlockall failed (root or CAP_IPC_LOCK expected here)");
  ck_assert_msg(st.realtime, "SCHED_FIFO not granted (root or CAP_SYS_NICE expected here)");
}
GST_END_TEST;

GST_START_TEST(test_late_answers_by_cause) {
  ck_assert_msg(sysconf(_SC_NPROCESSORS_ONLN) >= 2, "needs two CPUs (one for the hog)");
  const int cpu = 0;
  Sink sink(cpu);
  LoopbackController c(Config(), sink.answerer.bound_port());
  uint64_t ipoc = 1000;
  for (int i = 0; i < 50; ++i) Cycle(c, ipoc += 4);
  sg::AnswerStats st = sink.answerer.stats();
  ck_assert_int_eq(st.cpu, cpu);
  const uint64_t sink_before = st.late_sink;  // the first cycles may be late already

  // The sink's own work: its pose fetch (after each answer) takes 12 ms, three cycles, and the
  // next telegram waits for it.
  const int n = 10;
  sink.fetch_sleep_ms = 12;
  for (int i = 0; i < n; ++i) Cycle(c, ipoc += 4);
  sink.fetch_sleep_ms = 0;
  Cycle(c, ipoc += 4);  // the last slow fetch delays this one
  st = sink.answerer.stats();
  ck_assert_uint_ge(st.late_sink - sink_before, n - 1);
  ck_assert_uint_eq(st.late_sink_preempted, 0);  // a backlog of its own, not preemption
  // CPU time is part of the wall time; the two clocks are read at slightly different points of
  // the answer, so allow a few us (a suite run read CPU 124, wall 123 us).
  ck_assert_msg(st.sink_cpu_max_us > 0 && st.sink_cpu_max_us <= st.sink_max_us * 1.1 + 10,
                "sink CPU max %.0f us, wall max %.0f us", st.sink_cpu_max_us, st.sink_max_us);
  ck_assert_uint_eq(st.late, st.late_sink + st.late_host);

  // The host: a SCHED_FIFO task above the sink's priority holds its CPU for 12 ms while a
  // telegram arrives. The controller (this thread) stays on the other CPU: the kernel's fair
  // server would otherwise let it share CPU 0 with the hog and the timing would differ.
  PinTo(1);
  const uint64_t host0 = st.late_host, sink0 = st.late_sink;
  for (int i = 0; i < n; ++i) {
    std::atomic<bool> spinning{false};
    std::thread hog([&] {
      PinTo(cpu);
      sched_param sp{};
      sp.sched_priority = 80;
      ck_assert_int_eq(pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp), 0);
      spinning = true;
      const int64_t until = sg::RsiAnswerer::NowNs() + 12000000;
      while (sg::RsiAnswerer::NowNs() < until) {
      }
    });
    while (!spinning) std::this_thread::yield();
    Cycle(c, ipoc += 4);
    hog.join();
  }
  st = sink.answerer.stats();
  g_print(
      "late %llu: host %llu, sink %llu; answer max %.0f us, wake max %.0f us, sink max %.0f us\n",
      (unsigned long long)st.late, (unsigned long long)st.late_host,
      (unsigned long long)st.late_sink, st.max_us, st.wake_max_us, st.sink_max_us);
  ck_assert_uint_ge(st.late_host - host0, n - 1);
  ck_assert_uint_le(st.late_sink - sink0, 1);
  ck_assert_uint_eq(st.late, st.late_sink + st.late_host);
  // The sink's own time stays far below the answer time of those late answers.
  ck_assert_msg(st.sink_max_us < 4000, "sink-max %.0f us", st.sink_max_us);
}
GST_END_TEST;

// sg-register listen's use: no engage input (so never engaged, whatever the telegrams' Engage
// says), no status output, RIst captured. Every answer is the all-zero <Sen> telegram; the sink
// sees every answered telegram once, in order, with its RIst and a monotonic time between its
// sending and its answer, never on the answering thread; the cycle log keeps its format.
GST_START_TEST(test_cycle_sink_captures_rist) {
  const std::string cycle_log = SgTempDir() + "/cycles.csv";
  sg::AnswererSettings s;
  s.config_path = Config();
  s.address = "127.0.0.1";
  s.port = 0;
  s.status_output.clear();
  s.realtime = false;
  s.lock_memory = false;
  s.capture_send = "RIst";
  s.cycle_log = cycle_log;
  sg::RsiAnswerer answerer;
  answerer.SetSettings(s);
  struct Seen {
    sg::CycleSample c;
    std::string thread;
  };
  std::mutex mu;
  std::vector<Seen> seen;
  answerer.SetCycleSink([&](const sg::CycleSample &c) {
    char name[16] = "";
    pthread_getname_np(pthread_self(), name, sizeof name);
    std::lock_guard<std::mutex> lock(mu);
    seen.push_back({c, name});
  });
  answerer.Start();
  LoopbackController c(Config(), answerer.bound_port());
  const std::array<int, 6> ist = sg::RequireRsiCartesian(c.cfg.send, "RIst", "test");
  const int engage = c.cfg.send.Require("Engage", "test");
  sg::RsiValues zero;
  zero.Reset(c.cfg.receive);
  const int n = 300;
  const uint64_t ipoc0 = 5000;
  std::vector<std::array<double, 6>> sent(n);
  std::vector<int64_t> before(n), after(n);
  for (int i = 0; i < n; ++i) {
    // Different every cycle, and exact in binary and in the codec's decimals.
    sent[i] = {400 + 0.25 * i,    -120.5 + 0.125 * i, 800 - 0.5 * i,
               170 + 0.03125 * i, -5 + 0.015625 * i,  179.5 - 0.0625 * i};
    sg::RsiValues v;
    v.Reset(c.cfg.send);
    for (int k = 0; k < 6; ++k) v.num[ist[k]] = sent[i][k];
    v.num[engage] = i >= n / 2;  // the switch goes on half-way: no engage input, so ignored
    std::string bytes;
    ck_assert(c.rob.Build(v, ipoc0 + 4 * i, &bytes));
    before[i] = sg::RsiAnswerer::NowNs();
    c.SendRaw(bytes);
    sg::RsiTelegram t;
    sg::RsiReject reject = sg::RsiReject::kMalformed;
    ck_assert_msg(c.Recv(&t, 2000, &reject), "no answer to telegram %d", i);
    after[i] = sg::RsiAnswerer::NowNs();
    ck_assert_int_eq(int(reject), int(sg::RsiReject::kNone));
    ck_assert_uint_eq(t.ipoc, ipoc0 + 4 * i);
    std::string want;
    ck_assert(c.sen.Build(zero, t.ipoc, &want));
    ck_assert_msg(c.last_raw == want, "answer %d is not all zero: %s", i, c.last_raw.c_str());
  }
  // A telegram without RIst is answered too; its sample says RIst was missing.
  const uint64_t last = ipoc0 + 4 * n;
  c.SendRaw("<Rob Type=\"KUKA\"><IPOC>" + std::to_string(last) + "</IPOC></Rob>");
  sg::RsiTelegram t;
  ck_assert(c.Recv(&t, 2000));
  ck_assert_uint_eq(t.ipoc, last);
  const sg::AnswerStats st = answerer.stats();
  answerer.Stop();
  ck_assert_uint_eq(st.answered, n + 1);
  ck_assert_msg(st.state == sg::GuidanceState::kDisengaged, "state %s",
                sg::GuidanceStateName(st.state));
  ck_assert_uint_eq(st.cycle_log_dropped, 0);

  ck_assert_uint_eq(seen.size(), n + 1);
  for (int i = 0; i <= n; ++i) {
    const sg::CycleSample &x = seen[i].c;
    ck_assert_str_ne(seen[i].thread.c_str(), "sg-rsi-answer");
    ck_assert_uint_eq(x.ipoc, ipoc0 + 4 * i);
    ck_assert_msg(x.state == sg::GuidanceState::kDisengaged, "cycle %d: %s", i,
                  sg::GuidanceStateName(x.state));
    if (i == n) {
      ck_assert(!x.has_capture);
      break;
    }
    ck_assert_msg(x.has_capture, "cycle %d: RIst not captured", i);
    for (int k = 0; k < 6; ++k)
      ck_assert_msg(x.capture[k] == sent[i][k], "cycle %d, RIst[%d]: %f, sent %f", i, k,
                    x.capture[k], sent[i][k]);
    ck_assert_int_ge(x.mono_ns, before[i]);
    ck_assert_int_le(x.mono_ns, after[i]);
  }

  // The cycle log: its header as before, one row per sample, the same ipoc and time.
  std::ifstream f(cycle_log);
  std::string line;
  ck_assert(std::getline(f, line));
  ck_assert_str_eq(line.c_str(), "ipoc,mono_ns,state,limits,x,y,z,a,b,c,tx,ty,tz");
  for (int i = 0; i <= n; ++i) {
    ck_assert_msg(std::getline(f, line), "cycle log ends at row %d", i);
    const std::string head =
        std::to_string(seen[i].c.ipoc) + "," + std::to_string(seen[i].c.mono_ns) + ",disengaged,";
    ck_assert_msg(line.rfind(head, 0) == 0, "row %d: %s", i, line.c_str());
  }
  ck_assert(!std::getline(f, line));

  // A capture field SEND lacks: a configuration error that names it.
  s.capture_send = "NoSuchPose";
  s.cycle_log.clear();
  answerer.SetSettings(s);
  bool named = false;
  try {
    answerer.Start();
  } catch (const sg::AnswererError &e) {
    named = e.kind == sg::AnswererError::kConfig &&
            std::string(e.what()).find("NoSuchPose.X") != std::string::npos;
  }
  ck_assert_msg(named, "a missing capture field was not a clear configuration error");
}
GST_END_TEST;

static Suite *answer_alloc_suite(void) {
  Suite *s = suite_create("answer_alloc");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_answer_thread_allocates_nothing);
  tcase_add_test(tc, test_late_answers_by_cause);
  tcase_add_test(tc, test_cycle_sink_captures_rist);
  return s;
}

GST_CHECK_MAIN(answer_alloc);
