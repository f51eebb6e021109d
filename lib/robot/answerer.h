// The sensor side of RSI: a UDP socket and a dedicated thread that answers every <Rob> telegram
// of the KRC4 with a <Sen> telegram of the same IPOC, carrying the Guidance correction.
// Pure C++ (POSIX sockets, std::thread); rsisink is its GStreamer shell.
//
// Each wake-up the thread reads every queued datagram and answers only the newest valid one
// (older ones are counted as superseded). Datagrams from any address but the controller are
// ignored and counted; oversized, malformed and wrong-Type telegrams are not answered, never
// step the limiter (so they cannot move the robot), and are counted per reason and logged at
// most once a second per reason.
//
// Session: the first telegram, or one whose IPOC jumped by more than session_gap_ms (or went
// back) after the controller was silent that long (kernel receive timestamps, so a stall of this
// process never looks like it), starts a new RSI session (RSI_ON): the correction restarts at
// zero, as the controller's does. A repeated IPOC gets the same answer again; an IPOC older than
// the last answered one (reordered) is not answered; neither steps the limiter.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "robot/controller_hold.h"
#include "robot/guidance.h"
#include "rsi/rsi_config.h"
#include "rsi/telegram.h"

namespace sg {

class AnswererError : public Error {
 public:
  enum Kind { kConfig, kSocket, kSettings };
  AnswererError(Kind kind, const std::string& what)
      : Error(kind == kSocket ? ErrorCategory::kResource : ErrorCategory::kConfiguration, what),
        kind(kind) {}
  Kind kind;
};

struct AnswererSettings {
  std::string config_path;               // RSI Ethernet XML
  std::string address;                   // bind address; "" = IP_NUMBER of the XML
  int port = -1;                         // bind port; -1 = PORT of the XML, 0 = any free port
  std::string controller = "127.0.0.1";  // accepted sender address; "" = any (not recommended)
  CorrectionMode mode = CorrectionMode::kAbsolute;
  std::string engage_input;           // SEND field key (e.g. "Engage"): edges engage/disengage
  std::string status_output = "DiO";  // RECEIVE field key: bit 0 tracking, bit 1 engaged
  bool realtime = true;               // try SCHED_FIFO for the answering thread
  int rt_priority = 50;
  int cpu_affinity = -1;    // pin the answering thread to this CPU; -1 = any
  bool lock_memory = true;  // mlockall (when permitted): no page fault on the answer path
  double session_gap_ms = 300;
  // Per-cycle CSV (ipoc,mono_ns,state,limits,x..c,tx,ty,tz; written off the answering thread);
  // "" = none.
  std::string cycle_log;
  // A Cartesian SEND element (e.g. "RIst", the robot's actual pose) copied into each answered
  // cycle's CycleSample; "" = none. Start() throws if SEND lacks any of its X..C.
  std::string capture_send;
};

// One answered cycle, for the cycle sink (RsiAnswerer::SetCycleSink).
struct CycleSample {
  uint64_t ipoc = 0;
  int64_t mono_ns = 0;  // RsiAnswerer::NowNs() when the answering thread took the telegram
  GuidanceState state = GuidanceState::kDisengaged;
  bool has_capture = false;         // the telegram carried all six values of capture_send
  std::array<double, 6> capture{};  // its X, Y, Z (mm), A, B, C (deg)
};

// Answer-time figures in microseconds: receive (kernel timestamp) -> answer handed to the kernel.
struct AnswerStats {
  uint64_t datagrams = 0;   // every datagram read
  uint64_t telegrams = 0;   // valid <Rob> telegrams from the controller
  uint64_t answered = 0;    // answers sent
  uint64_t superseded = 0;  // valid telegrams not answered because a newer one was queued
  // Answers the controller counted late (its <Delay D> grew by more than the cycles left
  // unanswered): the output went back to what the controller holds (lib/robot/controller_hold.h).
  uint64_t controller_late = 0;
  uint64_t late = 0;       // answers sent later than one cycle after their telegram arrived
  uint64_t ipoc_gaps = 0;  // IPOC advanced by more than one cycle (or went back) in a session
  uint64_t rejected = 0;   // malformed / oversized / wrong-Type datagrams from the controller
  uint64_t foreign = 0;    // datagrams from other addresses (ignored)
  uint64_t send_errors = 0;
  uint64_t sessions = 0;
  // Each late answer by cause: most of its answer time was the host's (kernel receive -> read by
  // the answering thread: the thread woke late) or the sink's own (read -> sent, or a backlog).
  uint64_t late_host = 0, late_sink = 0;
  uint64_t late_sink_preempted = 0;  // of late_sink: read -> sent, but preempted for most of it
  std::array<uint64_t, kRsiRejectCount> rejected_by{};
  uint64_t limited = 0;                                // answered cycles in which a limit acted
  std::array<uint64_t, kLimitFlagCount> limited_by{};  // ... per LimitFlags bit
  uint64_t cycle_log_dropped = 0;  // cycle-log rows / cycle samples lost (the ring was full)
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  double p9999_us = 0;
  // The sink's own processing time: the newest telegram read -> its answer handed to the kernel.
  double sink_p99_us = 0, sink_p9999_us = 0, sink_max_us = 0;
  // The same span in the answering thread's CPU time: its work alone, without preemption.
  double sink_cpu_p99_us = 0, sink_cpu_p9999_us = 0, sink_cpu_max_us = 0;
  double wake_max_us = 0;        // longest kernel receive -> read by the answering thread
  double pose_fetch_max_us = 0;  // longest pose fetch (pose-at query or newest buffer)
  uint64_t pose_fetch_slow = 0;  // pose fetches longer than 1 ms
  double cycle_ms = 0;           // cycle as seen in the IPOC
  uint64_t last_ipoc = 0;
  bool realtime = false;  // SCHED_FIFO was granted
  GuidanceState state = GuidanceState::kDisengaged;
  RKorr correction;  // last RKorr sent
  // The robot's actual pose from the latest telegram (capture_send, e.g. RIst: X, Y, Z mm, A, B,
  // C deg), when it carried all six.
  bool has_actual = false;
  std::array<double, 6> actual{};

