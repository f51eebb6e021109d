// KRC4 + RSI emulator (the core of tools/krc4-sim): sends <Rob Type="KUKA"> telegrams built from
// the SEND section of an RSI configuration every cycle (4 ms #IPO_FAST or 12 ms #IPO), checks each
// <Sen> answer as RSI does (Type, IPOC, structure per RECEIVE), applies the RKorr correction to a
// simulated robot (#ABSOLUTE or #RELATIVE, clamped by emulated POSCORR limits, HOLDON semantics on
// late cycles), reports late answers in <Delay D>, and stops with RSITimeout after `timeout` late
// cycles or when POSCORRMON's limit is exceeded. Faults can be injected on the controller side.
// The robot follows RSol through a dead time and a drive response (rsi/robot_model.h): RIst in
// the telegram is that model's actual pose.
//
// Timing: every cycle has an absolute CLOCK_MONOTONIC deadline (clock_nanosleep TIMER_ABSTIME);
// the answer to cycle k must arrive before cycle k+1 is sent. Traffic goes only to the configured
// sensor address.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/percentile.h"  // Percentile, for the summary's figures
#include "rsi/robot_model.h"
#include "rsi/rsi_config.h"
#include "rsi/telegram.h"

namespace sg {

// A set of cycle numbers: "10,20-25" (numbers, ranges), "%50" (every 50th cycle: 50, 100, …),
// "p0.01" (each cycle with probability 0.01, seeded), or a comma list mixing them. Empty = none.
class CycleSet {
 public:
  CycleSet() = default;
  // Throws std::invalid_argument naming the bad item.
  static CycleSet Parse(const std::string& spec);
  bool Contains(uint64_t cycle, std::mt19937_64& rng) const;
  bool empty() const { return ranges_.empty() && every_.empty() && prob_ <= 0; }

