#include "robot/answerer.h"

#include "core/cpu_affinity.h"
#include "core/udp_recv.h"
#include "rsi/robot_model.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>

namespace sg {
namespace {

constexpr size_t kHistogramBins = 100000;  // 1 us bins up to 100 ms
constexpr size_t kCycleRing = 8192;        // > 30 s of 4 ms cycles between two drains
constexpr int kLogForeign = kRsiRejectCount;
constexpr int kLogSend = kRsiRejectCount + 1;
constexpr int kLogBuild = kRsiRejectCount + 2;
constexpr size_t kStackPrefault = 256 * 1024;  // bytes of the answering thread's stack touched

// CPU time of the calling thread: the sink's own work, without the time it was preempted.
int64_t ThreadCpuNs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string AddrString(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
  return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

// Percentiles of a histogram that the answering thread may be updating meanwhile.
void HistogramPercentiles(const std::atomic<uint32_t>* h, size_t bins, const double* q, double* out,
                          int n) {
  uint64_t total = 0;
  for (size_t i = 0; i < bins; ++i) total += h[i].load(std::memory_order_relaxed);
  for (int k = 0; k < n; ++k) out[k] = 0;
  if (total == 0) return;
  uint64_t seen = 0;
  int k = 0;
  for (size_t i = 0; i < bins && k < n; ++i) {
    seen += h[i].load(std::memory_order_relaxed);
    while (k < n && seen >= std::max<uint64_t>(1, uint64_t(std::ceil(q[k] * double(total)))))
      out[k++] = double(i);
  }
  for (; k < n; ++k) out[k] = double(bins - 1);
}

}  // namespace

int64_t RsiAnswerer::NowNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

RsiAnswerer::RsiAnswerer()
    : histogram_(new std::atomic<uint32_t>[kHistogramBins]),
      sink_histogram_(new std::atomic<uint32_t>[kHistogramBins]),
      sink_cpu_histogram_(new std::atomic<uint32_t>[kHistogramBins]) {
  for (size_t i = 0; i < kHistogramBins; ++i)
    histogram_[i] = sink_histogram_[i] = sink_cpu_histogram_[i] = 0;
}

RsiAnswerer::~RsiAnswerer() { Stop(); }

void RsiAnswerer::SetSettings(const AnswererSettings& s) {
  std::lock_guard<std::mutex> lock(mu_);
  settings_ = s;
}

AnswererSettings RsiAnswerer::settings() const {
  std::lock_guard<std::mutex> lock(mu_);
  return settings_;
}

void RsiAnswerer::SetLimits(const LimiterParams& p) {
  std::lock_guard<std::mutex> lock(mu_);
  guidance_.SetParams(p);
}

LimiterParams RsiAnswerer::limits() const {
  std::lock_guard<std::mutex> lock(mu_);
  return guidance_.params();
}

void RsiAnswerer::SetRegistration(const Registration& r) {
  std::lock_guard<std::mutex> lock(mu_);
  guidance_.SetRegistration(r);
}

void RsiAnswerer::SetEngaged(bool engaged) {
  std::lock_guard<std::mutex> lock(mu_);
  if (engaged)
    guidance_.Engage();
  else
    guidance_.Disengage();
  stats_.state = guidance_.state();
}

double RsiAnswerer::ResolveLeadMs(double setting_ms, double cycle_ms) {
  return setting_ms >= 0 ? setting_ms
                         : 1e3 * RobotFollowDelayS(RobotModelParams(), cycle_ms * 1e-3);
}

bool RsiAnswerer::engaged() const {
  std::lock_guard<std::mutex> lock(mu_);
  return guidance_.engaged();
}

AnswerStats RsiAnswerer::stats() const {
  AnswerStats s;
  {
    std::lock_guard<std::mutex> lock(mu_);
    s = stats_;
    s.state = guidance_.state();
  }
  static const double q[4] = {0.50, 0.99, 0.999, 0.9999};
  double p[4];
  HistogramPercentiles(histogram_.get(), kHistogramBins, q, p, 4);
  s.p50_us = p[0];
  s.p99_us = p[1];
  s.p999_us = p[2];
  s.p9999_us = p[3];
  HistogramPercentiles(sink_histogram_.get(), kHistogramBins, q, p, 4);
  s.sink_p99_us = p[1];
  s.sink_p9999_us = p[3];
  HistogramPercentiles(sink_cpu_histogram_.get(), kHistogramBins, q, p, 4);
  s.sink_cpu_p99_us = p[1];
  s.sink_cpu_p9999_us = p[3];
  return s;
}

void RsiAnswerer::Log(LogLevel level, const std::string& msg) {
  if (log_) log_(level, msg);
}

void RsiAnswerer::LogLimited(int key, const std::string& msg) {
  const int64_t now = NowNs();
  if (now - log_last_ns_[key] < 1000000000) {
    ++log_suppressed_[key];
    return;
  }
  std::string text = msg;
  if (log_suppressed_[key])
    text += " (" + std::to_string(log_suppressed_[key]) + " more like it in the last second)";
  log_last_ns_[key] = now;
  log_suppressed_[key] = 0;
  Log(LogLevel::kWarning, text);
}

void RsiAnswerer::Start() {
  Stop();
  AnswererSettings s = settings();
  if (s.config_path.empty())
    throw AnswererError(AnswererError::kSettings,
                        "no RSI configuration: set the 'config' property to the RSI Ethernet XML "
                        "the controller loads (e.g. rsi/sensorguide.xml)");
  try {
    cfg_ = LoadRsiConfig(s.config_path);
    rob_ = std::make_unique<RsiCodec>(RobCodec(cfg_));
    sen_ = std::make_unique<RsiCodec>(SenCodec(cfg_));
    rkorr_ = RequireRsiCartesian(cfg_.receive, "RKorr", "RECEIVE (the correction rsisink sends)");
    engage_field_ = -1;
    if (!s.engage_input.empty())
      engage_field_ = cfg_.send.Require(s.engage_input, "SEND (engage-input)");
    capture_on_ = !s.capture_send.empty();
    if (capture_on_)
      capture_ =
          RequireRsiCartesian(cfg_.send, s.capture_send, "SEND (capture_send, e.g. DEF_RIst)");
    status_field_ = s.status_output.empty() ? -1 : cfg_.receive.Find(s.status_output);
    delay_field_ = cfg_.send.Find("Delay.D");
  } catch (const RsiConfigError& e) {
    throw AnswererError(AnswererError::kConfig, e.what());
  }
  if (cfg_.only_send)
    Log(LogLevel::kWarning, cfg_.path + ": ONLYSEND is TRUE: the controller ignores answers");
  // HOLDON as DESIGN.md: absolute wants 1 (hold), relative wants 0 (no repeated increments).
  const bool holdon = cfg_.receive.fields[rkorr_[0]].holdon;
  if (s.mode == CorrectionMode::kAbsolute && !holdon)
    Log(LogLevel::kWarning, cfg_.path +
                                ": RKorr has HOLDON=0 but mode is absolute: a late cycle "
                                "resets the correction to 0 (the robot jumps back)");
  if (s.mode == CorrectionMode::kRelative && holdon)
    Log(LogLevel::kWarning, cfg_.path +
                                ": RKorr has HOLDON=1 but mode is relative: a late cycle "
                                "re-applies the last increment");

  controller_addr_ = 0;
  if (!s.controller.empty()) {
    in_addr a;
    if (inet_pton(AF_INET, s.controller.c_str(), &a) != 1)
      throw AnswererError(AnswererError::kSettings,
                          "controller '" + s.controller + "' is not an IPv4 address");
    controller_addr_ = a.s_addr;
  } else {
    Log(LogLevel::kWarning, "controller is empty: accepting telegrams from any address");
  }
  const std::string address = s.address.empty() ? cfg_.ip_number : s.address;
  const int port = s.port >= 0 ? s.port : cfg_.port;
  sockaddr_in bind_addr{};
  bind_addr.sin_family = AF_INET;
  bind_addr.sin_port = htons(uint16_t(port));
  if (inet_pton(AF_INET, address.c_str(), &bind_addr.sin_addr) != 1)
    throw AnswererError(AnswererError::kSettings,
                        "address '" + address + "' is not an IPv4 address");

  sock_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (sock_ < 0)
    throw AnswererError(AnswererError::kSocket, std::string("socket: ") + strerror(errno));
  EnableReceiveTimestamps(sock_);
  if (bind(sock_, reinterpret_cast<sockaddr*>(&bind_addr), sizeof bind_addr) != 0) {
    const int err = errno;
    close(sock_);
    sock_ = -1;
    std::string what =
        "cannot bind UDP " + address + ":" + std::to_string(port) + ": " + strerror(err);
    if (err == EADDRINUSE)
      what +=
          " (port busy: another rsisink or RSI sensor program is running; stop it or set "
          "the 'port' property)";
    if (err == EADDRNOTAVAIL)
      what += " (no interface has this address: set 'address' or IP_NUMBER in " + cfg_.path + ")";
    throw AnswererError(AnswererError::kSocket, what);
  }
  sockaddr_in got{};
  socklen_t len = sizeof got;
  getsockname(sock_, reinterpret_cast<sockaddr*>(&got), &len);
  bound_port_ = ntohs(got.sin_port);
  if (pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
    close(sock_);
    sock_ = -1;
    throw AnswererError(AnswererError::kSocket, std::string("pipe: ") + strerror(errno));
  }
  if (!s.cycle_log.empty()) {
    cycle_file_ = std::fopen(s.cycle_log.c_str(), "w");
    if (!cycle_file_) {
      const int err = errno;
      close(sock_);
      close(wake_[0]);
      close(wake_[1]);
      sock_ = wake_[0] = wake_[1] = -1;
      throw AnswererError(AnswererError::kSettings,
                          "cannot write the cycle log '" + s.cycle_log + "': " + strerror(err));
    }
    std::fputs("ipoc,mono_ns,state,limits,x,y,z,a,b,c,tx,ty,tz\n", cycle_file_);
  }
  cycle_ring_on_ = cycle_file_ || cycle_fn_;
  if (cycle_ring_on_) {
    cycle_ring_.assign(kCycleRing, CycleRecord{});
    cycle_head_ = cycle_tail_ = 0;
  }

  {
    std::lock_guard<std::mutex> lock(mu_);
    stats_ = AnswerStats();
    for (size_t i = 0; i < kHistogramBins; ++i) {
      histogram_[i].store(0, std::memory_order_relaxed);
      sink_histogram_[i].store(0, std::memory_order_relaxed);
      sink_cpu_histogram_[i].store(0, std::memory_order_relaxed);
    }
    guidance_.ResetSession();
  }
  have_ipoc_ = false;
  have_rx_ipoc_ = false;
  min_delta_ms_ = 0;
  min_rx_delta_ms_ = 0;
  dt_s_ = 0.004;
  last_engage_input_ = 0;
  answer_values_.Reset(cfg_.receive);
  cached_have_pose_ = false;
  log_last_ns_.fill(0);
  log_suppressed_.fill(0);
  run_ = s;
  hk_stop_ = false;
  running_ = true;
  Log(LogLevel::kInfo, "answering RSI telegrams on " + address + ":" + std::to_string(bound_port_) +
                           " (config " + cfg_.path + ", Sen Type \"" + cfg_.sentype + "\", mode " +
                           CorrectionModeName(s.mode) + ")");
  thread_ = std::thread(&RsiAnswerer::Run, this);
  housekeeping_ = std::thread(&RsiAnswerer::Housekeeping, this);
}

void RsiAnswerer::Stop() {
  if (!running_) return;
  running_ = false;
  const char c = 1;
  if (write(wake_[1], &c, 1) < 0) {
  }
  {
    std::lock_guard<std::mutex> lock(hk_mu_);
    hk_stop_ = true;
  }
  hk_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (housekeeping_.joinable()) housekeeping_.join();
  DrainCycleRing();  // what the housekeeping thread had not handed on yet
  if (cycle_file_) {
    std::fclose(cycle_file_);
    cycle_file_ = nullptr;
  }
  close(sock_);
  close(wake_[0]);
  close(wake_[1]);
  sock_ = wake_[0] = wake_[1] = -1;
}

void RsiAnswerer::Housekeeping() {
  pthread_setname_np(pthread_self(), "sg-rsi-stats");
  std::unique_lock<std::mutex> lock(hk_mu_);
  while (!hk_stop_) {
    hk_cv_.wait_for(lock, std::chrono::seconds(1));
    if (hk_stop_) break;
    DrainCycleRing();
    if (stats_fn_) {
      lock.unlock();
      stats_fn_(stats());
      lock.lock();
    }
  }
}

void RsiAnswerer::DrainCycleRing() {
  if (!cycle_ring_on_) return;
  const uint64_t head = cycle_head_.load(std::memory_order_acquire);
  uint64_t tail = cycle_tail_.load(std::memory_order_relaxed);
  for (; tail < head; ++tail) {
    const CycleRecord& r = cycle_ring_[tail % kCycleRing];
    if (cycle_file_)
      std::fprintf(cycle_file_, "%llu,%lld,%s,%u,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                   static_cast<unsigned long long>(r.ipoc), static_cast<long long>(r.mono_ns),
                   GuidanceStateName(r.state), r.limits, r.corr[0], r.corr[1], r.corr[2], r.corr[3],
                   r.corr[4], r.corr[5], r.target[0], r.target[1], r.target[2]);
    if (cycle_fn_) {
      CycleSample c;
      c.ipoc = r.ipoc;
      c.mono_ns = r.mono_ns;
      c.state = r.state;
      c.has_capture = r.has_capture;
      std::copy(r.capture, r.capture + 6, c.capture.begin());
      cycle_fn_(c);
    }
  }
  cycle_tail_.store(tail, std::memory_order_release);
  if (cycle_file_) std::fflush(cycle_file_);
}

void RsiAnswerer::RecordAnswerTime(double us) {
  const size_t bin = us <= 0 ? 0 : std::min(kHistogramBins - 1, size_t(us));
  histogram_[bin].fetch_add(1, std::memory_order_relaxed);
  stats_.max_us = std::max(stats_.max_us, us);
}

void RsiAnswerer::RecordAnswer(int64_t rx_real_ns, int64_t sent_real_ns, double cycle_ms) {
  const double us = (sent_real_ns - rx_real_ns) * 1e-3;
  RecordAnswerTime(us);
  const double sink_us = (sent_real_ns - read_real_) * 1e-3;
  const size_t bin = sink_us <= 0 ? 0 : std::min(kHistogramBins - 1, size_t(sink_us));
  sink_histogram_[bin].fetch_add(1, std::memory_order_relaxed);
  stats_.sink_max_us = std::max(stats_.sink_max_us, sink_us);
  const double cpu_us = (ThreadCpuNs() - read_cpu_) * 1e-3;
  const size_t cpu_bin = cpu_us <= 0 ? 0 : std::min(kHistogramBins - 1, size_t(cpu_us));
  sink_cpu_histogram_[cpu_bin].fetch_add(1, std::memory_order_relaxed);
  stats_.sink_cpu_max_us = std::max(stats_.sink_cpu_max_us, cpu_us);
  if (cycle_ms <= 0 || us <= cycle_ms * 1000.0) return;
  ++stats_.late;
  // The host's part is the wake-up alone: from the telegram's arrival, or from when the thread
  // was done with its previous cycle if that was later (a backlog of its own work is the sink's).
  const double host_us = (read_real_ - std::max(rx_real_ns, idle_real_)) * 1e-3;
  if (host_us >= us - host_us) {
    ++stats_.late_host;
  } else {
    ++stats_.late_sink;
    // Read -> sent was most of it, but its work had the CPU for less than half of that: the
    // thread was preempted while working (not a backlog of its previous pose fetch).
    if (sink_us >= 0.5 * us && cpu_us < 0.5 * sink_us) ++stats_.late_sink_preempted;
  }
}

// Before the first telegram: everything that could fault, allocate or migrate later.
void RsiAnswerer::SetUpThread() {
  pthread_setname_np(pthread_self(), "sg-rsi-answer");
  const AnswererSettings& s = run_;
  bool locked = false;
  if (s.lock_memory) {
    // ONFAULT: lock what is touched, not every reserved stack and arena of the whole process.
    locked = mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0;
    if (!locked)
      Log(LogLevel::kInfo, std::string("mlockall: ") + strerror(errno) +
                               ": memory not locked (page faults may delay answers)");
  }
  {
    // Prefault the stack the answer path may use, so its first deep call does not fault.
    volatile char stack[kStackPrefault];
    for (size_t i = 0; i < sizeof stack; i += 256) stack[i] = 0;
  }
  int cpu = -1;
  if (s.cpu_affinity >= 0) {
    const int err = PinThisThread(s.cpu_affinity);
    if (err == 0)
      cpu = s.cpu_affinity;
    else
      Log(LogLevel::kNotice, "answering thread cannot be pinned to CPU " +
                                 std::to_string(s.cpu_affinity) + " (" + strerror(err) +
                                 "): it runs on any CPU");
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    stats_.memory_locked = locked;
    stats_.cpu = cpu;
  }
  if (s.realtime) {
    sched_param sp{};
    sp.sched_priority = s.rt_priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    {
      std::lock_guard<std::mutex> lock(mu_);
      stats_.realtime = err == 0;
    }
    if (err == 0)
      Log(LogLevel::kInfo,
          "answering thread runs SCHED_FIFO priority " + std::to_string(s.rt_priority));
    else
      Log(LogLevel::kNotice, std::string("answering thread could not get SCHED_FIFO priority ") +
                                 std::to_string(s.rt_priority) + " (" + strerror(err) +
                                 "): answers may be late under load; run as root or grant "
                                 "CAP_SYS_NICE / an rtprio limit");
  }
}

void RsiAnswerer::Run() {
  SetUpThread();
  std::vector<char> buf(65536);
  RsiTelegram tel[2];
  tel[0].values.Reset(cfg_.send);
  tel[1].values.Reset(cfg_.send);
  std::string reason;
  reason.reserve(256);

  while (running_) {
    idle_real_ = RealtimeNs();
    pollfd fds[2] = {{sock_, POLLIN, 0}, {wake_[0], POLLIN, 0}};
    const int n = poll(fds, 2, 200);
    if (n < 0 && errno != EINTR) break;
    if (fds[1].revents) break;
    if (n <= 0 || !(fds[0].revents & POLLIN)) continue;

    int newest = -1;
    bool session_break = false;
    sockaddr_in newest_from{};
    int64_t newest_rx_real = 0;
    int64_t newest_read_real = 0;  // when we read it: rx -> read is the kernel's wake-up delay
    int64_t newest_read_cpu = 0;
    for (;;) {
      sockaddr_in from{};
      int64_t rx_real = 0;
      const ssize_t got = ReceiveWithTimestamp(sock_, buf.data(), buf.size(),
                                               MSG_DONTWAIT | MSG_TRUNC, &from, &rx_real);
      if (got < 0) break;  // EAGAIN: queue drained
      const int64_t read_real = RealtimeNs();
      const int64_t read_cpu = ThreadCpuNs();
      if (!rx_real) rx_real = read_real;
      std::unique_lock<std::mutex> lock(mu_);
      ++stats_.datagrams;
      if (controller_addr_ && from.sin_addr.s_addr != controller_addr_) {
        ++stats_.foreign;
        lock.unlock();
        LogLimited(kLogForeign, "ignored a datagram from " + AddrString(from) +
                                    ": not the controller (property 'controller')");
        continue;
      }
      lock.unlock();
      const int slot = newest == 0 ? 1 : 0;
      const size_t size = std::min<size_t>(size_t(got), buf.size());
      // A datagram larger than the buffer is oversized whatever the codec's limit.
      RsiReject r = size_t(got) > buf.size()
                        ? RsiReject::kOversized
                        : rob_->Parse(std::string_view(buf.data(), size), &tel[slot], &reason);
      if (r != RsiReject::kNone) {
        lock.lock();
        ++stats_.rejected;
        ++stats_.rejected_by[int(r)];
        lock.unlock();
        LogLimited(int(r), "rejected a telegram from " + AddrString(from) + " (" +
                               std::to_string(got) + " bytes): " + RsiRejectName(r) + ": " +
                               reason + "; not answered, the robot is not moved");
        continue;
      }
      lock.lock();
      ++stats_.telegrams;
      if (newest >= 0) ++stats_.superseded;
      // IPOC continuity over everything received (answered or superseded).
      if (have_rx_ipoc_) {
        const uint64_t prev = rx_ipoc_;
        if (tel[slot].ipoc <= prev) {
          ++stats_.ipoc_gaps;
        } else {
          const uint64_t d = tel[slot].ipoc - prev;
          if (min_rx_delta_ms_ == 0 || d < min_rx_delta_ms_) min_rx_delta_ms_ = d;
          if (d > min_rx_delta_ms_) ++stats_.ipoc_gaps;
        }
      }
      // Session break: the controller (by the kernel's receive timestamps, so a stall of our
      // own never looks like one) was silent and the IPOC jumped or went back: RSI was off.
      if (have_rx_ipoc_ && (rx_real - last_valid_rx_real_) * 1e-6 > run_.session_gap_ms &&
          (tel[slot].ipoc < rx_ipoc_ || tel[slot].ipoc - rx_ipoc_ > uint64_t(run_.session_gap_ms)))
        session_break = true;
      have_rx_ipoc_ = true;
      rx_ipoc_ = tel[slot].ipoc;
      last_valid_rx_real_ = rx_real;
      lock.unlock();
      // Answer the newest: the last one received, unless it is older than one already queued
      // (reordered on the way).
      if (newest >= 0 && !session_break && tel[slot].ipoc < tel[newest].ipoc) continue;
      newest = slot;
      newest_from = from;
      newest_rx_real = rx_real;
      newest_read_real = read_real;
      newest_read_cpu = read_cpu;
    }
    if (newest >= 0) {
      const double wake_us = (newest_read_real - newest_rx_real) * 1e-3;
      {
        std::lock_guard<std::mutex> lock(mu_);
        stats_.wake_max_us = std::max(stats_.wake_max_us, wake_us);
      }
      read_real_ = newest_read_real;
      read_cpu_ = newest_read_cpu;
      Answer(tel[newest], &newest_from, newest_rx_real, session_break);
    }
  }
}

void RsiAnswerer::Answer(const RsiTelegram& tel, const void* addr, int64_t rx_real_ns,
                         bool session_break) {
  const sockaddr_in& to = *static_cast<const sockaddr_in*>(addr);
  const int64_t now = NowNs();
  const AnswererSettings& s = run_;  // fixed while running
  const bool new_session = !have_ipoc_ || session_break;
  if (!new_session && tel.ipoc <= last_ipoc_) {
    // A duplicate gets the same answer again; an older, reordered telegram is past: neither
    // steps the limiter.
    std::unique_lock<std::mutex> lock(mu_);
    if (tel.ipoc < last_ipoc_) {
      ++stats_.superseded;
      return;
    }
    lock.unlock();
    const ssize_t sent = sendto(sock_, answer_bytes_.data(), answer_bytes_.size(), 0,
                                reinterpret_cast<const sockaddr*>(&to), sizeof to);
    lock.lock();
    if (sent < 0) {
      ++stats_.send_errors;
    } else {
      ++stats_.answered;
      RecordAnswer(rx_real_ns, RealtimeNs(), 0);
    }
    return;
  }
  const uint64_t delta = tel.ipoc > last_ipoc_ ? tel.ipoc - last_ipoc_ : 0;

  // The pose fetched after the previous answer (see PoseFn).
  const bool have_pose = cached_have_pose_;
  const BodyPose pose = cached_pose_;
  const int64_t pose_time = cached_pose_ns_;

  // The controller's count of late cycles, when the configuration sends it.
  const bool have_delay = delay_field_ >= 0 && tel.values.present[delay_field_] &&
                          std::isfinite(tel.values.num[delay_field_]) &&
                          tel.values.num[delay_field_] >= 0;
  const uint64_t delay = have_delay ? uint64_t(tel.values.num[delay_field_]) : 0;

  std::unique_lock<std::mutex> lock(mu_);
  if (new_session) {
    guidance_.ResetSession();
    hold_.Reset(guidance_.output());
    ++stats_.sessions;
    min_delta_ms_ = 0;
    dt_s_ = 0.004;
  } else if (tel.ipoc > last_ipoc_) {
    if (min_delta_ms_ == 0 || delta < min_delta_ms_) min_delta_ms_ = delta;
    // The limiter's dt is the controller's cycle (the session's smallest IPOC step), not the time
    // since the last answer: the controller held the previous correction through a late or
    // superseded cycle, so the next one moves on one cycle's worth, never more.
    if (min_delta_ms_ >= 1 && min_delta_ms_ <= 12) dt_s_ = double(min_delta_ms_) * 1e-3;
  }
  have_ipoc_ = true;
  last_ipoc_ = tel.ipoc;
  stats_.cycle_ms = double(min_rx_delta_ms_);
  stats_.last_ipoc = tel.ipoc;

  if (engage_field_ >= 0 && tel.values.present[engage_field_]) {
    const double in = tel.values.num[engage_field_];
    if (in != 0 && last_engage_input_ == 0) guidance_.Engage();
    if (in == 0 && last_engage_input_ != 0) guidance_.Disengage();
    last_engage_input_ = in;
  }

  // The previous answer missed its cycle: the controller holds an earlier correction, so the
  // limiter steps on from that one (one cycle's worth, never two). After a new session's Reset
  // there is no previous answer.
  if (have_delay) {
    if (const Guidance::Output* held = hold_.OnTelegram(tel.ipoc, delay, min_delta_ms_)) {
      guidance_.RestoreOutput(*held);
      ++stats_.controller_late;
    }
  }
  const RKorr k = guidance_.Step(now, dt_s_, have_pose ? &pose : nullptr, pose_time, s.mode);
  if (have_delay) hold_.Answered(tel.ipoc, delay, guidance_.output());
  const GuidanceState state = guidance_.state();
  stats_.state = state;
  stats_.correction = k;
  if (capture_on_) {
    bool all = true;
    for (int i = 0; i < 6; ++i) all = all && tel.values.present[capture_[i]];
    if (all)
      for (int i = 0; i < 6; ++i) stats_.actual[i] = tel.values.num[capture_[i]];
    stats_.has_actual = stats_.has_actual || all;
  }
  const uint32_t limits = guidance_.last_limits() & ~uint32_t{kLimitNonFiniteInput};
  if (limits) {
    ++stats_.limited;
    for (int b = 0; b < kLimitFlagCount; ++b)
      if (limits & (1u << b)) ++stats_.limited_by[b];
  }
  if (cycle_ring_on_) {
    const uint64_t head = cycle_head_.load(std::memory_order_relaxed);
    if (head - cycle_tail_.load(std::memory_order_acquire) < kCycleRing) {
      CycleRecord& r = cycle_ring_[head % kCycleRing];
      const Eigen::Vector3d& t = guidance_.translation_mm();
      const KukaAbc abc = guidance_.abc();
      const Eigen::Vector3d& tt = guidance_.target_mm();
      r = CycleRecord{tel.ipoc,
                      now,
                      state,
                      guidance_.last_limits(),
                      {t.x(), t.y(), t.z(), abc.a_deg, abc.b_deg, abc.c_deg},
                      {tt.x(), tt.y(), tt.z()},
                      capture_on_,
                      {}};
      // Six doubles copied here; the sink gets them on the housekeeping thread.
      for (int i = 0; capture_on_ && i < 6; ++i) {
        r.has_capture = r.has_capture && tel.values.present[capture_[i]];
        r.capture[i] = tel.values.num[capture_[i]];
      }
      cycle_head_.store(head + 1, std::memory_order_release);
    } else {
      ++stats_.cycle_log_dropped;
    }
  }
  lock.unlock();

  const double v[6] = {k.x, k.y, k.z, k.a, k.b, k.c};
  for (int i = 0; i < 6; ++i) answer_values_.num[rkorr_[i]] = v[i];
  if (status_field_ >= 0)
    answer_values_.num[status_field_] =
        (state == GuidanceState::kTracking ? 1 : 0) | (state != GuidanceState::kDisengaged ? 2 : 0);
  std::string reason;
  if (!sen_->Build(answer_values_, tel.ipoc, &answer_bytes_, RsiNotation::kAttributes, &reason)) {
    // Guidance never gives a non-finite value; if the codec still refuses, send nothing.
    LogLimited(kLogBuild,
               "cannot build the answer for IPOC " + std::to_string(tel.ipoc) + ": " + reason);
    std::lock_guard<std::mutex> l(mu_);
    ++stats_.send_errors;
    return;
  }
  const ssize_t sent = sendto(sock_, answer_bytes_.data(), answer_bytes_.size(), 0,
                              reinterpret_cast<const sockaddr*>(&to), sizeof to);
  const int64_t sent_real = RealtimeNs();
  lock.lock();
  if (sent < 0) {
    ++stats_.send_errors;
    lock.unlock();
    LogLimited(kLogSend, "sendto " + AddrString(to) + ": " + strerror(errno));
    return;
  }
  ++stats_.answered;
  const double cycle_ms = min_rx_delta_ms_ ? double(min_rx_delta_ms_) : 4.0;
  RecordAnswer(rx_real_ns, sent_real, cycle_ms);
  lock.unlock();
  // Now, in the slack before the next telegram: the pose its answer commands. The controller
  // takes that answer as the set point of the telegram after it, and the robot reaches a set
  // point the follow delay (lead time) later: two cycles from this telegram plus the lead time.
  const int64_t fetch_start = NowNs();
  const int64_t ahead =
      int64_t(PoseAheadMs(cycle_ms, EffectiveLeadMs(cycle_ms)) * 1e6) - (fetch_start - now);
  cached_have_pose_ = pose_fn_ && pose_fn_(fetch_start, std::max<int64_t>(0, ahead), &cached_pose_,
                                           &cached_pose_ns_);
  const double fetch_us = (NowNs() - fetch_start) * 1e-3;
  lock.lock();
  stats_.pose_fetch_max_us = std::max(stats_.pose_fetch_max_us, fetch_us);
  if (fetch_us > 1000) ++stats_.pose_fetch_slow;
}

}  // namespace sg