  bool memory_locked = false;  // mlockall succeeded
  int cpu = -1;                // CPU the answering thread is pinned to, -1 = not pinned
};

class RsiAnswerer {
 public:
  // kNotice: a warning the user must see (the element posts it on the bus).
  enum class LogLevel { kInfo, kWarning, kNotice, kError };
  using LogFn = std::function<void(LogLevel, const std::string&)>;
  // Called on the answering thread right after each answer is sent, off the critical path: the
  // pose predicted for `ahead_ns` after now_ns (CLOCK_MONOTONIC ns), i.e. when the robot will
  // actually be where the next answer sends it: the controller takes that answer as the set
  // point of the telegram after the next, plus the lead time (robot_model.h's time line);
  // false if none. *pose_time_ns = when it was measured, same clock. The next answer uses
  // it, so a slow upstream never delays an answer.
  using PoseFn =
      std::function<bool(int64_t now_ns, int64_t ahead_ns, BodyPose* pose, int64_t* pose_time_ns)>;
  using StatsFn = std::function<void(const AnswerStats&)>;
  // Called for every answered cycle, in order, on the housekeeping thread (about once a second,
  // a batch at a time) and, for the last ones, in Stop(): never on the answering thread, so it
  // may allocate, lock and write files. It must not call Start() or Stop().
  using CycleFn = std::function<void(const CycleSample&)>;

  RsiAnswerer();
  ~RsiAnswerer();

  // Settings take effect at the next Start().
  void SetSettings(const AnswererSettings& s);
  AnswererSettings settings() const;
  void SetLimits(const LimiterParams& p);  // now; throws std::invalid_argument
  LimiterParams limits() const;
  void SetRegistration(const Registration& r);  // now (re-anchors)
  void SetEngaged(bool engaged);
  bool engaged() const;
  // How far beyond the due time of the telegram that carries the next answer's set point the
  // pose is predicted (ms); < 0: the robot
  // model's follow delay (lib/rsi/robot_model.h) at the controller's cycle. Takes effect now.
  void SetLeadTime(double ms) { lead_ms_.store(ms, std::memory_order_relaxed); }
  double lead_time() const { return lead_ms_.load(std::memory_order_relaxed); }
  // The lead time in use at a cycle of cycle_ms (resolves the automatic value).
  double EffectiveLeadMs(double cycle_ms) const { return ResolveLeadMs(lead_time(), cycle_ms); }
  // A lead-time setting resolved: < 0 is the default robot model's follow delay at cycle_ms.
  static double ResolveLeadMs(double setting_ms, double cycle_ms);
  // How far after a telegram the pose fetched after its answer is predicted (ms): the next
  // answer is applied with the telegram after the next one, and reached lead_ms after that.
  static double PoseAheadMs(double cycle_ms, double lead_ms) { return 2 * cycle_ms + lead_ms; }

  void SetLog(LogFn fn) { log_ = std::move(fn); }
  void SetPoseSource(PoseFn fn) { pose_fn_ = std::move(fn); }
  void SetStatsSink(StatsFn fn) { stats_fn_ = std::move(fn); }
  void SetCycleSink(CycleFn fn) { cycle_fn_ = std::move(fn); }  // before Start()