 private:
  std::vector<std::pair<uint64_t, uint64_t>> ranges_;
  std::vector<uint64_t> every_;
  double prob_ = 0;
};

// Scripted value of a SEND input: from `cycle` on, field `key` carries `value`.
struct InputChange {
  uint64_t cycle = 0;
  std::string key;
  double value = 0;
};

struct Krc4SimOptions {
  RsiConfig config;
  std::string sensor_host = "127.0.0.1";  // IPv4 literal; default = the config's IP_NUMBER
  uint16_t sensor_port = 49152;           // default = the config's PORT
  std::string bind_host = "0.0.0.0";      // local address of the controller socket
  uint16_t bind_port = 0;                 // 0 = any
  int cycle_ms = 4;                       // 4 (#IPO_FAST) or 12 (#IPO)
  uint64_t cycles = 0;                    // 0 = until Stop()
  bool relative = false;                  // RSI_ON(#RELATIVE) instead of #ABSOLUTE
  int timeout = 100;                      // ETHERNET Timeout: late cycles before RSITimeout
  bool timeout_consecutive = false;       // count consecutive late cycles instead of all
  bool protocol_errors_are_late = false;  // default: a malformed answer stops the run
  // Emulated POSCORR (clamps the total correction silently; mm, relative to the RSI_ON pose) and
  // its MaxRotAngle (deg, each of A, B, C). Defaults: the cell's workspace (DESIGN.md) and the
  // context of rsi/README.md.
  std::array<double, 3> poscorr_lower_mm{-150, -250, -200};
  std::array<double, 3> poscorr_upper_mm{150, 250, 200};
  double poscorr_max_rot_deg = 35;
  // Emulated POSCORRMON: stops when the overall correction POSCORR lets through exceeds these
  // (translation norm mm / any of A, B, C deg). 0 disables. Below POSCORR's reach (its box
  // corner, 354 mm; 35 deg), else it could never trip.
  double poscorrmon_trans_mm = 340;
  double poscorrmon_rot_deg = 32;
  // ETHERNET Precision: decimals of the DOUBLE values the controller sends (RIst, RSol). 1 is
  // RSI's default (0.1 mm); the shipped context sets 4.
  int precision = 1;
  // The STOP object (mode ExitMoveCorr): its input's value from a cycle on; a rising edge (0 to
  // non-zero) ends RSI_MOVECORR, and with it the run. A value already set at cycle 0 is no edge.
  std::vector<std::pair<uint64_t, double>> stop_input;
  // Pose at RSI_ON (base frame, mm / deg).
  std::array<double, 6> start_pose{500, 0, 800, 180, 0, 180};
  // How the actual pose (RIst) follows the commanded one (RSol); {0, 0, ...} = ideal robot.
  RobotModelParams robot;
  std::vector<InputChange> inputs;  // scripted SEND inputs (e.g. the engage switch)
  // Faults, by cycle.
  CycleSet drop, duplicate, reorder, corrupt, burst, ipoc_jump;
  // The sensor's answers of these cycles are lost on the way back (a datagram lost on the
  // network): RSI counts the cycle late and holds, as for a late answer.
  CycleSet lose_answer;
  // The emulator's own thread stalls for stall_ms before these cycles' telegrams, as on a loaded
  // host: the stalled cycles and those it then sends behind time are late_host, not the sensor's.
  CycleSet stall;
  int stall_ms = 100;
  int burst_size = 4;  // telegrams in a burst (the current one last)
  uint64_t ipoc_jump_ms = 1000;
  uint64_t ipoc_start = 0;  // first IPOC (0 = derived from the clock)
  uint64_t random_seed = 1;
  RsiNotation notation = RsiNotation::kAttributes;  // of the Rob telegrams
  std::string csv_path;  // trajectory + answer times per cycle (pose CSV with extra columns)
  bool realtime = true;  // try SCHED_FIFO + mlockall
  int rt_priority = 50;
  int cpu = -1;  // with realtime: run on this CPU only (-1: any)
};

enum class Krc4SimStop {
  kDone,
  kInterrupted,
  kRsiTimeout,
  kProtocolError,
  kPoscorrMon,
  kStopObject,  // RSI_MOVECORR ended by the STOP object: a normal end, like kDone
  kError
};
const char* Krc4SimStopName(Krc4SimStop s);

struct Krc4SimResult {
  Krc4SimStop stop = Krc4SimStop::kDone;
  std::string message;  // why it stopped (RSITimeout / protocol error / POSCORRMON / error)
  uint64_t cycles = 0;  // cycles run
  uint64_t sent = 0, dropped = 0, duplicated = 0, reordered = 0, corrupted = 0, burst_extra = 0,
           ipoc_jumps = 0, stalls = 0, lost_answers = 0;
  uint64_t on_time = 0, late = 0, max_consecutive_late = 0;
  // Late cycles whose telegram this emulator itself sent half a cycle or more behind time (the
  // host's stall, which a real controller's IPO clock never has): counted in `late` and Delay,
  // not towards RSITimeout (in consecutive mode they neither extend nor break a run).
  uint64_t late_host = 0;
  uint64_t wrong_ipoc = 0;               // answers not accepted for their cycle, of which:
  uint64_t stale_answers = 0;            //   arrived after the window, or answered an old telegram
  uint64_t unknown_ipoc = 0;             //   an IPOC the controller never sent
  uint64_t extra_answers = 0;            // more than one answer for the current IPOC
  uint64_t foreign = 0;                  // datagrams from another address than the sensor
  uint64_t protocol_errors = 0;          // malformed answers (strict parse per RECEIVE)
  uint64_t clamped_cycles = 0;           // cycles where POSCORR clamped the correction
  std::string realtime_note;             // "SCHED_FIFO 50" or why not
  std::vector<double> answer_us;         // per on-time answer: send → kernel receive stamp, us
  std::vector<double> send_late_us;      // per cycle: how late the emulator itself sent
  std::array<double, 6> correction{};    // final total correction (mm, deg)
  std::array<double, 6> final_pose{};    // final RSol (mm, deg)
  std::array<double, 6> final_actual{};  // RIst of the last telegram (the robot model's pose)
  std::vector<double> last_answer;       // last accepted RECEIVE values (e.g. DiO)
};

class Krc4Sim {
 public:
  explicit Krc4Sim(Krc4SimOptions options);
  ~Krc4Sim();
  Krc4Sim(const Krc4Sim&) = delete;
  Krc4Sim& operator=(const Krc4Sim&) = delete;

  // Runs until the cycle count, Stop(), RSITimeout, a protocol error or POSCORRMON.
  // Socket / file errors end with kError and a message; never throws for runtime conditions.
  Krc4SimResult Run();
  // Thread- and signal-safe.
  void Stop() { stop_.store(true); }

  // The commanded pose (RSol) after applying `correction` (mm/deg) to `start`, with the
  // rotation correction applied about the base axes: R = R(corr) * R(start).
  static std::array<double, 6> ApplyCorrection(const std::array<double, 6>& start,
                                               const std::array<double, 6>& correction);

 private:
  Krc4SimOptions opt_;
  std::atomic<bool> stop_{false};
};

// The ETHERNET object's Precision and Timeout from an RSI context written by RSIVisual (RSI 4.x
// .rsix or RSI 3.x .rsi.xml); a parameter the file does not set is left as it is. Throws
// std::runtime_error naming the file and what is missing.
void ReadRsiContextEthernet(const std::string& path, int* precision, int* timeout);

// Readable multi-line summary; key=value lines for scripts with `machine`.
std::string FormatKrc4SimSummary(const Krc4SimOptions& o, const Krc4SimResult& r, bool machine);
}  // namespace sg