  // Loads the config, binds the socket, starts the threads. Throws AnswererError with a clear
  // sentence (file:line of a broken config, "port busy", ...).
  void Start();
  void Stop();
  bool running() const { return running_; }
  uint16_t bound_port() const { return bound_port_; }
  const RsiConfig& config() const { return cfg_; }

  AnswerStats stats() const;
  // Monotonic clock used throughout (ns).
  static int64_t NowNs();

 private:
  struct Datagram;
  void Run();
  void Housekeeping();
  void Answer(const RsiTelegram& tel, const void* addr, int64_t rx_real_ns, bool session_break);
  void Log(LogLevel level, const std::string& msg);
  void LogLimited(int key, const std::string& msg);
  void RecordAnswerTime(double us);
  void DrainCycleRing();

  // The per-cycle log and cycle sink: the answering thread fills a preallocated ring, the
  // housekeeping thread hands it on (so a slow disk or sink never delays an answer).
  struct CycleRecord {
    uint64_t ipoc;
    int64_t mono_ns;
    GuidanceState state;
    uint32_t limits;
    double corr[6];    // absolute correction (mm, deg)
    double target[3];  // clamped translation target (mm)
    bool has_capture;
    double capture[6];  // capture_send's X..C
  };
  std::vector<CycleRecord> cycle_ring_;
  std::atomic<uint64_t> cycle_head_{0}, cycle_tail_{0};
  bool cycle_ring_on_ = false;  // a cycle log or sink: fixed while running
  FILE* cycle_file_ = nullptr;
  std::atomic<double> lead_ms_{-1};
  // An answer handed to the kernel at sent_real_ns (CLOCK_REALTIME) for the telegram received at
  // rx_real_ns and read at read_real_: both histograms, late by cause (cycle_ms 0: not checked).
  // Under mu_.
  void RecordAnswer(int64_t rx_real_ns, int64_t sent_real_ns, double cycle_ms);
  void SetUpThread();

  AnswererSettings settings_;
  AnswererSettings run_;  // the settings of the running session
  RsiConfig cfg_;
  std::unique_ptr<RsiCodec> rob_, sen_;
  std::array<int, 6> rkorr_{};
  int engage_field_ = -1, status_field_ = -1;
  std::array<int, 6> capture_{};
  bool capture_on_ = false;

  mutable std::mutex mu_;  // guards settings_, guidance_, stats_, engaged requests
  Guidance guidance_;
  ControllerHold hold_;   // what the controller holds; answering thread only
  int delay_field_ = -1;  // SEND's Delay.D (the controller's late count), -1: not configured
  AnswerStats stats_;
  // Answer time, 1 us bins, last bin = overflow. Written by the answering thread only, read
  // without mu_ (relaxed atomics), so statistics never hold the answering thread up.
  std::unique_ptr<std::atomic<uint32_t>[]> histogram_;
  std::unique_ptr<std::atomic<uint32_t>[]> sink_histogram_;      // the sink's own time, same bins
  std::unique_ptr<std::atomic<uint32_t>[]> sink_cpu_histogram_;  // its thread CPU time

  LogFn log_;
  PoseFn pose_fn_;
  StatsFn stats_fn_;
  CycleFn cycle_fn_;

  int sock_ = -1;
  int wake_[2] = {-1, -1};
  uint16_t bound_port_ = 0;
  uint32_t controller_addr_ = 0;  // network order; 0 = any
  std::thread thread_, housekeeping_;
  std::atomic<bool> running_{false};
  std::mutex hk_mu_;
  std::condition_variable hk_cv_;
  bool hk_stop_ = false;

  // Answering-thread state.
  bool have_ipoc_ = false;
  uint64_t last_ipoc_ = 0;
  int64_t last_valid_rx_real_ = 0;  // kernel receive time of the last valid telegram
  int64_t read_real_ = 0;           // when the telegram being answered was read (CLOCK_REALTIME)
  int64_t idle_real_ = 0;           // when the thread last went back to waiting (CLOCK_REALTIME)
  int64_t read_cpu_ = 0;            // the thread's CPU time at that read
  uint64_t min_delta_ms_ = 0;
  bool have_rx_ipoc_ = false;  // receive side: IPOC continuity of every valid telegram
  uint64_t rx_ipoc_ = 0;
  uint64_t min_rx_delta_ms_ = 0;
  double dt_s_ = 0.004;
  double last_engage_input_ = 0;
  RsiValues answer_values_;
  bool cached_have_pose_ = false;  // the pose fetched after the previous answer
  BodyPose cached_pose_;
  int64_t cached_pose_ns_ = 0;
  std::string answer_bytes_;
  std::array<int64_t, 16> log_last_ns_{};
  std::array<uint64_t, 16> log_suppressed_{};
};

}  // namespace sg
